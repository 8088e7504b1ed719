"""Compiled fast path: the right-hand side of :class:`blade_sim.system.BladeSystem` and the
sample loop (the exponential step, or RK4) in numba.

This is the same model, not another one. :func:`pack` copies the matrices, mode values and
coefficients that :class:`~blade_sim.system.BladeSystem` has already assembled (so parameters and
Galerkin integrals have one source), and :func:`rhs` evaluates the same point-wise equations as
the readable ``BladeSystem.accelerations``: the functions of :mod:`blade_sim.equations`, which
both call (the strip kinematics, ONERA coefficients and state rates, strip loads, root spring).
What :func:`rhs_into` writes out itself is the linear algebra around them, loop by loop.
``tests/unit/blade_sim/test_kernel.py`` compares the two on random states to round-off.

What stays in Python: evaluating the excitation waveforms (they are sampled at the RK4 stage
times for a block of samples, vectorised). Freeplay band-edge crossings are located in the kernel
(:func:`_substep_with_events`, the compiled twin of ``Integrator._substep``, with a port of
scipy's brentq); a partial RK4 step takes the excitation at its stage times by quadratic
interpolation through the substep's three stage values (error O(h³), ~1e-12 rad for a 12 Hz cam
at h = 0.25 ms). The per-call functions work in caller-owned scratch arrays (:func:`rhs_into`),
so the sample loop allocates nothing.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from . import equations as eq
from .aero import AERO_STATES_PER_STRIP
from .system import BladeSystem

__all__ = ["KernelModel", "METHODS", "pack", "rhs", "rhs_into", "rhs_jacobian", "rk4_step",
           "step_into", "etd_coefficients", "new_tables", "integrate_block",
           "new_workspace", "new_step_scratch",
           "STATUS_DONE", "STATUS_EVENT", "STATUS_NONFINITE", "STATUS_LIMIT"]

FloatArray = NDArray[np.float64]

STATUS_DONE, STATUS_EVENT, STATUS_NONFINITE, STATUS_LIMIT = 0, 1, 2, 3

#: numba options of every kernel function. ``error_model="numpy"``: a division by zero gives
#: inf/NaN (which the sample check reports) instead of a per-division Python-style test.
_JIT = {"cache": True, "error_model": "numpy"}
#: The same, inlined into the caller at the numba IR level: the right-hand side inside the RK4
#: step. A call that passes the :class:`KernelModel` (about twenty arrays, each referenced and
#: released) costs ~0.2 µs, a third of the right-hand side, so the RK4 step makes one such call,
#: not four. (Inlining the RK4 step as well into its callers gained another ~10 % but took the
#: first compilation from ~20 s to ~160 s.)
_INLINE = {**_JIT, "inline": "always"}
#: The integration methods of :func:`pack`.
METHODS = ("exponential", "rk4")
#: Columns of the per-mode coefficient table of :func:`etd_coefficients`.
ETD_COLUMNS = 16


class KernelModel(NamedTuple):
    """Everything the compiled right-hand side needs, as plain arrays and scalars."""

    n: int
    nn: int
    mass: FloatArray
    mass_inverse: FloatArray
    stiffness: FloatArray
    damping: FloatArray
    damped: bool
    geometric: FloatArray
    geometric_coefficient: float
    root: FloatArray
    has_spring: bool
    spring_stiffness: float
    band_lo: float
    band_hi: float
    preload: float
    lateral_inertia: FloatArray
    aero_enabled: bool
    span: float
    chord: float
    d_ac: float
    semichord: float
    density: float
    theta0: float
    psi: FloatArray
    theta: FloatArray
    project_bending: FloatArray
    project_torsion: FloatArray
    coef: FloatArray  # the ONERA vector, in the order of equations.ONERA_COEFFICIENTS
    e_paper: bool
    inflow: int
    cd0: float
    kd: float
    cm0: float
    stall: bool
    polar_x: FloatArray
    polar_c: FloatArray
    polar_end_slopes: FloatArray  # (2, 3)
    output_matrix: FloatArray
    deflection_rows: NDArray[np.int64]
    twist_rows: NDArray[np.int64]
    exponential: bool           # the step: exponential RK4 (ETDRK4) or classical RK4
    modal_shapes: FloatArray    # X, mass-normalised in-vacuo modes of (K, M): q = X η
    modal_projection: FloatArray  # Xᵀ M: η = Xᵀ M q
    modal_omega: FloatArray     # ω_j [rad/s]
    modal_zeta: FloatArray      # ζ_j (the modal damping of StructuralModel)


def pack(system: BladeSystem, *, method: str = "exponential") -> KernelModel:
    """Copy a system's assembled model into a :class:`KernelModel` (airspeed is passed per call).

    ``method`` chooses the step of :func:`step_into`: ``"exponential"`` (the linear in-vacuo
    structure integrated exactly, :func:`etd_coefficients`) or ``"rk4"``.
    """
    if method not in METHODS:
        raise ValueError(f"method={method!r} must be one of {METHODS}")
    st = system.structure
    omega, shapes = st.modal_basis()
    if method == "exponential" and not np.all(np.isfinite(omega)):
        raise ValueError("the exponential step needs a positive-definite structural stiffness "
                         f"(in-vacuo ω² ≤ 0 in {int(np.sum(~np.isfinite(omega)))} mode(s)); "
                         "use method='rk4'")
    aero = system.aero
    c = aero.c
    af = system.model.airfoil
    spring = st.spring
    if aero.deficits is not None:
        spline = aero.deficits._spline  # noqa: SLF001  (the same PCHIP, not a refit)
        polar_x = np.ascontiguousarray(spline.x, dtype=float)
        polar_c = np.ascontiguousarray(spline.c, dtype=float)
        end_slopes = np.ascontiguousarray(aero.deficits._end_slopes, dtype=float)  # noqa: SLF001
    else:
        polar_x = np.zeros(2)
        polar_c = np.zeros((4, 1, 3))
        end_slopes = np.zeros((2, 3))
    channels = system.output_channels
    return KernelModel(
        n=st.n, nn=system.layout.strips,
        mass=st.mass.copy(), mass_inverse=np.linalg.inv(st.mass),
        stiffness=st.stiffness.copy(), damping=st.damping.copy(),
        damped=bool(np.any(st.damping != 0.0)),
        geometric=np.ascontiguousarray(st.integrals.geometric),
        geometric_coefficient=st.geometric_coefficient if st.geometric_nonlinearity else 0.0,
        root=st.root_vector.copy(), has_spring=spring is not None,
        spring_stiffness=spring.stiffness if spring else 0.0,
        band_lo=spring.band[0] if spring else 0.0, band_hi=spring.band[1] if spring else 0.0,
        preload=spring.preload if spring else 0.0,
        lateral_inertia=system._lateral_inertia.copy(),  # noqa: SLF001
        aero_enabled=system.aerodynamics_on,
        span=system.model.blade.span, chord=system.model.blade.chord,
        d_ac=system.model.blade.aerodynamic_centre_offset, semichord=aero.semichord,
        density=system.model.environment.air_density, theta0=system.setting_angle,
        psi=np.ascontiguousarray(system._psi), theta=np.ascontiguousarray(system._theta),  # noqa: SLF001
        project_bending=np.ascontiguousarray(system._project_bending),  # noqa: SLF001
        project_torsion=np.ascontiguousarray(system._project_torsion),  # noqa: SLF001
        coef=c.vector(),
        e_paper=c.stall_e_form == "paper",
        inflow=eq.INFLOW_FORMS.index(system.model.onera.inflow_angle),
        cd0=af.zero_lift_drag, kd=af.attached_drag_quadratic, cm0=af.zero_lift_moment,
        stall=aero.deficits is not None,
        polar_x=polar_x, polar_c=polar_c, polar_end_slopes=end_slopes,
        output_matrix=np.ascontiguousarray(system._output_matrix),  # noqa: SLF001
        deflection_rows=np.array([channels.index("tip_lag"), channels.index("tip_flap")]),
        twist_rows=np.array([channels.index("tip_twist"), channels.index("root_pitch")]),
        exponential=method == "exponential",
        modal_shapes=np.ascontiguousarray(shapes),
        modal_projection=np.ascontiguousarray(shapes.T @ st.mass),
        modal_omega=np.ascontiguousarray(omega),
        modal_zeta=np.full(omega.size, system.model.blade.structural_damping_ratio),
    )


@njit(**_JIT)
def rhs_jacobian(km: KernelModel, airspeed: float, y: FloatArray, steps: FloatArray
                 ) -> FloatArray:
    """∂ẏ/∂y at ``y`` by central differences of :func:`rhs` (step ``steps[j]`` for state j),
    no excitation: the whole matrix in one compiled call (stability.jacobian)."""
    size = y.size
    jac = np.empty((size, size))
    plus = y.copy()
    minus = y.copy()
    for j in range(size):
        h = steps[j]
        plus[j] = y[j] + h
        minus[j] = y[j] - h
        column = (rhs(km, airspeed, plus, 0.0, 0.0, 0.0)
                  - rhs(km, airspeed, minus, 0.0, 0.0, 0.0)) / (2.0 * h)
        for i in range(size):
            jac[i, j] = column[i]
        plus[j] = y[j]
        minus[j] = y[j]
    return jac


@njit(**_JIT)
def new_workspace(km: KernelModel) -> FloatArray:
    """The scratch array :func:`rhs_into` needs (so the sample loop allocates nothing).

    Rows: the added-mass matrix (3N), ∂α/∂q̈ per strip (NN), then four vectors. A 2-D array and
    not a reshaped 1-D one: in numba a reshape per call costs more than the mass matrix solve.
    """
    n3, nn = 3 * km.n, km.nn
    return np.empty((n3 + nn + 4, max(n3, nn)))


@njit(**_JIT)
def rhs(km: KernelModel, airspeed: float, y: FloatArray, cam_pitch: float,
        table_velocity: float, table_acceleration: float, gust: float = 0.0) -> FloatArray:
    """ẏ for state ``y`` with the excitation values (θ, v̇_b, v̈_b) and the vertical gust
    w_g [m/s] at that instant."""
    ydot = np.empty(y.size)
    rhs_into(km, airspeed, y, cam_pitch, table_velocity, table_acceleration, ydot,
             new_workspace(km), gust)
    return ydot


@njit(**_JIT)
def _solve_in_place(m: FloatArray, x: FloatArray) -> None:
    """Gaussian elimination with partial pivoting (small dense systems): overwrites ``m`` and
    leaves the solution in ``x``."""
    n = x.size
    for k in range(n):
        p = k
        big = abs(m[k, k])
        for i in range(k + 1, n):
            if abs(m[i, k]) > big:
                big = abs(m[i, k])
                p = i
        if p != k:
            for j in range(n):
                tmp = m[k, j]
                m[k, j] = m[p, j]
                m[p, j] = tmp
            tmp = x[k]
            x[k] = x[p]
            x[p] = tmp
        pivot = m[k, k]
        for i in range(k + 1, n):
            f = m[i, k] / pivot
            if f != 0.0:
                for j in range(k, n):
                    m[i, j] -= f * m[k, j]
                x[i] -= f * x[k]
    for k in range(n - 1, -1, -1):
        s = x[k]
        for j in range(k + 1, n):
            s -= m[k, j] * x[j]
        x[k] = s / m[k, k]


@njit(**_INLINE)
def rhs_into(km: KernelModel, airspeed: float, y: FloatArray, cam_pitch: float,
             table_velocity: float, table_acceleration: float, ydot: FloatArray,
             work: FloatArray, gust: float) -> None:
    """:func:`rhs` written into ``ydot``, with ``work`` (:func:`new_workspace`) as scratch.
    ``gust`` is the vertical gust w_g [m/s] (upward), uniform over the span: it enters the
    inflow as a downward blade velocity (BladeSystem._affine_parts)."""
    n = km.n
    n3 = 3 * n
    nn = km.nn
    q = y[:n3]
    qd = y[n3:2 * n3]
    aero = y[2 * n3:]
    mass = work[:n3, :n3]
    j_alpha = work[n3:n3 + nn, :n3]
    row = n3 + nn
    force = work[row, :n3]
    alpha_arr = work[row + 1, :nn]
    alpha_dot0 = work[row + 2, :nn]
    phi_dot_arr = work[row + 3, :nn]
    for i in range(n3):
        acc = 0.0
        for j in range(n3):
            acc -= km.stiffness[i, j] * q[j]
        if km.damped:
            for j in range(n3):
                acc -= km.damping[i, j] * qd[j]
        force[i] = acc
    c = km.geometric_coefficient
    if c != 0.0:
        k = km.geometric
        for i in range(n):
            for j in range(n):
                for l in range(n):
                    kijl = c * k[i, j, l]
                    force[j] -= kijl * q[2 * n + i] * q[n + l]          # V_j rows
                    force[n + l] -= kijl * q[2 * n + i] * q[j]          # W_l rows
                    force[2 * n + i] -= kijl * q[j] * q[n + l]          # Φ_i rows
    if km.has_spring:
        twist = -cam_pitch
        for i in range(n3):
            twist += km.root[i] * q[i]
        nonlinear = eq.root_spring_excess(twist, km.band_lo, km.band_hi, km.preload,
                                          km.spring_stiffness)
        for i in range(n3):
            force[i] += km.root[i] * (km.spring_stiffness * cam_pitch - nonlinear)
    for i in range(n3):
        force[i] += km.lateral_inertia[i] * table_acceleration

    for i in range(n3):
        ydot[i] = qd[i]
    if not (km.aero_enabled and airspeed > 0.0):
        for i in range(n3):
            acc = 0.0
            for j in range(n3):
                acc += km.mass_inverse[i, j] * force[j]
            ydot[n3 + i] = acc
        for i in range(2 * n3, y.size):
            ydot[i] = 0.0
        return

    for i in range(n3):
        for j in range(n3):
            mass[i, j] = km.mass[i, j]
    cf = km.coef
    U = airspeed
    tt = km.semichord / U
    pressure = 0.5 * km.density * U * U
    chord = km.chord
    R = km.span
    for l in range(nn):
        vdot = table_velocity
        wdot = -gust
        phi = 0.0
        phi_dot = 0.0
        for j in range(n):
            vdot += R * km.psi[l, j] * qd[j]
            wdot += R * km.psi[l, j] * qd[n + j]
            phi += km.theta[l, j] * q[2 * n + j]
            phi_dot += km.theta[l, j] * qd[2 * n + j]
        inflow, d_dw, d_dv = eq.inflow_angle(km.inflow, wdot, vdot, U, km.theta0)
        alpha, a_dot0 = eq.angle_of_attack(km.theta0, phi, phi_dot, inflow, d_dv,
                                           table_acceleration)
        alpha_arr[l] = alpha
        alpha_dot0[l] = a_dot0
        phi_dot_arr[l] = phi_dot
        for j in range(n):
            j_alpha[l, j] = -d_dv * R * km.psi[l, j]
            j_alpha[l, n + j] = -d_dw * R * km.psi[l, j]
            j_alpha[l, 2 * n + j] = 0.0
        base_l, base_d, base_m, da_l, da_d, da_m, dp_l, dp_m = eq.onera_coefficient_parts(
            cf, km.cd0, km.kd, km.cm0, tt, alpha, phi_dot, aero[l], aero[1 * nn + l],
            aero[3 * nn + l], aero[5 * nn + l])
        fv0, fw0, mx0 = eq.strip_loads(pressure, chord, km.d_ac, inflow, km.theta0,
                                       base_l + da_l * a_dot0, base_d + da_d * a_dot0,
                                       base_m + da_m * a_dot0)
        for i in range(n):
            force[i] += km.project_bending[i, l] * fv0
            force[n + i] += km.project_bending[i, l] * fw0
            force[2 * n + i] += km.project_torsion[i, l] * mx0
        # gradient of the loads with respect to q̈, column by column (the loads are linear in
        # the coefficients, so Eq. 5 of the coefficient gradients is the load gradient)
        for col in range(n3):
            ja = j_alpha[l, col]
            jp = km.theta[l, col - 2 * n] if col >= 2 * n else 0.0
            gv, gw, gx = eq.strip_loads(pressure, chord, km.d_ac, inflow, km.theta0,
                                        da_l * ja + dp_l * jp, da_d * ja, da_m * ja + dp_m * jp)
            for i in range(n):
                mass[i, col] -= km.project_bending[i, l] * gv
                mass[n + i, col] -= km.project_bending[i, l] * gw
                mass[2 * n + i, col] -= km.project_torsion[i, l] * gx
    _solve_in_place(mass, force)
    qdd = force
    for i in range(n3):
        ydot[n3 + i] = qdd[i]

    out = ydot[2 * n3:]
    for l in range(nn):
        alpha = alpha_arr[l]
        a_dot = alpha_dot0[l]
        phi_dd = 0.0
        for col in range(n3):
            a_dot += j_alpha[l, col] * qdd[col]
        for j in range(n):
            phi_dd += km.theta[l, j] * qdd[2 * n + j]
        out[l] = eq.circulatory_lift_rate(cf, tt, alpha, phi_dot_arr[l], aero[l], a_dot, phi_dd)
        if not km.stall:
            for row in range(1, AERO_STATES_PER_STRIP):
                out[row * nn + l] = 0.0
            continue
        dcl, dcd, dcm, scl, scd, scm = eq.polar_deficits(km.polar_x, km.polar_c,
                                                         km.polar_end_slopes, alpha)
        r, damp, e = eq.stall_parameters(cf, dcl)
        for z, deficit, slope in ((0, dcl, scl), (1, dcd, scd), (2, dcm, scm)):
            iv = (1 + 2 * z) * nn + l
            idv = (2 + 2 * z) * nn + l
            rate, rate_dot = eq.stall_state_rates(r, damp, e, km.e_paper, tt, deficit, slope,
                                                  a_dot, aero[iv], aero[idv])
            out[iv] = rate
            out[idv] = rate_dot


# ---------------------------------------------------------------------------------------------
# The exponential step (issue 18, part 3)
#
# Split ẏ = L y + N(t, y), where L is the linear in-vacuo structure with the root spring engaged,
# [[0, I], [−M⁻¹K, −M⁻¹C]], and N = ẏ − L y is everything else (aerodynamics with its added mass,
# the freeplay and preload law, the geometric nonlinearity, the base excitation; the ONERA states
# have L = 0). In the modal coordinates η = Xᵀ M q of (K, M), L is one damped oscillator per mode,
# so its matrix functions are closed-form 2×2 blocks for any step. The step is the exponential
# Runge-Kutta scheme ETDRK4 of Cox & Matthews (J. Comput. Phys. 176, 2002, Eqs. 26-29): exact for
# the linear structure at any h (the 167 Hz mode of model II is neither damped nor detuned at
# h = 1 ms, which RK4 needs four substeps for), exact for constant N (so the static equilibrium
# of the full model is the discrete one), and classical RK4 for the ONERA states (L = 0).
# ---------------------------------------------------------------------------------------------


@njit(**_JIT)
def _phi_functions(z: complex) -> tuple[complex, complex, complex, complex]:
    """φ₀…φ₃ of Cox & Matthews: φ₀ = eᶻ, φ_{k+1}(z) = (φ_k(z) − 1/k!)/z. For |z| < 1, where
    that recurrence cancels, φ₃ comes from its Taylor series Σ zᵐ/(m+3)! (Horner, 17 terms: the
    remainder is below 1/20! < 1e-18) and the others from φ_k = 1/k! + z φ_{k+1}."""
    if abs(z) < 1.0:
        p = 1.0 + 0.0j
        for m in range(16, 0, -1):
            p = 1.0 + (z / (m + 3)) * p
        p3 = p / 6.0
        p2 = 0.5 + z * p3
        p1 = 1.0 + z * p2
        p0 = 1.0 + z * p1
        return p0, p1, p2, p3
    p0 = np.exp(z)
    p1 = (p0 - 1.0) / z
    p2 = (p1 - 1.0) / z
    p3 = (p2 - 0.5) / z
    return p0, p1, p2, p3


@njit(**_JIT)
def _block(value: complex, a: float, b: float, c: float, omega2: float, out: FloatArray,
           column: int, full: bool) -> None:
    """The real 2×2 block f(A) of a damped oscillator A = [[0, 1], [−ω², −2ζω]] whose eigenvalue
    is a + ib (b > 0), from f(a + ib) = ``value``: f(A) = Re f·I + (Im f/b)(A − aI). Writes the
    four entries (``full``) or the two that act on (0, n) (a force on the rate row)."""
    alpha = value.real
    beta = value.imag / b
    if full:
        out[column] = alpha + beta * c          # c = ζω = −a
        out[column + 1] = beta
        out[column + 2] = -beta * omega2
        out[column + 3] = alpha - beta * c
    else:
        out[column] = beta
        out[column + 1] = alpha - beta * c


@njit(**_JIT)
def etd_coefficients(km: KernelModel, tau: float, table: FloatArray) -> None:
    """The per-mode coefficients of one exponential step of length τ into ``table`` (3N, 16):
    columns 0-3 e^{Lτ/2} (a 2×2 block, row-major), 4-5 (τ/2)φ₁(Lτ/2) on a force, 6-9 e^{Lτ},
    10-11 τ(φ₁−3φ₂+4φ₃)(Lτ), 12-13 2τ(φ₂−2φ₃)(Lτ), 14-15 τ(4φ₃−φ₂)(Lτ) on a force."""
    for j in range(km.modal_omega.size):
        w = km.modal_omega[j]
        zeta = km.modal_zeta[j]
        c = zeta * w
        b = w * np.sqrt(1.0 - zeta * zeta)
        lam = complex(-c, b)
        row = table[j]
        h0, h1, _h2, _h3 = _phi_functions(lam * (0.5 * tau))
        _block(h0, -c, b, c, w * w, row, 0, True)
        _block(0.5 * tau * h1, -c, b, c, w * w, row, 4, False)
        f0, f1, f2, f3 = _phi_functions(lam * tau)
        _block(f0, -c, b, c, w * w, row, 6, True)
        _block(tau * (f1 - 3.0 * f2 + 4.0 * f3), -c, b, c, w * w, row, 10, False)
        _block(2.0 * tau * (f2 - 2.0 * f3), -c, b, c, w * w, row, 12, False)
        _block(tau * (4.0 * f3 - f2), -c, b, c, w * w, row, 14, False)


@njit(**_INLINE)
def _modal_force(km: KernelModel, ydot: FloatArray, z: FloatArray, out: FloatArray) -> None:
    """The structural part of N = ẏ − L y in modal coordinates: Xᵀ M q̈ + ω²η + 2ζω η̇ (the
    displacement rows of N are zero), for the stage whose modal state is ``z`` = (η, η̇)."""
    n3 = 3 * km.n
    projection, omega, zeta = km.modal_projection, km.modal_omega, km.modal_zeta
    for j in range(n3):
        acc = 0.0
        for i in range(n3):
            acc += projection[j, i] * ydot[n3 + i]
        w = omega[j]
        out[j] = acc + w * w * z[j] + 2.0 * zeta[j] * w * z[n3 + j]


@njit(**_INLINE)
def _pair_product(matrix: FloatArray, source: FloatArray, out: FloatArray, n3: int) -> None:
    """The two halves of the first 6N entries, each times ``matrix``: out[:3N] = A source[:3N]
    and out[3N:6N] = A source[3N:6N] (displacements and velocities alike)."""
    for i in range(n3):
        acc_q = 0.0
        acc_v = 0.0
        for j in range(n3):
            a = matrix[i, j]
            acc_q += a * source[j]
            acc_v += a * source[n3 + j]
        out[i] = acc_q
        out[n3 + i] = acc_v


@njit(**_INLINE)
def _to_physical(km: KernelModel, z: FloatArray, y: FloatArray) -> None:
    """(q, q̇) = (X η, X η̇) into the first 6N entries of ``y``."""
    _pair_product(km.modal_shapes, z, y, 3 * km.n)


@njit(**_INLINE)
def _to_modal(km: KernelModel, y: FloatArray, z: FloatArray) -> None:
    """(η, η̇) = Xᵀ M (q, q̇)."""
    _pair_product(km.modal_projection, y, z, 3 * km.n)


@njit(**_INLINE)
def _propagate(table: FloatArray, column: int, z: FloatArray, n3: int, out: FloatArray) -> None:
    """out = e^{L·} z with the 2×2 blocks at ``column`` (η, η̇ halves of length 3N)."""
    for j in range(n3):
        eta, rate = z[j], z[n3 + j]
        out[j] = table[j, column] * eta + table[j, column + 1] * rate
        out[n3 + j] = table[j, column + 2] * eta + table[j, column + 3] * rate


@njit(**_INLINE)
def _add_force(table: FloatArray, column: int, force: FloatArray, n3: int, out: FloatArray
               ) -> None:
    """out += φ(L·) (0, force) with the two entries at ``column``."""
    for j in range(n3):
        out[j] += table[j, column] * force[j]
        out[n3 + j] += table[j, column + 1] * force[j]


@njit(**_INLINE)
def _etd_stage(km: KernelModel, table: FloatArray, start: FloatArray, force: FloatArray,
               onera_rate: FloatArray, c: float, y: FloatArray, modal: FloatArray,
               out: FloatArray) -> None:
    """An ETDRK4 stage state into ``out``: the structure e^{Lh/2} ``start`` + (h/2)φ₁(Lh/2)
    ``force`` (modal, kept in ``modal``), the ONERA states y + c·``onera_rate`` (L = 0)."""
    n3 = 3 * km.n
    _propagate(table, 0, start, n3, modal)
    _add_force(table, 4, force, n3, modal)
    _to_physical(km, modal, out)
    for i in range(2 * n3, y.size):
        out[i] = y[i] + c * onera_rate[i]


@njit(**_JIT)
def _step_core(km: KernelModel, U: float, y: FloatArray, h: float, exc: FloatArray,
               out: FloatArray, stages: FloatArray, work: FloatArray, table: FloatArray) -> None:
    """One step of the packed method into ``out``: classical RK4 or ETDRK4 (the section comment
    above; ``table`` is :func:`etd_coefficients` for this h, unused by RK4). ``stages`` is
    (8, size) scratch, ``exc`` as in :func:`rk4_step`.

    Both methods are one loop over the four stages with a single (inlined) right-hand side: the
    stage loop keeps one copy of the right-hand side in the compiled code, where a stage-by-stage
    body had four per method (the first compilation took three times as long). RK4's stages are
    y + c h k; ETDRK4 forms its stages in modal coordinates, its ONERA states take the L = 0
    limit (classical RK4)."""
    size = y.size
    n3 = 3 * km.n
    s6 = 2 * n3
    exponential = km.exponential
    k1, k2, k3, k4, tmp = stages[0], stages[1], stages[2], stages[3], stages[4]
    z0, za, zs = stages[5], stages[6], stages[7]      # modal (η, η̇) in the first 6N entries
    if exponential:
        _to_modal(km, y, z0)
    for stage in range(4):
        # the stage's state into tmp
        if stage == 0:
            for i in range(size):
                tmp[i] = y[i]
        else:
            c = h if stage == 3 else 0.5 * h
            previous = stages[stage - 1]
            if not exponential:
                for i in range(size):
                    tmp[i] = y[i] + c * previous[i]
            elif stage < 3:     # a = e^{Lh/2} y + (h/2)φ₁ N(y); b the same with N(a)
                _etd_stage(km, table, z0, previous, previous, c, y, za if stage == 1 else zs,
                           tmp)
            else:               # c = e^{Lh/2} a + (h/2)φ₁ (2N(b) − N(y)), formed in k4
                for j in range(n3):
                    k4[j] = 2.0 * k3[j] - k1[j]
                _etd_stage(km, table, za, k4, k3, c, y, zs, tmp)
        e = 0 if stage == 0 else (2 if stage == 3 else 1)
        rate = stages[stage]
        rhs_into(km, U, tmp, exc[e, 0], exc[e, 1], exc[e, 2], out, work, exc[e, 3])
        if exponential:
            # N = ẏ − L y: modal on the structure, ẏ itself on the ONERA states
            _modal_force(km, out, z0 if stage == 0 else (za if stage == 1 else zs), rate)
            for i in range(s6, size):
                rate[i] = out[i]
        else:
            for i in range(size):
                rate[i] = out[i]
    if not exponential:
        for i in range(size):
            out[i] = y[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
        return
    # y⁺ = e^{Lh} y + h[f₁ N(y) + 2f₂ (N(a) + N(b)) + f₃ N(c)]
    for i in range(s6, size):
        out[i] = y[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    for j in range(n3):
        k2[j] += k3[j]
    _propagate(table, 6, z0, n3, zs)
    _add_force(table, 10, k1, n3, zs)
    _add_force(table, 12, k2, n3, zs)
    _add_force(table, 14, k4, n3, zs)
    _to_physical(km, zs, out)


@njit(**_JIT)
def step_into(km: KernelModel, U: float, y: FloatArray, h: float, exc: FloatArray,
              out: FloatArray, stages: FloatArray, work: FloatArray, tables: FloatArray,
              table_steps: FloatArray) -> None:
    """One step of the packed method (:func:`pack`) into ``out``. ``tables`` (2, 3N, 16) caches
    :func:`etd_coefficients`: slot 0 for the step of the sample grid, slot 1 for the last other
    step (a partial step at a band edge); ``table_steps`` holds their h."""
    slot = 0
    if km.exponential and h != table_steps[0]:
        slot = 1
        if h != table_steps[1]:
            etd_coefficients(km, h, tables[1])
            table_steps[1] = h
    _step_core(km, U, y, h, exc, out, stages, work, tables[slot])


@njit(**_JIT)
def new_tables(km: KernelModel, h: float) -> tuple[FloatArray, FloatArray]:
    """The (tables, table_steps) cache of :func:`step_into`, slot 0 filled for step h."""
    tables = np.zeros((2, 3 * km.n, ETD_COLUMNS))
    table_steps = np.array([h, np.nan])
    if km.exponential:
        etd_coefficients(km, h, tables[0])
    return tables, table_steps


@njit(**_JIT)
def rk4_step(km: KernelModel, U: float, y: FloatArray, h: float, exc: FloatArray) -> FloatArray:
    """One step of the packed method (RK4 or exponential, :func:`pack`; the name is historic);
    ``exc`` is (3 stages: t, t+h/2, t+h) × (θ, v̇_b, v̈_b, w_g)."""
    work = new_workspace(km)
    stages = np.empty((8, y.size))
    out = np.empty(y.size)
    tables, table_steps = new_tables(km, h)
    step_into(km, U, y, h, exc, out, stages, work, tables, table_steps)
    return out


@njit(**_JIT)
def _band_offsets(km: KernelModel, y: FloatArray, cam_pitch: float, g: FloatArray) -> None:
    """Δ − Δ₋ and Δ − Δ₊ (BladeSystem.switching_functions)."""
    twist = -cam_pitch
    for i in range(3 * km.n):
        twist += km.root[i] * y[i]
    g[0] = twist - km.band_lo
    g[1] = twist - km.band_hi


@njit(**_JIT)
def _edge_time(km: KernelModel, U: float, y: FloatArray, h: float, exc: FloatArray, span: float,
               offset: float, edge: int, g_start: float, g_end: float, trial: FloatArray,
               stages: FloatArray, work: FloatArray, part: FloatArray, g: FloatArray,
               tables: FloatArray, table_steps: FloatArray) -> float:
    """Zero in (0, span) of band offset ``edge`` along the step map from ``y``, which starts
    ``offset`` into the substep of length h whose excitation is ``exc``. Brent's method, a line
    by line port of scipy.optimize.brentq (scipy/optimize/Zeros/brentq.c) with the Python path's
    tolerance, xtol = 1e-13·h + 1e-15 and rtol = 4ε, so both backends take the same iterates."""
    xtol = 1e-13 * h + 1e-15
    rtol = 4.0 * 2.220446049250313e-16
    xpre, xcur = 0.0, span
    fpre, fcur = g_start, g_end
    xblk = fblk = spre = scur = 0.0
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    for _ in range(100):
        if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
            xblk = xpre
            fblk = fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre = scur
                scur = stry
            else:
                spre = sbis
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0.0 else -delta
        _sub_excitation(exc, offset / h, (offset + xcur) / h, part)
        step_into(km, U, y, xcur, part, trial, stages, work, tables, table_steps)
        _band_offsets(km, trial, part[2, 0], g)
        fcur = g[edge]
    return xcur


@njit(**_JIT)
def _sub_excitation(exc: FloatArray, start: float, end: float, out: FloatArray) -> None:
    """Excitation at the stage times of an RK4 step from ``start`` to ``end`` (fractions of the
    substep whose stage values are ``exc``), by the interpolation of :func:`_partial_excitation`."""
    for row in range(3):
        s = start + 0.5 * (end - start) * row
        l0 = 2.0 * (s - 0.5) * (s - 1.0)
        l1 = -4.0 * s * (s - 1.0)
        l2 = 2.0 * s * (s - 0.5)
        for ch in range(exc.shape[1]):
            out[row, ch] = l0 * exc[0, ch] + l1 * exc[1, ch] + l2 * exc[2, ch]


@njit(**_JIT)
def _substep_with_events(km: KernelModel, U: float, y: FloatArray, h: float, exc: FloatArray,
                         out: FloatArray, trial: FloatArray, stages: FloatArray,
                         work: FloatArray, part: FloatArray, g0: FloatArray,
                         g1: FloatArray, tables: FloatArray, table_steps: FloatArray,
                         end_known: bool) -> int:
    """One substep into ``out``, cut at every freeplay band-edge crossing (the compiled
    twin of ``Integrator._substep``): returns the crossings located, or -1 if more than 16.

    With ``end_known``, ``trial`` already holds the uncut step from ``y`` (the caller took it to
    detect the crossing), and it is not taken again.
    """
    for i in range(y.size):
        out[i] = y[i]
    offset = 0.0
    remaining = h
    crossings = 0
    _band_offsets(km, out, exc[0, 0], g0)
    for attempt in range(16):
        _sub_excitation(exc, offset / h, (offset + remaining) / h, part)
        if not (end_known and attempt == 0):
            step_into(km, U, out, remaining, part, trial, stages, work, tables, table_steps)
        _band_offsets(km, trial, part[2, 0], g1)
        crossed_lo = abs(g0[0]) > 1e-13 and (g0[0] > 0.0) != (g1[0] > 0.0)
        crossed_hi = abs(g0[1]) > 1e-13 and (g0[1] > 0.0) != (g1[1] > 0.0)
        if not (crossed_lo or crossed_hi):
            for i in range(y.size):
                out[i] = trial[i]
            return crossings
        end_lo, end_hi = g1[0], g1[1]
        tau = remaining
        # the root finder reuses trial and g1 (the end values are kept above)
        if crossed_lo:
            tau = min(tau, _edge_time(km, U, out, h, exc, remaining, offset, 0, g0[0], end_lo,
                                      trial, stages, work, part, g1, tables, table_steps))
        if crossed_hi:
            tau = min(tau, _edge_time(km, U, out, h, exc, remaining, offset, 1, g0[1], end_hi,
                                      trial, stages, work, part, g1, tables, table_steps))
        _sub_excitation(exc, offset / h, (offset + tau) / h, part)
        step_into(km, U, out, tau, part, trial, stages, work, tables, table_steps)
        for i in range(y.size):
            out[i] = trial[i]
        offset += tau
        remaining -= tau
        crossings += 1
        _band_offsets(km, out, part[2, 0], g0)
        if remaining <= 1e-12 * h:
            return crossings
    return -1


@njit(**_JIT)
def new_step_scratch(km: KernelModel, size: int, h: float
                     ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
                                FloatArray, FloatArray, FloatArray]:
    """Scratch of :func:`step_into` and :func:`_substep_with_events` for one trajectory on the
    step h: (trial state, stages, right-hand-side workspace, partial-step excitation, band
    offsets at the start, band offsets at the end, coefficient tables, their steps)."""
    tables, table_steps = new_tables(km, h)
    return (np.empty(size), np.empty((8, size)), new_workspace(km), np.empty((3, 4)),
            np.empty(2), np.empty(2), tables, table_steps)


@njit(**_JIT)
def _crosses_edge(km: KernelModel, y: FloatArray, y_new: FloatArray, exc: FloatArray) -> bool:
    """Whether the step y → y_new crosses a band edge (the test of Integrator._substep)."""
    t0 = -exc[0, 0]
    t1 = -exc[2, 0]
    for i in range(3 * km.n):
        t0 += km.root[i] * y[i]
        t1 += km.root[i] * y_new[i]
    for edge in (km.band_lo, km.band_hi):
        g_start, g_end = t0 - edge, t1 - edge
        if abs(g_start) > 1e-13 and (g_start > 0.0) != (g_end > 0.0):
            return True
    return False


@njit(**_JIT)
def integrate_block(km: KernelModel, airspeeds: FloatArray, y0: FloatArray, h: float,
                    substeps: int, samples: int, exc: FloatArray, check_events: bool,
                    limit_deflection: float, limit_twist: float, states: FloatArray,
                    outputs: FloatArray) -> tuple[int, int, int]:
    """Integrate up to ``samples`` samples; returns (samples done, status, crossings located).

    ``airspeeds[s]`` is the airspeed of sample period s (the tunnel ramps sample by sample).
    ``exc[k, stage, channel]`` holds the excitation for substep k of the block. ``states`` and
    ``outputs`` receive one row per completed sample. Freeplay band-edge crossings are located
    inside the kernel (:func:`_substep_with_events`). Status: DONE; EVENT (sample ``done`` has
    more than 16 crossings in one substep and was not integrated); NONFINITE or LIMIT (sample
    ``done`` failed and was not accepted).
    """
    size = y0.size
    y = y0.copy()
    y_new = np.empty(size)
    trial, stages, work, part, g0, g1, tables, table_steps = new_step_scratch(km, size, h)
    out = np.empty(km.output_matrix.shape[0])
    crossings = 0
    for s in range(samples):
        U = airspeeds[s]
        for k in range(substeps):
            e = exc[s * substeps + k]
            step_into(km, U, y, h, e, y_new, stages, work, tables, table_steps)
            if check_events and _crosses_edge(km, y, y_new, e):
                for i in range(size):
                    trial[i] = y_new[i]
                located = _substep_with_events(km, U, y, h, e, y_new, trial, stages, work,
                                               part, g0, g1, tables, table_steps, True)
                if located < 0:
                    return s, STATUS_EVENT, crossings
                crossings += located
            for i in range(size):
                y[i] = y_new[i]
        for i in range(size):
            if not np.isfinite(y[i]):
                return s, STATUS_NONFINITE, crossings
        for r in range(out.size):
            acc = 0.0
            for i in range(size):
                acc += km.output_matrix[r, i] * y[i]
            out[r] = acc
        for r in km.deflection_rows:
            if abs(out[r]) > limit_deflection:
                return s, STATUS_LIMIT, crossings
        for r in km.twist_rows:
            if abs(out[r]) > limit_twist:
                return s, STATUS_LIMIT, crossings
        states[s] = y
        outputs[s] = out
    return samples, STATUS_DONE, crossings
