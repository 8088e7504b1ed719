"""The point-wise equations (blade_sim.equations) are one set for the three right-hand sides:
the compiled scalar form equals the numpy form the reference uses, every path calls them, and
each states the paper's equation (checked here against what the equation implies)."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from numba import njit

from blade_sim import aero, equations, kernel, kernel_ensemble, root, system
from blade_sim.aero import OneraCoefficients

COEF = OneraCoefficients.theodorsen_consistent(
    5.9, -0.4, lambda_lift=0.17, alpha_lift=0.53, s_drag=-0.04, stall_r=(0.2, 0.1),
    stall_a=(0.25, 0.1), stall_e=(-2.7, 0.0), stall_e_form="petot").vector()


@njit
def _compiled(rng_values):
    """Every equation evaluated compiled, on scalars (the kernels' use)."""
    out = np.empty((rng_values.shape[0], 24))
    for k in range(rng_values.shape[0]):
        x = rng_values[k]
        out[k, 0] = equations.root_spring_excess(x[0], -0.02, 0.03, 0.05, 2.0)
        for form in range(3):
            a, b, c = equations.inflow_angle(form, x[1], x[2], 15.0 + x[3], 0.1)
            out[k, 1 + 3 * form], out[k, 2 + 3 * form], out[k, 3 + 3 * form] = a, b, c
        alpha, adot0 = equations.angle_of_attack(0.1, x[4], x[5], x[1], x[2], x[6])
        out[k, 10], out[k, 11] = alpha, adot0
        parts = equations.onera_coefficient_parts(COEF, 0.01, 0.5, -0.01, 0.003, x[4], x[5],
                                                  x[7], x[8], x[9], x[10])
        for i in range(8):
            out[k, 12 + i] = parts[i]
        fv, fw, mx = equations.strip_loads(130.0, 0.05, 0.0025, x[1], 0.1, x[7], x[8], x[9])
        out[k, 20], out[k, 21], out[k, 22] = fv, fw, mx
        out[k, 23] = equations.circulatory_lift_rate(COEF, 0.003, x[4], x[5], x[7], x[6], x[8])
    return out


def _numpy(x):
    """The same through ``.py_func`` on whole arrays (the reference's use)."""
    out = np.empty((x.shape[0], 24))
    out[:, 0] = [equations.root_spring_excess.py_func(v, -0.02, 0.03, 0.05, 2.0) for v in x[:, 0]]
    for form in range(3):
        out[:, 1 + 3 * form:4 + 3 * form] = np.stack(
            equations.inflow_angle.py_func(form, x[:, 1], x[:, 2], 15.0 + x[:, 3], 0.1), axis=1)
    out[:, 10:12] = np.stack(equations.angle_of_attack.py_func(
        0.1, x[:, 4], x[:, 5], x[:, 1], x[:, 2], x[:, 6]), axis=1)
    parts = equations.onera_coefficient_parts.py_func(COEF, 0.01, 0.5, -0.01, 0.003, x[:, 4],
                                                      x[:, 5], x[:, 7], x[:, 8], x[:, 9], x[:, 10])
    out[:, 12:20] = np.stack(np.broadcast_arrays(*parts), axis=1)
    out[:, 20:23] = np.stack(equations.strip_loads.py_func(
        130.0, 0.05, 0.0025, x[:, 1], 0.1, x[:, 7], x[:, 8], x[:, 9]), axis=1)
    out[:, 23] = equations.circulatory_lift_rate.py_func(COEF, 0.003, x[:, 4], x[:, 5], x[:, 7],
                                                         x[:, 6], x[:, 8])
    return out


def test_compiled_scalar_and_numpy_array_forms_agree_to_round_off(rng):
    x = rng.normal(scale=0.1, size=(200, 11))
    compiled, reference = _compiled(x), _numpy(x)
    np.testing.assert_allclose(compiled, reference, rtol=1e-14, atol=1e-300)


#: The equations each path must call (polar_deficits is the kernels' evaluation of the PCHIP the
#: reference evaluates with scipy; the reference's inflow goes through inflow_angle).
KERNEL_EQUATIONS = ("root_spring_excess", "angle_of_attack", "onera_coefficient_parts",
                    "strip_loads", "circulatory_lift_rate", "stall_parameters",
                    "stall_state_rates", "polar_deficits")


@pytest.mark.parametrize("module", [kernel, kernel_ensemble])
def test_both_kernels_call_every_shared_equation(module):
    source = inspect.getsource(module)
    missing = [name for name in KERNEL_EQUATIONS if f"eq.{name}(" not in source]
    assert not missing, f"{module.__name__} no longer calls {missing}"
    assert "eq.inflow" in source


def test_the_reference_calls_every_shared_equation_but_the_table_lookup():
    source = "".join(inspect.getsource(m) for m in (aero, system, root))
    names = [n for n in KERNEL_EQUATIONS if n != "polar_deficits"] + ["inflow_angle"]
    missing = [n for n in names if f"equations.{n}" not in source
               and not (n == "strip_loads" and "equations.strip_loads.py_func" in source)]
    assert not missing, missing


@pytest.mark.parametrize("paper_form", [False, True])
def test_stall_states_rest_at_minus_the_deficit_in_steady_flow(paper_form):
    """Eq. 9 in steady flow: C_zb = −ΔC_z with Ċ_zb = 0 is the rest point, so C = C_lin − ΔC
    recovers the static polar."""
    r, damping, e = equations.stall_parameters(COEF, 0.3)
    assert r == pytest.approx((0.2 + 0.1 * 0.09) ** 2)
    rate, rate_dot = equations.stall_state_rates(r, damping, e, paper_form, 0.003, 0.3, 4.0, 0.0,
                                                 -0.3, 0.0)
    assert rate == 0.0 and abs(rate_dot) < 1e-12
    # not at rest: the state is pulled back towards −ΔC
    _, pulled = equations.stall_state_rates(r, damping, e, paper_form, 0.003, 0.3, 4.0, 0.0,
                                            -0.2, 0.0)
    assert pulled < 0.0


def test_circulatory_lift_settles_on_the_lift_curve():
    """Eq. 8 steady: C_lγ = a₀α is the rest point; a smaller C_lγ grows."""
    a0 = COEF[equations.A0]
    assert equations.circulatory_lift_rate(COEF, 0.003, 0.05, 0.0, a0 * 0.05, 0.0, 0.0) == 0.0
    assert equations.circulatory_lift_rate(COEF, 0.003, 0.05, 0.0, 0.0, 0.0, 0.0) > 0.0


def test_strip_loads_rotate_lift_and_drag_into_the_blade_frame():
    """Eq. 5: with the lever φ_λ − θ₀ = 0, F_w = qcC_l, F_v = −qcC_d, M_x = qc²C_m + d_ac F_w;
    a small lever tilts lift into F_v by −lever·C_l."""
    fv, fw, mx = equations.strip_loads(100.0, 0.05, 0.002, 0.1, 0.1, 0.8, 0.02, -0.01)
    assert (fv, fw) == pytest.approx((-100 * 0.05 * 0.02, 100 * 0.05 * 0.8))
    assert mx == pytest.approx(100 * 0.05**2 * -0.01 + 0.002 * fw)
    fv2, _, _ = equations.strip_loads(100.0, 0.05, 0.002, 0.11, 0.1, 0.8, 0.0, 0.0)
    assert fv2 == pytest.approx(-100 * 0.05 * 0.01 * 0.8)


def test_root_spring_excess_is_the_preload_in_the_band_and_continuous_at_its_edges():
    """Eq. 4: M_k = M_pre inside the band, M_pre + K(Δ − Δ±) outside; the excess over the
    linear spring is then M_pre − KΔ inside and M_pre − KΔ± outside."""
    k, lo, hi, pre = 2.0, -0.02, 0.03, 0.05
    for twist in (-0.1, -0.02, 0.0, 0.01, 0.03, 0.2):
        moment = k * twist + equations.root_spring_excess(twist, lo, hi, pre, k)
        expected = pre + k * (twist - min(max(twist, lo), hi))
        assert moment == pytest.approx(expected, abs=1e-15)


def test_inflow_forms_agree_for_small_velocities_and_the_exact_form_is_the_flow_angle():
    small = equations.inflow_small_angle(0.01, 0.02, 15.0, 0.0)
    paper = equations.inflow_paper(0.01, 0.02, 15.0, 0.0)
    exact = equations.inflow_exact(0.01, 0.02, 15.0, 0.0)
    np.testing.assert_allclose(small, paper, rtol=1e-15)
    np.testing.assert_allclose(small, exact, rtol=1e-6)
    theta0 = math.radians(10)
    angle = equations.inflow_exact(1.0, 0.0, 15.0, theta0)[0]
    # w, v in the frame pitched by θ₀: the flow seen by the strip, (U + v cosθ₀ − w sinθ₀,
    # w cosθ₀ + v sinθ₀)
    assert angle == pytest.approx(math.atan2(math.cos(theta0), 15.0 - math.sin(theta0)))
