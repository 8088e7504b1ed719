"""Statics and linear stability (Eq. 15-16) against the paper and independent checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_sim import BladeSystem, OperatingPoint, simulate
from blade_sim.stability import flutter_search, linear_modes
from blade_sim.statics import ConvergenceError, solve_static

PAPER_FLUTTER_SPEED = 25.7  # m/s, N = 2, NN = 4 (Tang & Dowell 1993, "Dynamic Behavior")
PAPER_FLUTTER_SPEED_N3 = 26.1


def test_static_equilibrium_is_a_fixed_point_of_the_dynamics(model_ii):
    """The Newton solution makes every state rate vanish (stall on, θ₀ = 8°, type 1)."""
    system = BladeSystem(model_ii, OperatingPoint(airspeed=20.0, setting_angle=math.radians(8)))
    eq = solve_static(system)
    assert eq.iterations < 10
    rates = system.rhs(0.0, eq.state)
    assert np.max(np.abs(rates)) < 1e-8
    assert eq.root_pitch > 0  # a.c. ahead of the EA: the lift pitches the blade nose-up


def test_linear_statics_match_a_hand_calculation_for_a_rigid_pitch(model_ii):
    """Free-root N = 1, no lag/flap coupling: K φ = q c a₀ (θ₀ + φ) d_ac R, solved for φ."""
    model = model_ii.with_overrides({"discretisation.torsion_basis": "free_root",
                                     "discretisation.modes": 1, "environment.gravity": False})
    U, theta0 = 15.0, math.radians(3.0)
    system = BladeSystem(model, OperatingPoint(airspeed=U, setting_angle=theta0, stall=False,
                                               geometric_nonlinearity=False))
    eq = solve_static(system)
    bl = model.blade
    q = 0.5 * model.environment.air_density * U**2
    lift_moment = q * bl.chord * model.airfoil.lift_curve_slope * bl.aerodynamic_centre_offset * bl.span
    # The drag-lever term (φ_λ − θ₀)dD adds −θ₀ C_d to the normal force; include it.
    cd = model.airfoil.zero_lift_drag + model.airfoil.attached_drag_quadratic * theta0**2
    k = model.root.pitch_stiffness
    # moment balance: K φ = d_ac R q c [a₀(θ₀+φ) + θ₀ (C_d0 + k_d (θ₀+φ)²)], solve iteratively
    phi = 0.0
    for _ in range(50):
        alpha = theta0 + phi
        cd = model.airfoil.zero_lift_drag + model.airfoil.attached_drag_quadratic * alpha**2
        normal = model.airfoil.lift_curve_slope * alpha + theta0 * cd
        phi = q * bl.chord * normal * bl.aerodynamic_centre_offset * bl.span / k
    assert eq.root_pitch == pytest.approx(phi, rel=1e-9)
    assert lift_moment > 0


def test_nonlinear_static_aero_departs_from_linear_past_stall(model_i):
    """Model I (Fig. 2): identical below α_st = 13°, the elastic twist differs above it."""
    def twist(theta0_deg: float, stall: bool) -> float:
        system = BladeSystem(model_i, OperatingPoint(airspeed=25.5, setting_angle=math.radians(theta0_deg),
                                                     stall=stall))
        return solve_static(system).tip_elastic_twist

    assert twist(8.0, True) == pytest.approx(twist(8.0, False), rel=1e-9)
    assert abs(twist(18.0, True) - twist(18.0, False)) > 0.5 * abs(twist(18.0, False))


@pytest.mark.parametrize("speed", [9.0, 10.5, 15.0])
def test_freeplay_statics_converge_branch_wise_to_a_fixed_point(model_ii, speed):
    """φ_a = 1.5° (half-width), θ₀ = 5°: Newton across the kink used to cycle for 60 iterations
    here; the branch-wise solve lands on the upper edge's branch, and the state is a fixed point
    of the full dynamics, freeplay clip included (stall on, type 1)."""
    model = model_ii.with_overrides({"root.freeplay_half_width": math.radians(1.5)})
    system = BladeSystem(model, OperatingPoint(airspeed=speed, setting_angle=math.radians(5)))
    eq = solve_static(system)
    assert np.max(np.abs(system.rhs(0.0, eq.state))) < 1e-8
    assert eq.root_pitch > math.radians(1.5)           # the spring engaged at Δ₊
    inside = BladeSystem(model, OperatingPoint(airspeed=speed))      # θ₀ = 0: no moment
    assert solve_static(inside).root_pitch == pytest.approx(0.0, abs=1e-12)


def test_freeplay_statics_match_a_hand_calculation_for_a_rigid_pitch(model_ii):
    """Free-root N = 1 as above, with a dead band φ_a: K (φ − φ_a) = q c [a₀(θ₀+φ) + θ₀ C_d] d R
    once the lift pitches the blade past the band edge."""
    half_width = math.radians(1.0)
    model = model_ii.with_overrides({"discretisation.torsion_basis": "free_root",
                                     "discretisation.modes": 1, "environment.gravity": False,
                                     "root.freeplay_half_width": half_width})
    U, theta0 = 15.0, math.radians(3.0)
    system = BladeSystem(model, OperatingPoint(airspeed=U, setting_angle=theta0, stall=False,
                                               geometric_nonlinearity=False))
    eq = solve_static(system)
    bl, af = model.blade, model.airfoil
    q = 0.5 * model.environment.air_density * U**2
    k = model.root.pitch_stiffness
    phi = half_width
    for _ in range(80):
        alpha = theta0 + phi
        normal = af.lift_curve_slope * alpha + theta0 * (af.zero_lift_drag
                                                         + af.attached_drag_quadratic * alpha**2)
        phi = half_width + q * bl.chord * normal * bl.aerodynamic_centre_offset * bl.span / k
    assert eq.root_pitch == pytest.approx(phi, rel=1e-9)


def test_statics_report_non_convergence(model_ii):
    system = BladeSystem(model_ii, OperatingPoint(airspeed=20.0, setting_angle=math.radians(5)))
    with pytest.raises(ConvergenceError, match="did not converge in 1 iterations"):
        solve_static(system, max_iterations=1)


def test_wind_off_eigenvalues_are_the_structural_frequencies(model_ii):
    """U → 0 (aero off): the linear model's frequencies are the in-vacuo coupled ones."""
    system = BladeSystem(model_ii, OperatingPoint(airspeed=0.0, aerodynamics=False))
    modes = linear_modes(system)
    expected = system.structure.natural_frequencies().coupled
    np.testing.assert_allclose(np.sort(modes.frequency[modes.oscillatory]), expected, rtol=1e-6)
    np.testing.assert_allclose(modes.damping[modes.oscillatory], 0.0, atol=1e-7)


def test_model_ii_linear_flutter_speed_matches_the_paper(model_ii):
    """U_cr within 3 % of the paper's 25.7 m/s (N = 2, NN = 4); measured 25.69 m/s, 13.96 Hz."""
    result = flutter_search(model_ii, np.arange(10.0, 35.1, 1.0))
    assert result.flutter_speed == pytest.approx(PAPER_FLUTTER_SPEED, rel=0.03)
    assert result.mode_labels[result.flutter_mode] == "torsion 1"
    assert 12.0 < result.flutter_frequency < 16.5
    assert result.divergence_speed is None


def test_flutter_speed_is_converged_in_modes_and_strips(model_ii):
    """N = 3 (paper 26.1 m/s) and 20 strips stay within 1 % of the N = 2, NN = 4 value."""
    base = flutter_search(model_ii, np.arange(20.0, 30.1, 1.0)).flutter_speed
    n3 = flutter_search(model_ii.with_overrides({"discretisation.modes": 3}),
                        np.arange(20.0, 30.1, 1.0)).flutter_speed
    fine = flutter_search(model_ii.with_overrides({"discretisation.strips": 20}),
                          np.arange(20.0, 30.1, 1.0)).flutter_speed
    assert n3 == pytest.approx(PAPER_FLUTTER_SPEED_N3, rel=0.03)
    assert abs(n3 - base) < 0.01 * base and abs(fine - base) < 0.01 * base


def test_eigen_flutter_speed_agrees_with_time_integration(model_ii):
    """A pluck decays 0.3 m/s below the eigenvalue crossing and grows 0.3 m/s above it."""
    speed = flutter_search(model_ii, np.arange(20.0, 30.1, 1.0)).flutter_speed

    def growth(U: float) -> float:
        system = BladeSystem(model_ii, OperatingPoint(airspeed=U, stall=False))
        r = simulate(system, 3.0, initial_state=system.pluck_state(math.radians(0.1)))
        x = r.channel("root_pitch")
        return float(np.ptp(x[-500:]) / np.ptp(x[500:1000]))

    assert growth(speed - 0.3) < 1.0 < growth(speed + 0.3)


def test_flutter_crossing_is_located_to_better_than_a_centimetre_per_second(model_ii):
    coarse = flutter_search(model_ii, np.arange(20.0, 30.1, 2.5), xtol=1e-5).flutter_speed
    fine = flutter_search(model_ii, np.arange(20.0, 30.1, 0.5), xtol=1e-5).flutter_speed
    assert abs(coarse - fine) < 0.01
