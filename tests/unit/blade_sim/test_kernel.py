"""The compiled kernel is the same model as the readable reference, to round-off."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_excitation.waveforms import LinearSweep, Sine
from blade_sim import kernel
from blade_sim.excitation import Excitation
from blade_sim.integrate import simulate
from blade_sim.params import load_blade
from blade_sim.system import BladeSystem, OperatingPoint

CONFIGS = {
    "model_II stall freeplay": ("model_II", {"root.freeplay_half_width": 0.026}, {}),
    "attached": ("model_II", {}, {"stall": False}),
    "type 0 preload centred band": ("model_II", {"root.freeplay_half_width": 0.02,
                                                 "root.freeplay_centre": 0.01,
                                                 "root.preload_moment": 0.05},
                                    {"geometric_nonlinearity": False}),
    "paper inflow and e": ("model_II", {"onera.inflow_angle": "paper",
                                        "onera.stall_e_form": "paper"}, {}),
    "exact inflow, gauss strips, N=3": ("model_II", {"onera.inflow_angle": "exact",
                                                     "discretisation.strip_rule": "gauss",
                                                     "discretisation.modes": 3,
                                                     "discretisation.strips": 6}, {}),
    "damped, free-root basis": ("model_II", {"blade.structural_damping_ratio": 0.02,
                                             "discretisation.torsion_basis": "free_root"}, {}),
    "model_I clamped": ("model_I", {}, {}),
    "aero off": ("model_II", {}, {"aerodynamics": False}),
}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_rhs_matches_reference_on_random_states(name, rng):
    blade, overrides, op = CONFIGS[name]
    model = load_blade(blade, overrides)
    gust = Sine(0.4, 3.0)            # a vertical gust of 0.4 m/s (2 % of U)
    excitation = (Excitation(lateral=Sine(0.003, 7.0), gust=gust)
                  if model.root.condition == "clamped"
                  else Excitation(pitch=Sine(0.01, 4.0), lateral=Sine(0.003, 7.0), gust=gust))
    system = BladeSystem(model, OperatingPoint(airspeed=21.0, setting_angle=math.radians(9), **op),
                         excitation)
    packed = kernel.pack(system)
    n3 = 3 * system.structure.n
    for trial in range(20):
        y = rng.normal(size=system.layout.size)
        y[:n3] *= 0.05          # displacements: a few cm, a few degrees
        y[n3:2 * n3] *= 0.5     # rates
        y[2 * n3:] *= 0.3       # aero states (stall deficits up to ~1)
        t = 0.01 * trial + 0.05
        _vb, vb_dot, vb_ddot = system.excitation.lateral_at(t)
        fast = kernel.rhs(packed, system.airspeed, y, system.excitation.pitch_at(t), vb_dot,
                          vb_ddot, system.excitation.gust_at(t))
        reference = system.rhs(t, y)
        np.testing.assert_allclose(fast, reference, rtol=1e-11, atol=1e-11 * np.max(np.abs(reference)))


def test_free_runs_with_freeplay_events_agree_between_backends_to_round_off():
    """Stall + freeplay pluck, no excitation: the kernel's event location (brentq port) and the
    Python path find the same crossings, and the runs agree to round-off."""
    model = load_blade("model_II", {"root.freeplay_half_width": math.radians(1.5)})
    runs = {}
    for backend in ("numba", "numpy"):
        system = BladeSystem(model, OperatingPoint(airspeed=12.0, setting_angle=math.radians(10)))
        runs[backend] = simulate(system, 0.6, initial_state=system.pluck_state(math.radians(2)),
                                 backend=backend)
    fast, ref = runs["numba"], runs["numpy"]
    assert fast.freeplay_crossings == ref.freeplay_crossings > 10
    np.testing.assert_allclose(fast.outputs, ref.outputs, rtol=0, atol=1e-11)


def test_whole_runs_agree_between_backends():
    """Stall + freeplay + cam sweep + table sine, with event location. Within a substep cut at
    an edge the kernel interpolates the excitation (quadratic through the substep's stage
    values, error O(h³)), the Python path evaluates it: agreement to ~1e-10 of outputs of order
    1 at RK4's h = 0.25 ms, and to ~1e-7 at the exponential step's h = 1 ms (measured 2.3e-7;
    the cam's third derivative is ~4e3 rad/s³)."""
    model = load_blade("model_II", {"root.freeplay_half_width": math.radians(1.5)})
    excitation = Excitation(pitch=LinearSweep(math.radians(0.5), 3.0, 12.0, duration=0.6, ramp=0.05),
                            lateral=Sine(0.001, 9.0, ramp=0.05))
    runs = {}
    for method, tolerance in (("rk4", 5e-9), ("exponential", 1e-6)):
        for backend in ("numba", "numpy"):
            system = BladeSystem(model, OperatingPoint(airspeed=12.0,
                                                       setting_angle=math.radians(10)),
                                 excitation)
            runs[backend] = simulate(system, 0.6,
                                     initial_state=system.pluck_state(math.radians(2)),
                                     backend=backend, method=method)
        fast, ref = runs["numba"], runs["numpy"]
        assert fast.freeplay_crossings == ref.freeplay_crossings > 5
        np.testing.assert_array_equal(fast.time, ref.time)
        np.testing.assert_allclose(fast.outputs, ref.outputs, rtol=0, atol=tolerance)
        np.testing.assert_allclose(fast.excitation, ref.excitation, rtol=0, atol=1e-15)


def test_divergence_is_reported_identically_by_both_backends():
    model = load_blade("model_II")
    results = {}
    for backend in ("numba", "numpy"):
        system = BladeSystem(model, OperatingPoint(airspeed=36.0, setting_angle=math.radians(1)))
        results[backend] = simulate(system, 1.0, initial_state=system.pluck_state(math.radians(1)),
                                    backend=backend)
    assert results["numba"].status == results["numpy"].status == "diverged"
    assert results["numba"].divergence_time == results["numpy"].divergence_time
    assert results["numba"].message == results["numpy"].message


def test_compiled_jacobian_matches_column_by_column_differences():
    """kernel.rhs_jacobian (one compiled call) = central differences of the readable
    right-hand side column by column, on a random state, to the differencing error."""
    system = BladeSystem(load_blade("model_II"), OperatingPoint(airspeed=18.0, stall=False))
    rng = np.random.default_rng(3)
    y = 1e-3 * rng.standard_normal(system.layout.size)
    steps = 1e-6 * np.maximum(1.0, np.abs(y))
    fast = kernel.rhs_jacobian(kernel.pack(system), 18.0, y, steps)
    slow = np.empty_like(fast)
    for j in range(y.size):
        e = np.zeros(y.size)
        e[j] = steps[j]
        slow[:, j] = (system.rhs(0.0, y + e) - system.rhs(0.0, y - e)) / (2 * steps[j])
    np.testing.assert_allclose(fast, slow, rtol=1e-6, atol=1e-6 * np.max(np.abs(slow)))


def test_sweep_reusing_one_system_gives_the_same_modes_as_fresh_systems():
    from blade_sim.stability import linear_modes

    model = load_blade("model_II")
    shared = BladeSystem(model, OperatingPoint(airspeed=12.0))
    for u in (12.0, 20.0, 24.0):
        shared.airspeed = u
        fresh = BladeSystem(model, OperatingPoint(airspeed=u))
        a, b = linear_modes(shared), linear_modes(fresh)
        np.testing.assert_allclose(np.sort_complex(a.eigenvalues), np.sort_complex(b.eigenvalues),
                                   rtol=1e-9, atol=1e-9)
