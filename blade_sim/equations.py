"""The model's point-wise equations, written once for all three right-hand sides.

Each function is one of the paper's equations at one point (one strip, the root) on plain
floats. The three right-hand sides share them (issue 18: "one set of equations"):

* the compiled single-trajectory kernel (:func:`blade_sim.kernel.rhs_into`) calls them per strip;
* the compiled ensemble kernel (:func:`blade_sim.kernel_ensemble.rhs_batch`) calls them per strip
  and per trajectory, inside its loops over the batch;
* the readable reference (:mod:`blade_sim.system`, :mod:`blade_sim.aero`, :mod:`blade_sim.root`)
  calls the same Python functions (``.py_func``, no compilation) on numpy arrays: they use only
  arithmetic and numpy ufuncs, so they broadcast.

What stays written per path is the linear algebra around them (the Galerkin projections, the
stiffness and mass products, the mass-matrix solve) and the loop structure. A change to the
physics is a change here; ``tests/unit/blade_sim/test_kernel.py`` and ``test_ensemble.py`` still
compare the three paths on random states.

Units SI, angles in radians, real time t (t_τ = b/U is the paper's reduced-time factor).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["INFLOW_FORMS", "ONERA_COEFFICIENTS", "root_spring_excess", "inflow_small_angle",
           "inflow_paper", "inflow_exact", "inflow_angle", "angle_of_attack",
           "onera_coefficient_parts", "strip_loads", "circulatory_lift_rate",
           "stall_parameters", "stall_state_rates", "polar_deficits"]

#: Inlined into the callers by numba (``inline="always"``, at the IR level). As ordinary calls,
#: LLVM kept them as calls: the batch right-hand side then took 0.43 µs per trajectory and the
#: single one 1.19 µs, against 0.26 and 1.03 µs inlined (model II, 64 trajectories, measured in
#: one process); the first compilation is unchanged (blade_sim.warmup about 91 s).
_JIT = {"cache": True, "error_model": "numpy", "inline": "always"}

#: The inflow-angle forms of Eq. 5 (physics.md U12), by their integer code in the kernels.
INFLOW_FORMS = ("small_angle", "paper", "exact")

#: The order of the ONERA coefficient vector (aero.OneraCoefficients.vector, KernelModel.coef).
ONERA_COEFFICIENTS = ("s_lift", "kv_lift", "sigma_lift", "lambda_lift", "alpha_lift",
                      "lift_curve_slope", "s_moment", "sigma_moment", "kv_moment", "s_drag",
                      "r0", "r2", "a0", "a2", "e0", "e2")
(S_L, KV_L, SIGMA_L, LAMBDA_L, ALPHA_L, A0, S_M, SIGMA_M, KV_M, S_D,
 R0, R2, STALL_A0, STALL_A2, E0, E2) = range(len(ONERA_COEFFICIENTS))


@njit(**_JIT)
def root_spring_excess(twist, band_lo, band_hi, preload, stiffness):
    """M_k(Δ) − K_φ Δ [N m]: what freeplay and preload add to the linear root spring (Eq. 4;
    the linear part K_φ b bᵀ sits in the stiffness matrix). Δ = φ(0) − θ, the spring twist."""
    return preload - stiffness * np.minimum(np.maximum(twist, band_lo), band_hi)


@njit(**_JIT)
def inflow_small_angle(wdot, vdot, airspeed, setting_angle):
    """φ_λ = ẇ/(U + v̇) and its partials (∂/∂ẇ, ∂/∂v̇) (Eq. 5, small angles; the default)."""
    d = airspeed + vdot
    return wdot / d, 1.0 / d, -wdot / (d * d)


@njit(**_JIT)
def inflow_paper(wdot, vdot, airspeed, setting_angle):
    """φ_λ = ẇ/(U + v̇ + ẇθ₀) as printed in Eq. 5, and its partials (∂/∂ẇ, ∂/∂v̇)."""
    d = airspeed + vdot + wdot * setting_angle
    return wdot / d, (airspeed + vdot) / (d * d), -wdot / (d * d)


@njit(**_JIT)
def inflow_exact(wdot, vdot, airspeed, setting_angle):
    """φ_λ = atan2(ẇcosθ₀ + v̇sinθ₀, U + v̇cosθ₀ − ẇsinθ₀) for v, w in the frame pitched by θ₀,
    and its partials (∂/∂ẇ, ∂/∂v̇)."""
    cs, sn = np.cos(setting_angle), np.sin(setting_angle)
    num = wdot * cs + vdot * sn
    den = airspeed + vdot * cs - wdot * sn
    r2 = num * num + den * den
    return np.arctan2(num, den), (cs * den + sn * num) / r2, (sn * den - cs * num) / r2


@njit(**_JIT)
def inflow_angle(form, wdot, vdot, airspeed, setting_angle):
    """The inflow angle of form ``form`` (an index into :data:`INFLOW_FORMS`)."""
    if form == 0:
        return inflow_small_angle(wdot, vdot, airspeed, setting_angle)
    if form == 1:
        return inflow_paper(wdot, vdot, airspeed, setting_angle)
    return inflow_exact(wdot, vdot, airspeed, setting_angle)


@njit(**_JIT)
def angle_of_attack(setting_angle, phi, phi_dot, inflow, d_inflow_dv, table_acceleration):
    """α = θ₀ + φ − φ_λ and the part of α̇ that does not depend on q̈ (Eq. 5):
    α̇₀ = φ̇ − ∂φ_λ/∂v̇ · v̈_b (the blade's own v̈, ẅ enter through ∂φ_λ/∂ẇ, ∂φ_λ/∂v̇ · q̈)."""
    return setting_angle + phi - inflow, phi_dot - d_inflow_dv * table_acceleration


@njit(**_JIT)
def onera_coefficient_parts(coef, zero_lift_drag, drag_quadratic, zero_lift_moment, tt, alpha,
                            phi_dot, c_lgamma, c_lb, c_db, c_mb):
    """The affine split of the strip coefficients (C_l, C_d, C_m about c/4) in α̇ and φ̈
    (Eqs. 7 and 14): C = base + ∂C/∂α̇ · α̇ + ∂C/∂φ̈ · φ̈.

    Returns (base_l, base_d, base_m, ∂C_l/∂α̇, ∂C_d/∂α̇, ∂C_m/∂α̇, ∂C_l/∂φ̈, ∂C_m/∂φ̈)
    (∂C_d/∂φ̈ = 0); ``coef`` is the ONERA vector (:data:`ONERA_COEFFICIENTS`), t_τ = b/U.
    """
    base_l = c_lgamma + c_lb
    base_d = zero_lift_drag + drag_quadratic * alpha * alpha + c_db
    base_m = zero_lift_moment + coef[SIGMA_M] * tt * phi_dot + c_mb
    return (base_l, base_d, base_m, coef[S_L] * tt, coef[S_D] * tt * alpha, coef[S_M] * tt,
            coef[KV_L] * tt * tt, coef[KV_M] * tt * tt)


@njit(**_JIT)
def strip_loads(pressure, chord, d_ac, inflow, setting_angle, c_l, c_d, c_m):
    """Eq. 5: the loads per unit span (dF_v, dF_w, dM_x) of the coefficients (C_l, C_d, C_m),
    with the lever φ_λ − θ₀ between the flow and the blade frame and the moment transferred
    from c/4 to the elastic axis (d_ac aft). ``pressure`` is ½ρU²."""
    pc = pressure * chord
    lever = inflow - setting_angle
    f_w = pc * (c_l - lever * c_d)
    f_v = pc * (-c_d - lever * c_l)
    return f_v, f_w, pc * chord * c_m + d_ac * f_w


@njit(**_JIT)
def circulatory_lift_rate(coef, tt, alpha, phi_dot, c_lgamma, alpha_dot, phi_ddot):
    """Ċ_lγ of Eq. 8 in real time: t_τ Ċ_lγ + λ C_lγ = λ(a₀α + σ t_τ φ̇) + α_L(t_τ a₀ α̇ +
    t_τ² σ φ̈)."""
    a0, sigma = coef[A0], coef[SIGMA_L]
    return (coef[LAMBDA_L] * (a0 * alpha + sigma * tt * phi_dot - c_lgamma)
            + coef[ALPHA_L] * (tt * a0 * alpha_dot + tt * tt * sigma * phi_ddot)) / tt


@njit(**_JIT)
def stall_parameters(coef, lift_deficit):
    """(r, a, e) of Eq. 9 driven by the lift deficit ΔC_L (physics.md §4.4, U2/U3):
    √r = r₀ + r₂ΔC_L², a = a₀ + a₂ΔC_L², e = e₀ + e₂ΔC_L²."""
    dcl2 = lift_deficit * lift_deficit
    root_r = coef[R0] + coef[R2] * dcl2
    return (root_r * root_r, coef[STALL_A0] + coef[STALL_A2] * dcl2,
            coef[E0] + coef[E2] * dcl2)


@njit(**_JIT)
def stall_state_rates(r, damping, e, paper_form, tt, deficit, deficit_slope, alpha_dot, c_b,
                      c_b_dot):
    """(Ċ_zb, C̈_zb) of Eq. 9 for one load z in real time:
    t_τ² C̈_zb + a t_τ Ċ_zb + r C_zb = −(r ΔC_z + e t_τ ∂ΔC_z/∂α α̇) (Petot), or the paper's
    literal −r(ΔC_z + e t_τ ∂ΔC_z/∂α α̇) when ``paper_form``."""
    rate_term = e * tt * deficit_slope * alpha_dot
    if paper_form:
        forcing = -r * (deficit + rate_term)
    else:
        forcing = -(r * deficit + rate_term)
    return c_b_dot, (forcing - damping * tt * c_b_dot - r * c_b) / (tt * tt)


@njit(**_JIT)
def polar_deficits(polar_x, polar_c, end_slopes, alpha):
    """ΔC(α) and ∂ΔC/∂α of (lift, drag, moment) from the PCHIP coefficients of
    :class:`blade_sim.aero.StallDeficits` (``polar_c[k, interval, z]``, scipy's layout), extended
    linearly beyond the table as it is. Scalar ``alpha``; the compiled kernels' form of the
    reference's scipy evaluation. Returns (ΔC_l, ΔC_d, ΔC_m, ∂ΔC_l/∂α, ∂ΔC_d/∂α, ∂ΔC_m/∂α)."""
    lo, hi = polar_x[0], polar_x[-1]
    a = min(max(alpha, lo), hi)
    i = np.searchsorted(polar_x, a, side="right") - 1
    i = min(max(i, 0), polar_x.size - 2)
    d = a - polar_x[i]
    v0, s0 = _cubic(polar_c, i, 0, d)
    v1, s1 = _cubic(polar_c, i, 1, d)
    v2, s2 = _cubic(polar_c, i, 2, d)
    if alpha < lo:
        return (v0 + end_slopes[0, 0] * (alpha - lo), v1 + end_slopes[0, 1] * (alpha - lo),
                v2 + end_slopes[0, 2] * (alpha - lo), end_slopes[0, 0], end_slopes[0, 1],
                end_slopes[0, 2])
    if alpha > hi:
        return (v0 + end_slopes[1, 0] * (alpha - hi), v1 + end_slopes[1, 1] * (alpha - hi),
                v2 + end_slopes[1, 2] * (alpha - hi), end_slopes[1, 0], end_slopes[1, 1],
                end_slopes[1, 2])
    return v0, v1, v2, s0, s1, s2


@njit(**_JIT)
def _cubic(polar_c, i, z, d):
    """Value and slope of the cubic of interval ``i``, load ``z``, at offset ``d``."""
    c0, c1, c2, c3 = polar_c[0, i, z], polar_c[1, i, z], polar_c[2, i, z], polar_c[3, i, z]
    return ((c0 * d + c1) * d + c2) * d + c3, (3.0 * c0 * d + 2.0 * c1) * d + c2
