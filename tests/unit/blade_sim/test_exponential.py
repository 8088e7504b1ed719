"""The exponential step (blade_sim.kernel, "The exponential step"): the linear in-vacuo structure
is integrated exactly, so one step per 1 kHz sample neither damps nor detunes the 167 Hz mode
that RK4 needs four substeps for, and the nonlinear aeroelastic response is that of a tight
RK4 reference.

References are independent of the code under test: scipy's matrix exponential of the in-vacuo
state matrix, the Taylor series of the φ-functions, the eigenvalues of the aeroelastic
Jacobian, and classical RK4 at 16 substeps per sample.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from blade_sim.integrate import simulate, simulate_ensemble
from blade_sim.kernel import _phi_functions
from blade_sim.params import load_blade
from blade_sim.stability import jacobian
from blade_sim.statics import solve_static
from blade_sim.system import BladeSystem, OperatingPoint

DEG = math.pi / 180.0


def _phi_series(z: complex, k: int, terms: int = 80) -> complex:
    """φ_k(z) = Σ zᵐ/(m+k)! summed directly."""
    total, term = 0j, 1 + 0j          # term = zᵐ/m!
    for m in range(terms):
        total += term / math.prod(range(m + 1, m + k + 1))
        term *= z / (m + 1)
    return total


@pytest.mark.parametrize("z", [1e-9j, 0.2 + 0.5j, 0.99j, -0.4 + 0.9j, 1.0j, 1.05j, -0.2 + 3.0j, 4.0j])
def test_phi_functions_match_their_series_on_both_branches(z):
    for k, value in enumerate(_phi_functions(complex(z))):
        reference = _phi_series(complex(z), k)
        assert abs(value - reference) <= 2e-15 * abs(reference)


def test_in_vacuo_structure_is_integrated_exactly_at_one_step_per_sample():
    """Type 0, no air, root spring: ẏ = L y. One step per 1 kHz sample (ω_max h = 1.05) matches
    expm(L t) to round-off after 2 s; RK4 at the same step does not (the test can fail)."""
    model = load_blade("model_II", {"blade.structural_damping_ratio": 0.01})
    system = BladeSystem(model, OperatingPoint(aerodynamics=False, geometric_nonlinearity=False))
    n3 = 3 * system.structure.n
    st = system.structure
    state_matrix = np.block([[np.zeros((n3, n3)), np.eye(n3)],
                             [-np.linalg.solve(st.mass, st.stiffness),
                              -np.linalg.solve(st.mass, st.damping)]])
    y0 = system.zero_state()
    y0[:n3] = 0.01 * np.arange(1, n3 + 1)      # every mode, the highest included
    exact = scipy.linalg.expm(state_matrix * 2.0) @ y0[:2 * n3]
    scale = np.max(np.abs(exact))
    fast = simulate(system, 2.0, initial_state=y0).final_state[:2 * n3]
    assert np.max(np.abs(fast - exact)) < 1e-11 * scale
    rk4 = simulate(system, 2.0, initial_state=y0, method="rk4", substeps=1).final_state[:2 * n3]
    assert np.max(np.abs(rk4 - exact)) > 1e-3 * scale


def _modal_decay(system: BladeSystem, method: str, substeps: int | None) -> tuple[float, complex]:
    """(numerical ζ − eigenvalue ζ, λ) of the highest-frequency aeroelastic mode: a small
    release along that eigenvector, projected back on it sample by sample."""
    eq = solve_static(system)
    a = jacobian(system, eq.state)
    values, vectors = np.linalg.eig(a)
    k = int(np.argmax(values.imag))
    shape = vectors[:, k]
    left = np.linalg.inv(vectors)[k]
    y0 = eq.state + 1e-4 * np.real(shape / np.max(np.abs(shape[:6 * system.structure.n])))
    run = simulate(system, 1.0, initial_state=y0, record_states=True, method=method,
                   substeps=substeps)
    amplitude = np.abs((run.states - eq.state) @ left)
    rate = np.polyfit(run.time, np.log(amplitude), 1)[0]
    lam = values[k]
    return -rate / abs(lam) - (-lam.real / abs(lam)), lam


def test_highest_mode_is_not_numerically_damped_at_one_step_per_sample():
    """Model II at 15 m/s, θ₀ = 3°, ONERA on: the 167 Hz mode decays at its eigenvalue's rate.
    ζ_num < 1e-4 for the exponential step; RK4 at the same step damps it by ~1e-2."""
    system = BladeSystem(load_blade("model_II"),
                         OperatingPoint(airspeed=15.0, setting_angle=3 * DEG))
    error, lam = _modal_decay(system, "exponential", None)
    assert lam.imag / (2 * math.pi) > 150.0
    assert abs(error) < 1e-4
    rk4_error, _ = _modal_decay(system, "rk4", 1)
    assert rk4_error > 1e-3


def test_static_equilibrium_is_a_fixed_point_of_the_step():
    """ETDRK4 is exact for a constant N, so the static solution (θ₀ = 5°, 20 m/s, type 1) stays
    put to the solver's tolerance, highest mode included (an integrating-factor scheme such as
    Lawson's would not: its fixed point is off by O((ωh)⁴))."""
    system = BladeSystem(load_blade("model_II"), OperatingPoint(airspeed=20.0, setting_angle=5 * DEG))
    eq = solve_static(system)
    run = simulate(system, 0.5, initial_state=eq.state, record_states=True)
    n3 = 3 * system.structure.n
    scale = np.max(np.abs(eq.state[:n3]))
    assert scale > 1e-3
    assert np.max(np.abs(run.states[:, :n3] - eq.state[:n3])) < 1e-9 * scale
    assert np.max(np.abs(run.states[:, n3:2 * n3])) < 1e-9 * scale * 2 * math.pi * 167


def _lco(x: np.ndarray, sample_rate: float) -> tuple[float, float]:
    """Mean frequency of zero up-crossings and mean per-cycle peak-to-peak."""
    x = x - x.mean()
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    crossings = i + (-x[i]) / (x[i + 1] - x[i])
    cycles = [np.ptp(x[int(a):int(b) + 1]) for a, b in zip(crossings[:-1], crossings[1:])]
    return sample_rate / np.diff(crossings).mean(), float(np.mean(cycles))


@pytest.mark.parametrize("airspeed, theta0", [(15.0, 5.0), (12.0, 10.0)])
def test_stalled_freeplay_lco_matches_16_substep_rk4(airspeed, theta0):
    """The LCOs of benchmarks/bench_core.py (model II, stall + freeplay 1.5°, pluck 2°), tip
    twist over 3-6 s: one exponential step per sample gives the frequency and the amplitude of
    16 RK4 substeps per sample within 0.05 %. Measured: within 0.0005 %."""
    model = load_blade("model_II", {"root.freeplay_half_width": 1.5 * DEG})
    runs = {}
    for label, kwargs in (("fast", {}), ("reference", {"method": "rk4", "substeps": 16})):
        system = BladeSystem(model, OperatingPoint(airspeed=airspeed, setting_angle=theta0 * DEG))
        runs[label] = simulate(system, 6.0, initial_state=system.pluck_state(2 * DEG), **kwargs)
    assert runs["fast"].substeps == 1
    assert runs["fast"].freeplay_crossings > 50
    f, a = _lco(runs["fast"].channel("tip_twist")[3000:], 1000.0)
    f_ref, a_ref = _lco(runs["reference"].channel("tip_twist")[3000:], 1000.0)
    assert a_ref > 5 * DEG
    assert abs(f - f_ref) < 5e-4 * f_ref
    assert abs(a - a_ref) < 5e-4 * a_ref


def test_ensemble_runs_the_same_exponential_step_as_one_trajectory():
    """The ensemble kernel's batch step (kernel_ensemble._etd_batch) and the single-trajectory
    one agree to round-off, freeplay events and a gust included."""
    from blade_excitation.waveforms import Sine
    from blade_sim.excitation import Excitation

    model = load_blade("model_II", {"root.freeplay_half_width": 1.5 * DEG})
    excitation = Excitation(pitch=Sine(0.01, 4.0), gust=Sine(0.3, 3.0))
    system = BladeSystem(model, OperatingPoint(airspeed=11.0), excitation)
    speeds = np.array([10.0, 11.0, 12.5])
    starts = np.array([system.pluck_state(a * DEG) for a in (1.0, 2.0, 3.0)])
    ensemble = simulate_ensemble(system, 1.0, airspeeds=speeds, initial_states=starts)
    assert ensemble.substeps == 1
    for m, speed in enumerate(speeds):
        system.airspeed = float(speed)
        one = simulate(system, 1.0, initial_state=starts[m])
        # the two paths agree to round-off, not bit for bit (batch and single steps), so a
        # substep ending within round-off of an edge may count one crossing differently
        assert ensemble.freeplay_crossings[m] > 3
        assert abs(one.freeplay_crossings - ensemble.freeplay_crossings[m]) <= 1
        np.testing.assert_allclose(ensemble.outputs[m], one.outputs, rtol=0,
                                   atol=1e-10 * np.max(np.abs(one.outputs)))
