"""ONERA dynamic-stall aerodynamics on spanwise strips (Eqs. 5-9 and 14, physics.md §4).

Real time t is used throughout; the paper's reduced-time operator is t_τ = b/U (d/dτ = t_τ d/dt).
Per strip, with effective angle of attack α = θ₀ + φ − φ_λ at the reference axis:

* attached lift (Eqs. 7-8):
  :math:`C_{la}=s\\,t_\\tau\\dot\\alpha+k_v t_\\tau^2\\ddot\\phi+C_{l\\gamma}`,
  :math:`t_\\tau\\dot C_{l\\gamma}+\\lambda C_{l\\gamma}=\\lambda(a_0\\alpha+\\sigma t_\\tau\\dot\\phi)
  +\\alpha_L(t_\\tau a_0\\dot\\alpha+t_\\tau^2\\sigma\\ddot\\phi)`;
* attached drag and moment (Eq. 14): :math:`C_{da}=C_{d,att}(\\alpha)+s_d t_\\tau\\alpha\\dot\\alpha`,
  :math:`C_{ma}=C_{m0}+s_m t_\\tau\\dot\\alpha+\\sigma_m t_\\tau\\dot\\phi+k_{vm}t_\\tau^2\\ddot\\phi`;
* stall part of each load z (Eq. 9, Petot form by default):
  :math:`t_\\tau^2\\ddot C_{zb}+a\\,t_\\tau\\dot C_{zb}+r\\,C_{zb}=-(r\\,\\Delta C_z+e\\,t_\\tau
  \\partial_\\alpha\\Delta C_z\\,\\dot\\alpha)`, with r, a, e driven by the lift deficit ΔC_L
  (physics.md §4.4, U2/U3). In steady flow C_zb → −ΔC_z and the static polar is recovered.

Seven states per strip, in this order: C_lγ, C_lb, Ċ_lb, C_db, Ċ_db, C_mb, Ċ_mb (the paper's
q_bl of Eq. 19, reordered). Moments are about c/4 (C_m) and are transferred to the elastic axis
by the strip loads of Eq. 5.

References: Petot (1989) La Rech. Aérosp. 1989-5; Tran & Petot (1981) Vertica 5; Peters (1985)
JAHS 30(3); Theodorsen (1935) NACA Rep. 496.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import PchipInterpolator
from scipy.special import hankel2

from . import equations
from .params import AirfoilParameters, BladeModel

__all__ = [
    "AERO_STATES_PER_STRIP",
    "OneraCoefficients",
    "StallDeficits",
    "StripAerodynamics",
    "inflow_angle",
    "onera_section_frequency_response",
    "theodorsen_function",
    "theodorsen_section_response",
]

FloatArray = NDArray[np.float64]
AERO_STATES_PER_STRIP = 7
# Indices into the (7, NN) aero state block.
CLG, CLB, DCLB, CDB, DCDB, CMB, DCMB = range(7)


@dataclass(frozen=True)
class OneraCoefficients:
    """Numerical ONERA coefficients for one section (physics.md §4.3-4.4).

    ``pitch_axis`` is Theodorsen's a: the reference axis in semichords aft of mid-chord.
    """

    lift_curve_slope: float
    s_lift: float
    kv_lift: float
    sigma_lift: float
    lambda_lift: float
    alpha_lift: float
    s_moment: float
    sigma_moment: float
    kv_moment: float
    s_drag: float
    stall_r: tuple[float, float]
    stall_a: tuple[float, float]
    stall_e: tuple[float, float]
    stall_e_form: str
    pitch_axis: float

    @classmethod
    def theodorsen_consistent(cls, lift_curve_slope: float, pitch_axis: float, *,
                              lambda_lift: float = 0.17, alpha_lift: float = 0.53,
                              s_drag: float = 0.0,
                              stall_r: tuple[float, float] = (0.2, 0.1),
                              stall_a: tuple[float, float] = (0.25, 0.1),
                              stall_e: tuple[float, float] = (0.0, -0.6),
                              stall_e_form: str = "petot") -> OneraCoefficients:
        """Apparent-mass and pitch-rate terms from Theodorsen theory for axis ``a`` (§4.3).

        s = π, k_v = −πa, σ = a₀(½ − a); about c/4: s_m = σ_m = −π/4, k_vm = (π/4)(a − ¼).
        """
        a = pitch_axis
        return cls(lift_curve_slope=lift_curve_slope, s_lift=np.pi, kv_lift=-np.pi * a,
                   sigma_lift=lift_curve_slope * (0.5 - a), lambda_lift=lambda_lift,
                   alpha_lift=alpha_lift, s_moment=-np.pi / 4, sigma_moment=-np.pi / 4,
                   kv_moment=np.pi / 4 * (a - 0.25), s_drag=s_drag, stall_r=stall_r,
                   stall_a=stall_a, stall_e=stall_e, stall_e_form=stall_e_form, pitch_axis=a)

    def vector(self) -> FloatArray:
        """The coefficients in the order of :data:`blade_sim.equations.ONERA_COEFFICIENTS`."""
        return np.array([self.s_lift, self.kv_lift, self.sigma_lift, self.lambda_lift,
                         self.alpha_lift, self.lift_curve_slope, self.s_moment,
                         self.sigma_moment, self.kv_moment, self.s_drag,
                         self.stall_r[0], self.stall_r[1], self.stall_a[0], self.stall_a[1],
                         self.stall_e[0], self.stall_e[1]])

    @classmethod
    def from_model(cls, model: BladeModel) -> OneraCoefficients:
        """Coefficients for a blade file: reference axis per ``onera.reference_axis``."""
        on, bl = model.onera, model.blade
        if on.reference_axis == "elastic_axis":
            # EA lies aerodynamic_centre_offset behind c/4: a = 2 d_ac / c − ½ (EA at 0.30c → −0.4).
            a = 2.0 * bl.aerodynamic_centre_offset / bl.chord - 0.5
        else:
            a = -0.5
        return cls.theodorsen_consistent(
            model.airfoil.lift_curve_slope, a, lambda_lift=on.lambda_lift,
            alpha_lift=on.alpha_lift, s_drag=on.drag_rate, stall_r=on.stall_r,
            stall_a=on.stall_a, stall_e=on.stall_e, stall_e_form=on.stall_e_form)


class StallDeficits:
    """ΔC_z(α) = C_z,linear(α) − C_z,static(α) for lift, drag and moment, and ∂ΔC_z/∂α.

    The linear (attached) curves are C_l = a₀α, C_d = C_d0 + k_dα², C_m = C_m0; ΔC is set to
    zero for |α| ≤ α_st (the paper's stall angle) and interpolated by a C¹ monotone cubic (PCHIP)
    through the table, so the e-term of Eq. 9 sees a continuous slope. Beyond the table ΔC is
    extended linearly.
    """

    def __init__(self, airfoil: AirfoilParameters) -> None:
        polar = airfoil.static_polar
        alpha = polar.alpha
        deficits = np.stack([
            airfoil.lift_curve_slope * alpha - polar.cl,
            airfoil.zero_lift_drag + airfoil.attached_drag_quadratic * alpha**2 - polar.cd,
            airfoil.zero_lift_moment - polar.cm,
        ], axis=1)
        deficits[np.abs(alpha) <= airfoil.stall_angle] = 0.0
        self.airfoil = airfoil
        self._alpha_range = (float(alpha[0]), float(alpha[-1]))
        self._spline = PchipInterpolator(alpha, deficits, axis=0, extrapolate=True)
        self._slope = self._spline.derivative()
        self._end_slopes = self._slope(np.array(self._alpha_range))

    def __call__(self, alpha: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(ΔC, ∂ΔC/∂α), each shaped ``(3, len(alpha))`` for (lift, drag, moment)."""
        lo, hi = self._alpha_range
        inside = np.clip(alpha, lo, hi)
        value = self._spline(inside).T
        slope = self._slope(inside).T
        if np.any(alpha != inside):
            below, above = alpha < lo, alpha > hi
            value = value + np.where(below, self._end_slopes[0][:, None] * (alpha - lo), 0.0)
            value = value + np.where(above, self._end_slopes[1][:, None] * (alpha - hi), 0.0)
            slope = np.where(below, self._end_slopes[0][:, None], slope)
            slope = np.where(above, self._end_slopes[1][:, None], slope)
        return value, slope

    def static_coefficients(self, alpha: FloatArray) -> FloatArray:
        """Static (C_l, C_d, C_m) as the model sees them: linear curve minus ΔC. Shape (3, n)."""
        af = self.airfoil
        alpha = np.asarray(alpha, dtype=float)
        linear = np.stack([af.lift_curve_slope * alpha,
                           af.zero_lift_drag + af.attached_drag_quadratic * alpha**2,
                           np.full_like(alpha, af.zero_lift_moment)])
        return linear - self(alpha)[0]


def inflow_angle(kind: str, wdot: FloatArray, vdot: FloatArray, airspeed: float,
                 setting_angle: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Inflow angle φ_λ and its partials ∂φ_λ/∂ẇ, ∂φ_λ/∂v̇ (Eq. 5; physics.md U12).

    ``kind``: ``"small_angle"`` φ_λ = ẇ/(U+v̇) (default); ``"paper"`` ẇ/(U+v̇+ẇθ₀) as printed;
    ``"exact"`` atan2(ẇcosθ₀+v̇sinθ₀, U+v̇cosθ₀−ẇsinθ₀) for v, w in the frame pitched by θ₀.
    ``vdot`` is the absolute chordwise velocity (blade plus shake table), positive upstream.
    """
    if kind not in equations.INFLOW_FORMS:
        raise ValueError(f"unknown inflow-angle form {kind!r}")
    form = equations.INFLOW_FORMS.index(kind)
    return equations.inflow_angle.py_func(form, wdot, vdot, airspeed, setting_angle)


class StripAerodynamics:
    """ONERA loads and state rates for a set of strips of semichord ``b``.

    Loads are affine in the two "acceleration" inputs α̇ and φ̈ (apparent mass), so the blade
    model can solve for the structural accelerations first. :meth:`coefficient_parts` returns
    that affine split; :meth:`state_rates` the aero-state derivatives once α̇, φ̈ are known.

    Parameters
    ----------
    coefficients : OneraCoefficients
    airfoil : AirfoilParameters
        Attached-flow constants (C_d0, k_d, C_m0) and the static polar.
    semichord : float
        b [m].
    stall : bool
        True for the full ONERA model (Case B); False keeps the stall states at zero (Case A).
    """

    def __init__(self, coefficients: OneraCoefficients, airfoil: AirfoilParameters,
                 semichord: float, *, stall: bool = True) -> None:
        self.c = coefficients
        self.airfoil = airfoil
        self.deficits = StallDeficits(airfoil) if stall else None
        self.semichord = semichord

    @property
    def stall(self) -> bool:
        """True when the second-order stall equations are active (Case B)."""
        return self.deficits is not None

    def coefficient_parts(self, airspeed: float, alpha: FloatArray, phi_dot: FloatArray,
                          states: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(C_base, ∂C/∂α̇, ∂C/∂φ̈), each (3, NN) for (C_l, C_d, C_m about c/4)."""
        af = self.airfoil
        tt = self.semichord / airspeed
        parts = equations.onera_coefficient_parts.py_func(
            self.c.vector(), af.zero_lift_drag, af.attached_drag_quadratic, af.zero_lift_moment,
            tt, alpha, phi_dot, states[CLG], states[CLB], states[CDB], states[CMB])
        shape = np.shape(alpha)
        base = np.stack([np.broadcast_to(p, shape) for p in parts[:3]])
        d_alpha_dot = np.stack([np.broadcast_to(p, shape) for p in parts[3:6]])
        d_phi_ddot = np.stack([np.broadcast_to(p, shape) for p in (parts[6], 0.0, parts[7])])
        return base, d_alpha_dot, d_phi_ddot

    def coefficients(self, airspeed: float, alpha: FloatArray, alpha_dot: FloatArray,
                     phi_dot: FloatArray, phi_ddot: FloatArray, states: FloatArray) -> FloatArray:
        """Total (C_l, C_d, C_m about c/4), shape (3, NN)."""
        base, da, dp = self.coefficient_parts(airspeed, alpha, phi_dot, states)
        return base + da * alpha_dot + dp * phi_ddot

    def state_rates(self, airspeed: float, alpha: FloatArray, alpha_dot: FloatArray,
                    phi_dot: FloatArray, phi_ddot: FloatArray, states: FloatArray) -> FloatArray:
        """Time derivatives of the (7, NN) aero states (Eqs. 8 and 9 in real time)."""
        coef = self.c.vector()
        tt = self.semichord / airspeed
        rates = np.zeros_like(states)
        rates[CLG] = equations.circulatory_lift_rate.py_func(coef, tt, alpha, phi_dot,
                                                             states[CLG], alpha_dot, phi_ddot)
        if self.deficits is None:
            return rates
        deficit, slope = self.deficits(alpha)
        r, damping, e = equations.stall_parameters.py_func(coef, deficit[0])
        paper_form = self.c.stall_e_form == "paper"
        for row, (value, deriv) in enumerate(((CLB, DCLB), (CDB, DCDB), (CMB, DCMB))):
            rates[value], rates[deriv] = equations.stall_state_rates.py_func(
                r, damping, e, paper_form, tt, deficit[row], slope[row], alpha_dot,
                states[value], states[deriv])
        return rates


# ---------------------------------------------------------------------------------------------
# Frequency-domain references
# ---------------------------------------------------------------------------------------------


def theodorsen_function(k: FloatArray | float) -> NDArray[np.complex128]:
    """Theodorsen's C(k) = H₁⁽²⁾(k) / (H₁⁽²⁾(k) + i H₀⁽²⁾(k)) (NACA Rep. 496), k = bω/U > 0."""
    k = np.asarray(k, dtype=float)
    h1, h0 = hankel2(1, k), hankel2(0, k)
    return h1 / (h1 + 1j * h0)


def theodorsen_section_response(k: FloatArray | float, pitch_axis: float,
                                lift_curve_slope: float = 2.0 * np.pi,
                                ) -> dict[str, NDArray[np.complex128]]:
    """Theodorsen's harmonic lift and moment about the pitch axis (NACA Rep. 496).

    The classical result (Bisplinghoff, Ashley & Halfman 1955, Eq. 5-308), with h down:

    .. math:: L=\\pi\\rho b^2(\\ddot h+U\\dot\\alpha-ba\\ddot\\alpha)+2\\pi\\rho UbC(k)Q,\\quad
              M_a=\\pi\\rho b^2[ba\\ddot h-Ub(\\tfrac12-a)\\dot\\alpha-b^2(\\tfrac18+a^2)\\ddot\\alpha]
              +2\\pi\\rho Ub^2(a+\\tfrac12)C(k)Q,

    Q = ḣ + Uα + b(½−a)α̇, returned as C_l = L/(ρU²b) and C_m = M_a/(2ρU²b²) for pitch
    φ = e^{iωt} about axis ``a`` (per rad) and plunge w = b e^{iωt} positive up (per unit w/b).
    ``lift_curve_slope`` replaces 2π in the circulatory terms (lift-slope-corrected Theodorsen).
    """
    k = np.asarray(k, dtype=float)
    ck = theodorsen_function(k) * lift_curve_slope / (2.0 * np.pi)
    a = pitch_axis
    ik = 1j * k
    # pitch: α = 1, α' = ik, α'' = −k², h = 0
    cl_pitch = np.pi * ik + np.pi * a * k**2 + 2.0 * np.pi * ck * (1.0 + (0.5 - a) * ik)
    cm_pitch = (0.5 * np.pi * (-(0.5 - a) * ik + (0.125 + a**2) * k**2)
                + np.pi * (a + 0.5) * ck * (1.0 + (0.5 - a) * ik))
    # plunge w = b e^{iωt} up, i.e. h/b = −1: h' = −ik, h'' = k²
    cl_plunge = np.pi * k**2 + 2.0 * np.pi * ck * (-ik)
    cm_plunge = 0.5 * np.pi * a * k**2 + np.pi * (a + 0.5) * ck * (-ik)
    return {"cl_pitch": cl_pitch, "cm_pitch": cm_pitch, "cl_plunge": cl_plunge,
            "cm_plunge": cm_plunge}


def onera_section_frequency_response(strip: StripAerodynamics, k: FloatArray | float,
                                     airspeed: float = 20.0) -> dict[str, NDArray[np.complex128]]:
    """Harmonic C_l, C_m of the attached-flow ONERA strip model, from its own state equations.

    The production methods :meth:`StripAerodynamics.state_rates` and
    :meth:`~StripAerodynamics.coefficients` are linearised exactly (they are affine in attached
    flow) about rest, giving a state-space model ẋ = Ax + Bu, y = Cx + Du with input
    u = (α, α̇, φ̇, φ̈); it is then evaluated at s = iω, ω = kU/b. The result is independent of
    ``airspeed`` (the model is self-similar in k). Keys as in :func:`theodorsen_section_response`;
    the moment is transferred from c/4 to the reference axis a: C_m,a = C_m,c/4 + (a+½)/2 C_l.
    """
    if strip.stall:
        raise ValueError("the frequency response is defined for the attached-flow model (stall off)")
    k = np.atleast_1d(np.asarray(k, dtype=float))
    b, u_air = strip.semichord, airspeed
    n_states = AERO_STATES_PER_STRIP
    zero_u = np.zeros(4)

    def rates(x: FloatArray, u: FloatArray) -> FloatArray:
        st = x.reshape(n_states, 1)
        return strip.state_rates(u_air, u[:1], u[1:2], u[2:3], u[3:4], st).ravel()

    def outputs(x: FloatArray, u: FloatArray) -> FloatArray:
        st = x.reshape(n_states, 1)
        cl, _cd, cm = strip.coefficients(u_air, u[:1], u[1:2], u[2:3], u[3:4], st)[:, 0]
        return np.array([cl, cm + 0.5 * (strip.c.pitch_axis + 0.5) * cl])

    x0 = np.zeros(n_states)
    f0, y0 = rates(x0, zero_u), outputs(x0, zero_u)
    eye_x, eye_u = np.eye(n_states), np.eye(4)
    a_mat = np.column_stack([rates(eye_x[i], zero_u) - f0 for i in range(n_states)])
    b_mat = np.column_stack([rates(x0, eye_u[i]) - f0 for i in range(4)])
    c_mat = np.column_stack([outputs(eye_x[i], zero_u) - y0 for i in range(n_states)])
    d_mat = np.column_stack([outputs(x0, eye_u[i]) - y0 for i in range(4)])

    result: dict[str, list[complex]] = {key: [] for key in
                                        ("cl_pitch", "cm_pitch", "cl_plunge", "cm_plunge")}
    for kk in k:
        s = 1j * kk * u_air / b
        transfer = c_mat @ np.linalg.solve(s * np.eye(n_states) - a_mat, b_mat) + d_mat
        # pitch φ = e^{st}: α = 1, α̇ = s, φ̇ = s, φ̈ = s²
        pitch = transfer @ np.array([1.0, s, s, s**2])
        # plunge w = b e^{st} (positive up): α = −ẇ/U = −s b/U, α̇ = −s² b/U, φ = 0
        plunge = transfer @ np.array([-s * b / u_air, -(s**2) * b / u_air, 0.0, 0.0])
        result["cl_pitch"].append(pitch[0])
        result["cm_pitch"].append(pitch[1])
        result["cl_plunge"].append(plunge[0])
        result["cm_plunge"].append(plunge[1])
    return {key: np.asarray(v) for key, v in result.items()}
