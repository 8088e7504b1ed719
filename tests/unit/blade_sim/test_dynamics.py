"""Time-domain behaviour of the assembled model against closed forms and invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_excitation.waveforms import Sine
from blade_sim.errors import SimulationError
from blade_sim.excitation import Excitation
from blade_sim.integrate import Integrator, simulate
from blade_sim.root import RootSpring
from blade_sim.system import BladeSystem, OperatingPoint

IN_VACUO = OperatingPoint(airspeed=0.0, aerodynamics=False)


def _upward_crossings(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    return t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])


def _large_free_vibration_state(system: BladeSystem) -> np.ndarray:
    y = system.zero_state()
    n = system.structure.n
    y[0], y[n], y[2 * n] = 0.04, 0.05, math.radians(12.0)   # V1, W1, Φ1
    y[1], y[n + 1] = -0.004, 0.003                           # some second-mode content
    y[3 * n + 2 * n + 1] = 5.0                               # Φ̇2
    return y


def _energy_drift(system: BladeSystem, y0: np.ndarray, substeps: int, method: str = "rk4"
                  ) -> float:
    result = simulate(system, 0.5, initial_state=y0, substeps=substeps, record_states=True,
                      method=method)
    lay = system.layout
    energy = np.array([system.structure.energy(y[lay.displacements], y[lay.velocities])
                       for y in result.states])
    return float(np.max(np.abs(energy - energy[0])) / energy[0])


# The continuous equations conserve T + U exactly; RK4 dissipates the 147-167 Hz second modes
# slightly, so the discrete drift is an O(h⁵) error over a fixed time. Measured, 0.5 s of the
# large-amplitude state below: default step (4 substeps) 9.4e-4 (type 0), 3.4e-5 (type 1),
# 3.2e-4 (freeplay); each halving of the step divides it by ≈ 32.
ENERGY_TOL = 2e-3
MIN_CONVERGENCE_RATIO = 20.0   # 2⁵ = 32 for fifth order; < 8 would mean an error of low order

# The exponential step (the default) integrates the linear structure exactly: type 0 in vacuo
# keeps T + U to round-off (measured 3e-13) at one step per sample. With the cubic term or the
# freeplay switches (in its nonlinear part) the drift at 1 → 2 steps per sample measured
# 3.5e-4 → 7.1e-6 (type 1) and 7.5e-5 → 2.6e-6 (freeplay).
EXACT_ENERGY_TOL = 1e-10


@pytest.mark.parametrize("geometric", [False, True], ids=["type0", "type1"])
def test_free_vibration_conserves_structural_energy(model_ii, geometric):
    system = BladeSystem(model_ii, OperatingPoint(aerodynamics=False,
                                                  geometric_nonlinearity=geometric))
    y0 = _large_free_vibration_state(system)
    if geometric:  # the cubic term must carry energy, or this test could not fail
        lay = system.layout
        total = system.structure.energy(y0[lay.displacements], y0[lay.velocities])
        assert abs(system.structure.geometric_potential(y0[lay.displacements])) > 0.01 * total
    coarse, fine = _energy_drift(system, y0, 4), _energy_drift(system, y0, 8)
    assert coarse < ENERGY_TOL
    assert coarse / fine > MIN_CONVERGENCE_RATIO
    coarse, fine = (_energy_drift(system, y0, 1, "exponential"),
                    _energy_drift(system, y0, 2, "exponential"))
    if geometric:
        assert coarse < ENERGY_TOL
        assert coarse / fine > MIN_CONVERGENCE_RATIO
    else:
        assert coarse < EXACT_ENERGY_TOL


def test_energy_is_conserved_through_freeplay_switches(model_ii):
    """Located band-edge events keep the fifth-order energy error (without them: ratio ≈ 5, 2)."""
    model = model_ii.with_overrides({"root.freeplay_half_width": math.radians(1.5)})
    system = BladeSystem(model, IN_VACUO)
    y0 = system.pluck_state(math.radians(5.0))
    assert simulate(system, 0.5, initial_state=y0).freeplay_crossings > 20
    for method, substeps in (("rk4", 4), ("exponential", 1)):
        coarse = _energy_drift(system, y0, substeps, method)
        fine = _energy_drift(system, y0, 2 * substeps, method)
        assert coarse < ENERGY_TOL
        assert coarse / fine > MIN_CONVERGENCE_RATIO


def test_single_dof_freeplay_period_matches_closed_form(model_ii):
    """Rigid pitch on a spring with a dead band ±δ released from rest at A > δ.

    Outside the band the motion is harmonic about the edge (π/ω per half cycle); inside it
    crosses the band at the edge speed ω(A − δ):  T = (2π/ω)[1 + 2δ/(π(A − δ))].
    """
    delta, amplitude = math.radians(1.5), math.radians(4.0)
    model = model_ii.with_overrides({
        "root.freeplay_half_width": delta, "blade.mass_centroid_offset": 0.0,
        "discretisation.torsion_basis": "free_root", "discretisation.modes": 1})
    system = BladeSystem(model, IN_VACUO)
    bl = model.blade
    omega = math.sqrt(model.root.pitch_stiffness
                      / (bl.mass_per_length * bl.mass_radius_of_gyration**2 * bl.span))
    expected = 2 * math.pi / omega * (1 + 2 * delta / (math.pi * (amplitude - delta)))
    result = simulate(system, 1.0, initial_state=system.pluck_state(amplitude), substeps=4)
    crossings = _upward_crossings(result.time, result.channel("root_pitch"))
    periods = np.diff(crossings)
    assert periods.size >= 10
    np.testing.assert_allclose(periods, expected, rtol=1e-6)
    # ... which is markedly longer than the linear period (the test can tell them apart)
    assert expected > 1.2 * 2 * math.pi / omega


def test_freeplay_law_reproduces_equation_4():
    """Eq. 4 with static deviation φ_p: K Δ below, K(φ_p − φ_a) in the band, continuous above."""
    k, phi_a, phi_p = 2.0, 0.02, 0.05
    spring = RootSpring(k, phi_a, centre=phi_p, preload=k * (phi_p - phi_a))
    below, inside, above = phi_p - phi_a - 0.03, phi_p, phi_p + phi_a + 0.04
    assert spring.moment(below) == pytest.approx(k * below)
    assert spring.moment(inside) == pytest.approx(k * (phi_p - phi_a))
    assert spring.moment(above) == pytest.approx(k * (phi_p - phi_a) + k * (above - phi_p - phi_a))
    twist = np.linspace(-0.2, 0.2, 2001) + 1.234e-5  # off the kinks, for the differences below
    moment = spring.moment(twist)
    assert np.max(np.abs(np.diff(moment))) < k * 0.0003  # continuous
    # potential is consistent with the moment
    h = 1e-6
    np.testing.assert_allclose((spring.potential(twist + h) - spring.potential(twist - h)) / (2 * h),
                               moment, atol=1e-8)
    np.testing.assert_allclose(spring.nonlinear_part(0.1), spring.moment(0.1) - k * 0.1)


def test_step_convergence_of_a_stalled_freeplay_lco(model_ii):
    """θ₀ = 10°, U = 12 m/s, φ_a = 1.5°: halving the step changes the LCO amplitude < 1e-4.

    Measured: 4 → 8 substeps changes the tip-twist and tip-flap peak-to-peak by ~1e-5.
    """
    model = model_ii.with_overrides({"root.freeplay_half_width": math.radians(1.5)})
    results = {}
    for substeps in (4, 8):
        system = BladeSystem(model, OperatingPoint(airspeed=12.0, setting_angle=math.radians(10)))
        results[substeps] = simulate(system, 1.5, initial_state=system.pluck_state(math.radians(2)),
                                     substeps=substeps, record_states=True)
    coarse, fine = results[4], results[8]
    assert coarse.status == fine.status == "completed"
    window = slice(1000, None)
    lift_stall_states = coarse.states[window][:, system.layout.aero].reshape(-1, 7, 4)[:, 1]
    assert np.mean(np.abs(lift_stall_states) > 1e-4) > 0.5   # stalled most of the time
    assert coarse.freeplay_crossings > 20                      # and in freeplay
    for channel in ("tip_twist", "tip_flap", "root_pitch"):
        a = np.ptp(coarse.channel(channel)[window])
        b = np.ptp(fine.channel(channel)[window])
        assert abs(a - b) < 1e-4 * b, channel


@pytest.mark.parametrize("geometric", [True, False], ids=["type1", "type0"])
@pytest.mark.parametrize("freeplay_deg", [0.0, 1.5], ids=["linear_root", "freeplay_root"])
def test_divergence_above_flutter_speed_is_reported_without_nan(model_ii, geometric, freeplay_deg):
    model = model_ii.with_overrides({"root.freeplay_half_width": math.radians(freeplay_deg)})
    system = BladeSystem(model, OperatingPoint(airspeed=36.0, setting_angle=math.radians(1),
                                               geometric_nonlinearity=geometric))
    result = simulate(system, 3.0, initial_state=system.pluck_state(math.radians(1)))
    assert result.status == "diverged"
    assert 0.0 < result.divergence_time < 3.0
    assert "exceeded the limit" in result.message
    assert np.all(np.isfinite(result.outputs)) and np.all(np.isfinite(result.final_state))
    assert result.time[-1] < result.divergence_time
    # samples stop on the grid just before the divergence
    assert result.divergence_time - result.time[-1] == pytest.approx(1e-3, abs=1e-9)


def test_below_flutter_a_pluck_decays(model_ii):
    system = BladeSystem(model_ii, OperatingPoint(airspeed=18.0))
    result = simulate(system, 2.0, initial_state=system.pluck_state(math.radians(1)))
    assert result.status == "completed"
    twist = result.channel("root_pitch")
    assert np.ptp(twist[-300:]) < 0.05 * np.ptp(twist[:300])


def test_sample_grid_is_exact_and_continuation_is_seamless(model_ii):
    system = BladeSystem(model_ii, OperatingPoint(airspeed=15.0, setting_angle=math.radians(3)))
    whole = simulate(system, 0.2, sample_rate=500.0)
    assert np.array_equal(np.diff(whole.time * 500.0).round(12), np.ones(100))
    integ = Integrator(system, sample_rate=500.0)
    t1, out1, _, _ = integ.advance(40)
    t2, out2, _, _ = integ.advance(60)
    np.testing.assert_array_equal(np.concatenate([out1, out2]), whole.outputs[1:])
    np.testing.assert_array_equal(np.concatenate([t1, t2]), whole.time[1:])


def test_base_lateral_excitation_matches_the_modal_transmissibility(model_ii):
    """Aero off, ζ = 5 %: steady tip lag (relative to the base) for v_b = 1 mm sin 2π·15t."""
    zeta, freq, amp = 0.05, 15.0, 1e-3
    model = model_ii.with_overrides({"blade.structural_damping_ratio": zeta,
                                     "environment.gravity": False})
    system = BladeSystem(model, IN_VACUO, Excitation(lateral=Sine(amp, freq)))
    result = simulate(system, 2.5)
    st = system.structure
    omega = 2 * math.pi * freq
    omega_j = st.bending.beta**2 * math.sqrt(model.blade.lag_bending_stiffness
                                             / (model.blade.mass_per_length * model.blade.span**4))
    modal = (st.integrals.bending_mean / model.blade.span * omega**2 * amp
             / (omega_j**2 - omega**2 + 2j * zeta * omega_j * omega))
    expected = abs(model.blade.span * np.sum(st.bending.values(1.0)[0] * modal))
    tip = result.channel("tip_lag")[-1000:]
    assert 0.5 * np.ptp(tip) == pytest.approx(expected, rel=2e-3)
    # flap and torsion stay at rest (no coupling to lag in vacuo with zero deflection)
    assert np.max(np.abs(result.channel("tip_flap"))) < 1e-12
    # the recorded table channels are the commanded motion
    np.testing.assert_allclose(result.excitation[:, 1], amp * np.sin(omega * result.time), atol=1e-15)


def test_pitch_cam_drives_the_spring_support(model_ii):
    """Aero off: θ(t) = θ_c sin Ωt at the spring support; compare with (K − Ω²M + iΩC)⁻¹ K_φ b θ_c."""
    zeta, freq, amp = 0.05, 6.0, math.radians(1.0)
    model = model_ii.with_overrides({"blade.structural_damping_ratio": zeta})
    system = BladeSystem(model, IN_VACUO, Excitation(pitch=Sine(amp, freq)))
    result = simulate(system, 2.5)
    st = system.structure
    om = 2 * math.pi * freq
    dynamic = st.stiffness - om**2 * st.mass + 1j * om * st.damping
    response = np.linalg.solve(dynamic, st.spring.stiffness * st.root_vector * amp)
    expected_root = abs(st.root_vector @ response)
    root = result.channel("root_pitch")[-1000:]
    assert 0.5 * np.ptp(root) == pytest.approx(expected_root, rel=2e-3)
    assert expected_root > amp  # the blade follows the cam, amplified below the 19.8 Hz mode
    np.testing.assert_allclose(result.excitation[:, 0], amp * np.sin(om * result.time), atol=1e-15)


def test_pitch_cam_requires_a_spring_root(model_i):
    with pytest.raises(SimulationError, match="spring root"):
        BladeSystem(model_i, IN_VACUO, Excitation(pitch=Sine(0.01, 5.0)))


def test_implicit_form_is_consistent_with_the_explicit_rhs(model_ii):
    """M(y) ẏ = f(y, t) (Eq. 20) with a state-dependent M: apparent mass depends on the inflow."""
    model = model_ii.with_overrides({"root.freeplay_half_width": math.radians(1.0)})
    system = BladeSystem(model, OperatingPoint(airspeed=20.0, setting_angle=math.radians(8)),
                         Excitation(pitch=Sine(0.01, 4.0), lateral=Sine(0.002, 7.0)))
    y = system.pluck_state(math.radians(3))
    y[system.layout.velocities] = np.linspace(-0.5, 0.5, 3 * system.structure.n)
    y[system.layout.aero] = np.linspace(-0.1, 0.2, 28)
    mass, force = system.implicit_form(0.123, y)
    np.testing.assert_allclose(np.linalg.solve(mass, force), system.rhs(0.123, y), rtol=1e-9,
                               atol=1e-9)
    n3 = 3 * system.structure.n
    np.testing.assert_array_equal(mass[:n3, :n3], np.eye(n3))
    assert not np.allclose(mass[n3:2 * n3, n3:2 * n3], system.structure.mass)  # apparent mass
    y2 = y.copy()
    y2[system.layout.velocities] *= 3.0
    assert not np.allclose(system.implicit_form(0.123, y2)[0], mass)  # M depends on the state


def test_strain_gauges_read_curvature_and_twist_rate(model_ii):
    """ε_flap = z w''(r̄R), ε_lag = y v'', ε_45 = ½ arm φ' (checked by finite differences)."""
    system = BladeSystem(model_ii, IN_VACUO)
    y = _large_free_vibration_state(system)
    out = dict(zip(system.output_channels, system.outputs(y)))
    st, R, inst = system.structure, model_ii.blade.span, model_ii.instruments
    n = st.n

    def w(x):
        return R * (st.bending.values(x)[0] @ y[n:2 * n])

    def phi(x):
        return st.torsion.values(x)[0] @ y[2 * n:3 * n]

    h = 1e-4
    for r in inst.bending_gauge_stations:
        x = r * R
        curvature = (w((x + h) / R) - 2 * w(x / R) + w((x - h) / R)) / h**2
        assert out[f"strain_flap_r{r:.2f}"] == pytest.approx(
            inst.flap_gauge_fibre_distance * curvature, rel=1e-5)
    for r in inst.torsion_gauge_stations:
        x = r * R
        rate = (phi((x + h) / R) - phi((x - h) / R)) / (2 * h)
        assert out[f"strain_torsion_r{r:.2f}"] == pytest.approx(
            0.5 * inst.torsion_gauge_shear_arm * rate, rel=1e-6)
    assert out["tip_elastic_twist"] == pytest.approx(out["tip_twist"] - out["root_pitch"])


def test_bad_run_requests_are_rejected(model_ii):
    system = BladeSystem(model_ii, OperatingPoint(airspeed=10.0))
    with pytest.raises(SimulationError, match="duration"):
        simulate(system, float("nan"))
    with pytest.raises(SimulationError, match="sample_rate"):
        simulate(system, 1.0, sample_rate=0.0)
    bad = system.zero_state()
    bad[0] = float("inf")
    with pytest.raises(SimulationError, match="NaN or inf"):
        simulate(system, 1.0, initial_state=bad)
    with pytest.raises(SimulationError, match="airspeed"):
        OperatingPoint(airspeed=-1.0)
