"""ONERA strip aerodynamics against Theodorsen and the static polar."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from blade_sim.aero import (
    CLB,
    CDB,
    CMB,
    OneraCoefficients,
    StallDeficits,
    StripAerodynamics,
    inflow_angle,
    onera_section_frequency_response,
    theodorsen_function,
    theodorsen_section_response,
)

K_RANGE = np.array([0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0])
#: ONERA's one-lag circulation (λ = 0.17, α_L = 0.53) against C(k) over k = 0.05-1:
#: measured worst cases 6.9 % in magnitude and 3.4° in phase (k ≈ 0.1-0.2).
THEODORSEN_MAGNITUDE_TOL = 0.08
THEODORSEN_PHASE_TOL_DEG = 4.0


def test_theodorsen_function_matches_tabulated_values():
    """Bisplinghoff, Ashley & Halfman Table 5-1: C(0.1) = 0.832 − 0.172i, C(0.5) = 0.598 − 0.151i."""
    np.testing.assert_allclose(theodorsen_function(0.1), 0.8319 - 0.1723j, atol=2e-4)
    np.testing.assert_allclose(theodorsen_function(0.5), 0.5979 - 0.1507j, atol=2e-4)
    np.testing.assert_allclose(theodorsen_function(1.0), 0.5394 - 0.1003j, atol=2e-4)
    assert abs(theodorsen_function(1e-4) - 1.0) < 2e-3 and abs(theodorsen_function(500.0) - 0.5) < 1e-3


@pytest.fixture()
def attached_strip(model_ii) -> StripAerodynamics:
    return StripAerodynamics(OneraCoefficients.from_model(model_ii), model_ii.airfoil,
                             model_ii.blade.semichord, stall=False)


@pytest.mark.parametrize("key", ["cl_pitch", "cl_plunge", "cm_pitch", "cm_plunge"])
def test_attached_onera_matches_theodorsen(attached_strip, key):
    """Lift and EA moment for harmonic pitch and plunge, k = 0.05-1 (issue: Theodorsen test)."""
    onera = onera_section_frequency_response(attached_strip, K_RANGE)[key]
    theory = theodorsen_section_response(K_RANGE, attached_strip.c.pitch_axis,
                                         attached_strip.c.lift_curve_slope)[key]
    magnitude = np.abs(onera - theory) / np.abs(theory)
    phase = np.degrees(np.abs(np.angle(onera / theory)))
    assert magnitude.max() < THEODORSEN_MAGNITUDE_TOL, magnitude
    assert phase.max() < THEODORSEN_PHASE_TOL_DEG, phase


def test_quasi_steady_and_high_frequency_limits(attached_strip):
    """k → 0: C_l → a₀α; the circulatory lag → α_L at high k (C(∞) = ½ in theory)."""
    low = onera_section_frequency_response(attached_strip, [1e-5])["cl_pitch"][0]
    assert low == pytest.approx(attached_strip.c.lift_curve_slope, rel=1e-4)
    c = attached_strip.c
    k = 1e4
    lag = (c.lambda_lift + c.alpha_lift * 1j * k) / (c.lambda_lift + 1j * k)
    assert abs(lag - c.alpha_lift) < 1e-4


def test_frequency_response_agrees_with_time_integration(attached_strip):
    """Integrate the strip states for a harmonic pitch; fit the steady harmonic lift."""
    k, U = 0.3, 20.0
    b = attached_strip.semichord
    omega = k * U / b
    amp = math.radians(1.0)

    def motion(t):
        return amp * math.sin(omega * t), amp * omega * math.cos(omega * t), \
            -amp * omega**2 * math.sin(omega * t)

    def rhs(t, x):
        phi, dphi, ddphi = motion(t)
        st = x.reshape(7, 1)
        return attached_strip.state_rates(U, np.array([phi]), np.array([dphi]), np.array([dphi]),
                                          np.array([ddphi]), st).ravel()

    period = 2 * math.pi / omega
    t_eval = np.linspace(30 * period, 32 * period, 400, endpoint=False)
    sol = solve_ivp(rhs, (0, t_eval[-1]), np.zeros(7), t_eval=t_eval, rtol=1e-10, atol=1e-12)
    cl = []
    for t, x in zip(sol.t, sol.y.T):
        phi, dphi, ddphi = motion(t)
        cl.append(attached_strip.coefficients(U, np.array([phi]), np.array([dphi]),
                                              np.array([dphi]), np.array([ddphi]),
                                              x.reshape(7, 1))[0, 0])
    # complex amplitude of sin(ωt) input: cl = Re(H) sin + Im(H) cos
    basis = np.column_stack([np.sin(omega * sol.t), np.cos(omega * sol.t)])
    coef = np.linalg.lstsq(basis, np.asarray(cl) / amp, rcond=None)[0]
    expected = onera_section_frequency_response(attached_strip, [k])["cl_pitch"][0]
    assert coef[0] == pytest.approx(expected.real, rel=1e-4)
    assert coef[1] == pytest.approx(expected.imag, rel=1e-4)


def test_deficits_vanish_below_stall_and_are_c1(model_ii):
    deficits = StallDeficits(model_ii.airfoil)
    stall = model_ii.airfoil.stall_angle
    below = np.linspace(-stall, stall, 101) * (1.0 - 1e-9)
    value, slope = deficits(below)
    assert np.max(np.abs(value)) < 1e-15 and np.max(np.abs(slope)) < 1e-12
    eps = 1e-7
    for edge in (stall, -stall):
        v, s = deficits(np.array([edge - eps, edge + eps]))
        np.testing.assert_allclose(v[:, 0], v[:, 1], atol=1e-6)
        np.testing.assert_allclose(s[:, 0], s[:, 1], atol=1e-3)
    # deficits grow monotonically in lift past stall; analytic slope matches finite differences
    alpha = np.radians(np.linspace(14, 40, 27))
    v, s = deficits(alpha)
    assert np.all(np.diff(v[0]) > 0)
    h = 1e-6
    fd = (deficits(alpha + h)[0] - deficits(alpha - h)[0]) / (2 * h)
    np.testing.assert_allclose(s, fd, rtol=1e-3, atol=1e-4)
    # linear extension beyond the table (±45°)
    v2, s2 = deficits(np.radians([60.0, -60.0]))
    assert np.all(np.isfinite(v2)) and np.all(np.isfinite(s2))


@pytest.mark.parametrize("alpha_deg", [5.0, 12.0, 14.0, 16.0, 20.0, 30.0, -18.0])
def test_steady_state_recovers_the_static_polar(model_ii, alpha_deg):
    """Held at constant α, C_zb → −ΔC_z and the total returns the static C_l, C_d, C_m."""
    strip = StripAerodynamics(OneraCoefficients.from_model(model_ii), model_ii.airfoil,
                              model_ii.blade.semichord, stall=True)
    alpha = np.array([math.radians(alpha_deg)])
    zero = np.zeros(1)
    U = 20.0

    def rhs(t, x):
        return strip.state_rates(U, alpha, zero, zero, zero, x.reshape(7, 1)).ravel()

    sol = solve_ivp(rhs, (0.0, 2.0), np.zeros(7), method="LSODA", rtol=1e-10, atol=1e-12)
    x_end = sol.y[:, -1].reshape(7, 1)
    deficit = strip.deficits(alpha)[0][:, 0]
    np.testing.assert_allclose(x_end[[CLB, CDB, CMB], 0], -deficit, atol=1e-8)
    total = strip.coefficients(U, alpha, zero, zero, zero, x_end)[:, 0]
    static = strip.deficits.static_coefficients(alpha)[:, 0]
    np.testing.assert_allclose(total, static, atol=1e-8)
    # ... and that is the tabulated polar itself
    polar = model_ii.airfoil.static_polar
    np.testing.assert_allclose(total[0], np.interp(alpha[0], polar.alpha, polar.cl), atol=2e-3)


def test_paper_form_of_e_changes_only_the_rate_term(model_ii):
    """Both e-forms share the steady state; they differ only through α̇ (physics.md U2)."""
    base = OneraCoefficients.from_model(model_ii)
    paper = OneraCoefficients(**{**base.__dict__, "stall_e_form": "paper"})
    args = (20.0, np.radians([16.0]), np.array([0.0]), np.zeros(1), np.zeros(1), np.zeros((7, 1)))
    a = StripAerodynamics(base, model_ii.airfoil, 0.04).state_rates(*args)
    b = StripAerodynamics(paper, model_ii.airfoil, 0.04).state_rates(*args)
    np.testing.assert_allclose(a, b)
    moving = (args[0], args[1], np.array([3.0]), *args[3:])
    assert not np.allclose(StripAerodynamics(base, model_ii.airfoil, 0.04).state_rates(*moving),
                           StripAerodynamics(paper, model_ii.airfoil, 0.04).state_rates(*moving))


@pytest.mark.parametrize("kind", ["small_angle", "paper", "exact"])
def test_inflow_angle_partials(kind):
    wdot, vdot = np.array([0.3, -0.8]), np.array([0.1, -0.2])
    phi, dw, dv = inflow_angle(kind, wdot, vdot, 20.0, math.radians(5))
    h = 1e-7
    fw = (inflow_angle(kind, wdot + h, vdot, 20.0, math.radians(5))[0]
          - inflow_angle(kind, wdot - h, vdot, 20.0, math.radians(5))[0]) / (2 * h)
    fv = (inflow_angle(kind, wdot, vdot + h, 20.0, math.radians(5))[0]
          - inflow_angle(kind, wdot, vdot - h, 20.0, math.radians(5))[0]) / (2 * h)
    np.testing.assert_allclose(dw, fw, rtol=1e-6)
    np.testing.assert_allclose(dv, fv, rtol=1e-5)
    # all three agree to first order
    np.testing.assert_allclose(phi, wdot / 20.0, rtol=0.1)
