"""Compiled ensembles: many trajectories of one model, vectorised across trajectories and run
on all cores.

The same model as :mod:`blade_sim.kernel` (the same :class:`~blade_sim.kernel.KernelModel`), with
the trajectory index as the innermost, contiguous axis: every array is ``[..., trajectory]``, so
each loop of the right-hand side runs over a batch of trajectories and compiles to SIMD code.
Batches of trajectories (:func:`batch_width`) run in parallel (numba ``prange``). What differs from the
single-trajectory kernel, and why:

* the mass matrix (structural plus aerodynamic added mass) is factorised *without* pivoting
  (the structural mass is symmetric positive definite and the aerodynamic part is small, so no
  pivot is needed, and one branch-free elimination serves the whole batch); the results agree
  with :func:`blade_sim.kernel.rhs` to round-off (tested);
* a substep in which a trajectory crosses a freeplay band edge is redone for that trajectory by
  the single-trajectory event location (:func:`blade_sim.kernel._substep_with_events`);
* a trajectory that diverges is frozen at its last valid sample and reported, the others go on.

Trajectories of one ensemble share the model, the setting angle θ₀ and the excitation; they
differ in airspeed and initial state (sweeps over U and over initial conditions). An ensemble
over θ₀ is one ensemble per θ₀.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from . import equations as eq
from .aero import AERO_STATES_PER_STRIP
from .kernel import (STATUS_DONE, STATUS_EVENT, STATUS_LIMIT, STATUS_NONFINITE, KernelModel,
                     _substep_with_events, new_step_scratch)

__all__ = ["MAX_BATCH", "batch_width", "rhs_batch", "new_rows", "integrate_ensemble_block"]

FloatArray = NDArray[np.float64]

#: Widest batch of trajectories (one batch per parallel task). Measured, model II: 1, 8, 32 and
#: 64 trajectories per batch run 1.0, 1.1, 2.0 and 2.6× the trajectory-seconds per second of
#: batches of 1: short loops do not amortise the vector set-up.
MAX_BATCH = 64


def batch_width(trajectories: int, threads: int) -> int:
    """Trajectories per batch: enough batches for every thread, at most :data:`MAX_BATCH`."""
    per_thread = -(-trajectories // max(threads, 1))
    return max(1, min(MAX_BATCH, per_thread))

_JIT = {"cache": True, "error_model": "numpy"}
#: The small helpers of the batch step, inlined into it (a call passing the KernelModel costs
#: about as much as the helper's loops over a batch).
_INLINE = {**_JIT, "inline": "always"}


#: Per-trajectory temporaries of :func:`rhs_batch`, one row each of its ``rows`` scratch.
(_TT, _PRESSURE, _VDOT, _WDOT, _PHI, _INFLOW, _D_DV, _D_DW, _DA_L, _DA_D, _DA_M, _DP_L, _DP_M,
 _FW, _FV, _MX, _GW, _GV, _GX, _R, _DAMP, _E, _ADOT, _FAC) = range(24)
_TEMPORARIES = 24


@njit(**_JIT)
def new_rows(km: KernelModel, width: int) -> FloatArray:
    """The ``rows`` scratch of :func:`rhs_batch` for a batch of ``width`` trajectories."""
    return np.empty((_TEMPORARIES + 3 * km.n + 3 * km.nn + 6, width))


@njit(**_JIT)
def rhs_batch(km: KernelModel, airspeed: FloatArray, y: FloatArray, cam_pitch: float,
              table_velocity: float, table_acceleration: float, ydot: FloatArray,
              mass: FloatArray, j_alpha: FloatArray, rows: FloatArray, gust: float = 0.0
              ) -> None:
    """ẏ[:, b] of kernel.rhs for the columns y[:, b] (b < width), written into ``ydot``;
    ``gust`` is the vertical gust w_g [m/s], shared by the batch.

    The statements of kernel.rhs_into in the same order, each a loop over the batch (innermost,
    branch-free, so it vectorises); the physics of each strip and of the root is the functions
    of :mod:`blade_sim.equations`, shared with kernel.rhs_into and the readable reference. Scratch: ``mass`` (3N, 3N, B), ``j_alpha`` (NN, 3N, B),
    ``rows`` (:func:`new_rows`). Airspeeds must be > 0 when aerodynamics is on.
    """
    n = km.n
    n3 = 3 * n
    nn = km.nn
    width = y.shape[1]
    t = rows[:_TEMPORARIES]
    r0 = _TEMPORARIES
    force = rows[r0:r0 + n3]
    alpha_arr = rows[r0 + n3:r0 + n3 + nn]
    alpha_dot0 = rows[r0 + n3 + nn:r0 + n3 + 2 * nn]
    phi_dot_arr = rows[r0 + n3 + 2 * nn:r0 + n3 + 3 * nn]
    r1 = r0 + n3 + 3 * nn
    value = rows[r1:r1 + 3]
    slope = rows[r1 + 3:r1 + 6]
    fac = t[_FAC]
    for i in range(n3):
        for b in range(width):
            force[i, b] = 0.0
        for j in range(n3):
            kij = km.stiffness[i, j]
            for b in range(width):
                force[i, b] -= kij * y[j, b]
        if km.damped:
            for j in range(n3):
                cij = km.damping[i, j]
                for b in range(width):
                    force[i, b] -= cij * y[n3 + j, b]
    c = km.geometric_coefficient
    if c != 0.0:
        k = km.geometric
        for i in range(n):
            for j in range(n):
                for l in range(n):
                    kijl = c * k[i, j, l]
                    for b in range(width):
                        phi, v, w = y[2 * n + i, b], y[j, b], y[n + l, b]
                        force[j, b] -= kijl * phi * w
                        force[n + l, b] -= kijl * phi * v
                        force[2 * n + i, b] -= kijl * v * w
    if km.has_spring:
        ks = km.spring_stiffness
        for b in range(width):
            fac[b] = -cam_pitch
        for i in range(n3):
            ri = km.root[i]
            for b in range(width):
                fac[b] += ri * y[i, b]
        for b in range(width):
            fac[b] = ks * cam_pitch - eq.root_spring_excess(fac[b], km.band_lo, km.band_hi,
                                                            km.preload, ks)
        for i in range(n3):
            ri = km.root[i]
            for b in range(width):
                force[i, b] += ri * fac[b]
    for i in range(n3):
        li = km.lateral_inertia[i] * table_acceleration
        for b in range(width):
            force[i, b] += li
            ydot[i, b] = y[n3 + i, b]
    if not km.aero_enabled:
        for i in range(n3):
            for b in range(width):
                ydot[n3 + i, b] = 0.0
            for j in range(n3):
                mij = km.mass_inverse[i, j]
                for b in range(width):
                    ydot[n3 + i, b] += mij * force[j, b]
        for i in range(2 * n3, y.shape[0]):
            for b in range(width):
                ydot[i, b] = 0.0
        return

    for i in range(n3):
        for j in range(n3):
            mij = km.mass[i, j]
            for b in range(width):
                mass[i, j, b] = mij
    cf = km.coef
    chord = km.chord
    R = km.span
    th0 = km.theta0
    a_base = 2 * n3
    tt, pressure = t[_TT], t[_PRESSURE]
    vdot, wdot, phi_l, inflow = t[_VDOT], t[_WDOT], t[_PHI], t[_INFLOW]
    d_dv, d_dw = t[_D_DV], t[_D_DW]
    da_l, da_d, da_m, dp_l, dp_m = t[_DA_L], t[_DA_D], t[_DA_M], t[_DP_L], t[_DP_M]
    fw0, fv0, mx0, gw, gv, gx = t[_FW], t[_FV], t[_MX], t[_GW], t[_GV], t[_GX]
    for b in range(width):
        tt[b] = km.semichord / airspeed[b]
        pressure[b] = 0.5 * km.density * airspeed[b] * airspeed[b]
    for l in range(nn):
        phi_dot = phi_dot_arr[l]
        for b in range(width):
            vdot[b] = table_velocity
            wdot[b] = -gust
            phi_l[b] = 0.0
            phi_dot[b] = 0.0
        for j in range(n):
            pj = R * km.psi[l, j]
            tj = km.theta[l, j]
            for b in range(width):
                vdot[b] += pj * y[n3 + j, b]
                wdot[b] += pj * y[n3 + n + j, b]
                phi_l[b] += tj * y[2 * n + j, b]
                phi_dot[b] += tj * y[n3 + 2 * n + j, b]
        # the form chosen outside the batch loop, so that each loop is branch-free
        if km.inflow == 0:
            for b in range(width):
                inflow[b], d_dw[b], d_dv[b] = eq.inflow_small_angle(wdot[b], vdot[b],
                                                                    airspeed[b], th0)
        elif km.inflow == 1:
            for b in range(width):
                inflow[b], d_dw[b], d_dv[b] = eq.inflow_paper(wdot[b], vdot[b], airspeed[b], th0)
        else:
            for b in range(width):
                inflow[b], d_dw[b], d_dv[b] = eq.inflow_exact(wdot[b], vdot[b], airspeed[b], th0)
        for b in range(width):
            alpha, a_dot0 = eq.angle_of_attack(th0, phi_l[b], phi_dot[b], inflow[b], d_dv[b],
                                               table_acceleration)
            alpha_arr[l, b] = alpha
            alpha_dot0[l, b] = a_dot0
            base_l, base_d, base_m, da_l[b], da_d[b], da_m[b], dp_l[b], dp_m[b] = (
                eq.onera_coefficient_parts(cf, km.cd0, km.kd, km.cm0, tt[b], alpha, phi_dot[b],
                                           y[a_base + l, b], y[a_base + nn + l, b],
                                           y[a_base + 3 * nn + l, b], y[a_base + 5 * nn + l, b]))
            fv0[b], fw0[b], mx0[b] = eq.strip_loads(
                pressure[b], chord, km.d_ac, inflow[b], th0, base_l + da_l[b] * a_dot0,
                base_d + da_d[b] * a_dot0, base_m + da_m[b] * a_dot0)
        for i in range(n):
            pb = km.project_bending[i, l]
            pt = km.project_torsion[i, l]
            for b in range(width):
                force[i, b] += pb * fv0[b]
                force[n + i, b] += pb * fw0[b]
                force[2 * n + i, b] += pt * mx0[b]
        for j in range(n):
            pj = R * km.psi[l, j]
            for b in range(width):
                j_alpha[l, j, b] = -d_dv[b] * pj
                j_alpha[l, n + j, b] = -d_dw[b] * pj
                j_alpha[l, 2 * n + j, b] = 0.0
        for col in range(n3):
            jp = km.theta[l, col - 2 * n] if col >= 2 * n else 0.0
            for b in range(width):
                ja = j_alpha[l, col, b]
                gv[b], gw[b], gx[b] = eq.strip_loads(
                    pressure[b], chord, km.d_ac, inflow[b], th0, da_l[b] * ja + dp_l[b] * jp,
                    da_d[b] * ja, da_m[b] * ja + dp_m[b] * jp)
            for i in range(n):
                pb = km.project_bending[i, l]
                pt = km.project_torsion[i, l]
                for b in range(width):
                    mass[i, col, b] -= pb * gv[b]
                    mass[n + i, col, b] -= pb * gw[b]
                    mass[2 * n + i, col, b] -= pt * gx[b]
    # Gaussian elimination without pivoting, the batch innermost
    for kk in range(n3):
        for i in range(kk + 1, n3):
            for b in range(width):
                fac[b] = mass[i, kk, b] / mass[kk, kk, b]
            for j in range(kk, n3):
                for b in range(width):
                    mass[i, j, b] -= fac[b] * mass[kk, j, b]
            for b in range(width):
                force[i, b] -= fac[b] * force[kk, b]
    for kk in range(n3 - 1, -1, -1):
        for j in range(kk + 1, n3):
            for b in range(width):
                force[kk, b] -= mass[kk, j, b] * force[j, b]
        for b in range(width):
            force[kk, b] /= mass[kk, kk, b]
    for i in range(n3):
        for b in range(width):
            ydot[n3 + i, b] = force[i, b]

    a_dot, phi_dd = t[_ADOT], t[_PHI]
    rr, damp, ee = t[_R], t[_DAMP], t[_E]
    for l in range(nn):
        for b in range(width):
            a_dot[b] = alpha_dot0[l, b]
            phi_dd[b] = 0.0
        for col in range(n3):
            for b in range(width):
                a_dot[b] += j_alpha[l, col, b] * force[col, b]
        for j in range(n):
            tj = km.theta[l, j]
            for b in range(width):
                phi_dd[b] += tj * force[2 * n + j, b]
        for b in range(width):
            ydot[a_base + l, b] = eq.circulatory_lift_rate(cf, tt[b], alpha_arr[l, b],
                                                           phi_dot_arr[l, b], y[a_base + l, b],
                                                           a_dot[b], phi_dd[b])
        if not km.stall:
            for row in range(1, AERO_STATES_PER_STRIP):
                for b in range(width):
                    ydot[a_base + row * nn + l, b] = 0.0
            continue
        for b in range(width):
            (value[0, b], value[1, b], value[2, b],
             slope[0, b], slope[1, b], slope[2, b]) = eq.polar_deficits(
                km.polar_x, km.polar_c, km.polar_end_slopes, alpha_arr[l, b])
        for b in range(width):
            rr[b], damp[b], ee[b] = eq.stall_parameters(cf, value[0, b])
        for z in range(3):
            iv = a_base + (1 + 2 * z) * nn + l
            idv = a_base + (2 + 2 * z) * nn + l
            for b in range(width):
                ydot[iv, b], ydot[idv, b] = eq.stall_state_rates(
                    rr[b], damp[b], ee[b], km.e_paper, tt[b], value[z, b], slope[z, b],
                    a_dot[b], y[iv, b], y[idv, b])


@njit(**_JIT)
def _rk4_batch(km: KernelModel, airspeed: FloatArray, y: FloatArray, h: float, exc: FloatArray,
               out: FloatArray, stages: FloatArray, mass: FloatArray, j_alpha: FloatArray,
               rows: FloatArray) -> None:
    """One RK4 step of every column; ``stages`` is (5, size, B) scratch."""
    size, width = y.shape
    k1, k2, k3, k4, tmp = stages[0], stages[1], stages[2], stages[3], stages[4]
    rhs_batch(km, airspeed, y, exc[0, 0], exc[0, 1], exc[0, 2], k1, mass,
              j_alpha, rows, exc[0, 3])
    for i in range(size):
        for b in range(width):
            tmp[i, b] = y[i, b] + 0.5 * h * k1[i, b]
    rhs_batch(km, airspeed, tmp, exc[1, 0], exc[1, 1], exc[1, 2], k2, mass,
              j_alpha, rows, exc[1, 3])
    for i in range(size):
        for b in range(width):
            tmp[i, b] = y[i, b] + 0.5 * h * k2[i, b]
    rhs_batch(km, airspeed, tmp, exc[1, 0], exc[1, 1], exc[1, 2], k3, mass,
              j_alpha, rows, exc[1, 3])
    for i in range(size):
        for b in range(width):
            tmp[i, b] = y[i, b] + h * k3[i, b]
    rhs_batch(km, airspeed, tmp, exc[2, 0], exc[2, 1], exc[2, 2], k4, mass,
              j_alpha, rows, exc[2, 3])
    for i in range(size):
        for b in range(width):
            out[i, b] = y[i, b] + (h / 6.0) * (k1[i, b] + 2.0 * (k2[i, b] + k3[i, b]) + k4[i, b])


@njit(**_INLINE)
def _pair_product_batch(matrix: FloatArray, source: FloatArray, out: FloatArray, n3: int,
                        width: int) -> None:
    """kernel._pair_product of every column: out[:3N] = A source[:3N], out[3N:6N] = A
    source[3N:6N]."""
    for i in range(n3):
        for b in range(width):
            out[i, b] = 0.0
            out[n3 + i, b] = 0.0
        for j in range(n3):
            a = matrix[i, j]
            for b in range(width):
                out[i, b] += a * source[j, b]
                out[n3 + i, b] += a * source[n3 + j, b]


@njit(**_INLINE)
def _modal_batch(km: KernelModel, y: FloatArray, z: FloatArray, width: int) -> None:
    """(η, η̇) = Xᵀ M (q, q̇) of every column (kernel._to_modal)."""
    _pair_product_batch(km.modal_projection, y, z, 3 * km.n, width)


@njit(**_INLINE)
def _physical_batch(km: KernelModel, z: FloatArray, y: FloatArray, width: int) -> None:
    """(q, q̇) = X (η, η̇) of every column into the first 6N rows of ``y`` (kernel._to_physical)."""
    _pair_product_batch(km.modal_shapes, z, y, 3 * km.n, width)


@njit(**_INLINE)
def _modal_force_batch(km: KernelModel, ydot: FloatArray, z: FloatArray, out: FloatArray,
                       width: int) -> None:
    """Xᵀ M q̈ + ω²η + 2ζω η̇ of every column (kernel._modal_force); the ONERA rows copied."""
    n3 = 3 * km.n
    projection, omega, zeta = km.modal_projection, km.modal_omega, km.modal_zeta
    for j in range(n3):
        w = omega[j]
        w2, c2 = w * w, 2.0 * zeta[j] * w
        for b in range(width):
            out[j, b] = w2 * z[j, b] + c2 * z[n3 + j, b]
        for i in range(n3):
            p = projection[j, i]
            for b in range(width):
                out[j, b] += p * ydot[n3 + i, b]
    for i in range(2 * n3, ydot.shape[0]):
        for b in range(width):
            out[i, b] = ydot[i, b]


@njit(**_INLINE)
def _propagate_batch(table: FloatArray, column: int, z: FloatArray, n3: int, out: FloatArray,
                     width: int) -> None:
    """out = e^{L·} z with the 2×2 blocks at ``column``, per column (kernel._propagate)."""
    for j in range(n3):
        e0, e1 = table[j, column], table[j, column + 1]
        e2, e3 = table[j, column + 2], table[j, column + 3]
        for b in range(width):
            eta, rate = z[j, b], z[n3 + j, b]
            out[j, b] = e0 * eta + e1 * rate
            out[n3 + j, b] = e2 * eta + e3 * rate


@njit(**_INLINE)
def _add_force_batch(table: FloatArray, column: int, force: FloatArray, n3: int,
                     out: FloatArray, width: int) -> None:
    """out += φ(L·) (0, force) with the two entries at ``column`` (kernel._add_force)."""
    for j in range(n3):
        p0, p1 = table[j, column], table[j, column + 1]
        for b in range(width):
            out[j, b] += p0 * force[j, b]
            out[n3 + j, b] += p1 * force[j, b]


@njit(**_INLINE)
def _etd_stage_batch(km: KernelModel, table: FloatArray, start: FloatArray, force: FloatArray,
                     onera_rate: FloatArray, c: float, y: FloatArray, modal: FloatArray,
                     out: FloatArray, width: int) -> None:
    """kernel._etd_stage of every column."""
    n3 = 3 * km.n
    _propagate_batch(table, 0, start, n3, modal, width)
    _add_force_batch(table, 4, force, n3, modal, width)
    _physical_batch(km, modal, out, width)
    for i in range(2 * n3, y.shape[0]):
        for b in range(width):
            out[i, b] = y[i, b] + c * onera_rate[i, b]


@njit(**_JIT)
def _etd_batch(km: KernelModel, airspeed: FloatArray, y: FloatArray, h: float, exc: FloatArray,
               out: FloatArray, stages: FloatArray, mass: FloatArray, j_alpha: FloatArray,
               rows: FloatArray, table: FloatArray) -> None:
    """One ETDRK4 step of every column (the exponential branch of kernel._step_core);
    ``stages`` is (9, size, B) scratch, ``table`` the coefficients of step h.

    One loop over the four stages with a single call of each helper, as in kernel._step_core:
    written stage by stage, the inlined helpers were copied twenty times and the first
    compilation of the ensemble took 4 s longer (issue 25); the arithmetic is the same."""
    size, width = y.shape
    n3 = 3 * km.n
    s6 = 2 * n3
    n1, na, nb, nc = stages[0], stages[1], stages[2], stages[3]
    tmp, z0, za, zs, ydot = stages[4], stages[5], stages[6], stages[7], stages[8]
    _modal_batch(km, y, z0, width)
    for stage in range(4):
        if stage == 0:
            state = y
        else:
            # a = e^{Lh/2} y + (h/2)φ₁ N(y); b the same with N(a);
            # c = e^{Lh/2} a + (h/2)φ₁ (2N(b) − N(y)), the force formed in nc (free until N(c))
            previous = stages[stage - 1]
            if stage == 3:
                for j in range(n3):
                    for b in range(width):
                        nc[j, b] = 2.0 * nb[j, b] - n1[j, b]
            _etd_stage_batch(km, table, za if stage == 3 else z0,
                             nc if stage == 3 else previous, previous,
                             h if stage == 3 else 0.5 * h, y, za if stage == 1 else zs, tmp,
                             width)
            state = tmp
        e = 0 if stage == 0 else (2 if stage == 3 else 1)
        rhs_batch(km, airspeed, state, exc[e, 0], exc[e, 1], exc[e, 2], ydot, mass, j_alpha,
                  rows, exc[e, 3])
        _modal_force_batch(km, ydot, z0 if stage == 0 else (za if stage == 1 else zs),
                           stages[stage], width)
    # y⁺ = e^{Lh} y + h[f₁ N(y) + 2f₂ (N(a) + N(b)) + f₃ N(c)]
    for j in range(n3):
        for b in range(width):
            na[j, b] += nb[j, b]
    _propagate_batch(table, 6, z0, n3, zs, width)
    _add_force_batch(table, 10, n1, n3, zs, width)
    _add_force_batch(table, 12, na, n3, zs, width)
    _add_force_batch(table, 14, nc, n3, zs, width)
    _physical_batch(km, zs, out, width)
    for i in range(s6, size):
        for b in range(width):
            out[i, b] = y[i, b] + (h / 6.0) * (n1[i, b] + 2.0 * (na[i, b] + nb[i, b]) + nc[i, b])


@njit(**_JIT)
def _run_batch(km: KernelModel, airspeed: FloatArray, y: FloatArray, h: float, substeps: int,
               samples: int, exc: FloatArray, check_events: bool, limit_deflection: float,
               limit_twist: float, outputs: FloatArray, status: NDArray[np.int64],
               done: NDArray[np.int64], crossings: NDArray[np.int64]) -> None:
    """Integrate the columns of ``y`` (size, B) in place for ``samples`` samples.

    ``outputs[b, s]`` receives the measured channels. A column whose ``status`` is not DONE is
    not advanced; on a failure its status is set, ``done[b]`` stops counting and ``y[:, b]``
    returns to the last valid sample.
    """
    size, width = y.shape
    last = y.copy()
    n3, nn = 3 * km.n, km.nn
    y_new = np.empty((size, width))
    stages = np.empty((9 if km.exponential else 5, size, width))
    mass = np.empty((n3, n3, width))
    j_alpha = np.empty((nn, n3, width))
    rows = new_rows(km, width)
    # single-trajectory scratch for the substeps cut at band edges
    y1 = np.empty(size)
    out1 = np.empty(size)
    trial, stages1, work1, part, g0, g1, tables, table_steps = new_step_scratch(km, size, h)
    channels = km.output_matrix.shape[0]
    twist0 = np.empty(width)
    twist1 = np.empty(width)
    sample_out = np.empty((channels, width))
    for s in range(samples):
        for k in range(substeps):
            e = exc[s * substeps + k]
            if km.exponential:
                _etd_batch(km, airspeed, y, h, e, y_new, stages, mass, j_alpha, rows, tables[0])
            else:
                _rk4_batch(km, airspeed, y, h, e, y_new, stages, mass, j_alpha, rows)
            if check_events:
                for b in range(width):
                    twist0[b] = -e[0, 0]
                    twist1[b] = -e[2, 0]
                for i in range(n3):
                    ri = km.root[i]
                    for b in range(width):
                        twist0[b] += ri * y[i, b]
                        twist1[b] += ri * y_new[i, b]
                for b in range(width):
                    crossed = False
                    for edge in (km.band_lo, km.band_hi):
                        ga, gb = twist0[b] - edge, twist1[b] - edge
                        if abs(ga) > 1e-13 and (ga > 0.0) != (gb > 0.0):
                            crossed = True
                    if not crossed or status[b] != STATUS_DONE:
                        continue
                    for i in range(size):
                        y1[i] = y[i, b]
                        trial[i] = y_new[i, b]
                    located = _substep_with_events(km, airspeed[b], y1, h, e, out1, trial,
                                                   stages1, work1, part, g0, g1, tables,
                                                   table_steps, True)
                    if located < 0:
                        status[b] = STATUS_EVENT
                        continue
                    crossings[b] += located
                    for i in range(size):
                        y_new[i, b] = out1[i]
            for i in range(size):
                for b in range(width):
                    y[i, b] = y_new[i, b]
        for r in range(channels):
            for b in range(width):
                sample_out[r, b] = 0.0
            for i in range(size):
                m_ri = km.output_matrix[r, i]
                if m_ri != 0.0:
                    for b in range(width):
                        sample_out[r, b] += m_ri * y[i, b]
        for b in range(width):
            if status[b] == STATUS_DONE:
                finite = True
                for i in range(size):
                    if not np.isfinite(y[i, b]):
                        finite = False
                if not finite:
                    status[b] = STATUS_NONFINITE
                else:
                    for r in km.deflection_rows:
                        if abs(sample_out[r, b]) > limit_deflection:
                            status[b] = STATUS_LIMIT
                    for r in km.twist_rows:
                        if abs(sample_out[r, b]) > limit_twist:
                            status[b] = STATUS_LIMIT
            if status[b] == STATUS_DONE:
                for r in range(channels):
                    outputs[b, s, r] = sample_out[r, b]
                done[b] += 1
                for i in range(size):
                    last[i, b] = y[i, b]
            else:
                # a stopped trajectory keeps integrating its last valid state (ignored), so the
                # batch computes with finite numbers only
                for i in range(size):
                    y[i, b] = last[i, b]
        running = 0
        for b in range(width):
            if status[b] == STATUS_DONE:
                running += 1
        if running == 0:
            break


@njit(parallel=True, **_JIT)
def integrate_ensemble_block(km: KernelModel, airspeed: FloatArray, states: FloatArray, h: float,
                             substeps: int, samples: int, exc: FloatArray, check_events: bool,
                             limit_deflection: float, limit_twist: float, outputs: FloatArray,
                             status: NDArray[np.int64], done: NDArray[np.int64],
                             crossings: NDArray[np.int64], batch: int) -> None:
    """Advance the trajectories ``states`` (M, size) in place by ``samples`` samples, in batches
    of ``batch`` trajectories run in parallel (:func:`batch_width`). ``outputs`` is (M, samples, channels); ``status``, ``done``
    (samples completed in this call) and ``crossings`` are per trajectory. A trajectory whose
    status is not DONE keeps its state (the last valid sample)."""
    total, size = states.shape
    batches = (total + batch - 1) // batch
    for index in prange(batches):
        lo = index * batch
        hi = min(lo + batch, total)
        width = hi - lo
        y = np.empty((size, width))
        for b in range(width):
            for i in range(size):
                y[i, b] = states[lo + b, i]
        st = status[lo:hi].copy()
        dn = np.zeros(width, dtype=np.int64)
        cr = np.zeros(width, dtype=np.int64)
        out = np.empty((width, samples, outputs.shape[2]))
        _run_batch(km, airspeed[lo:hi].copy(), y, h, substeps, samples, exc, check_events,
                   limit_deflection, limit_twist, out, st, dn, cr)
        for b in range(width):
            for s in range(dn[b]):
                for r in range(outputs.shape[2]):
                    outputs[lo + b, s, r] = out[b, s, r]
            for i in range(size):
                states[lo + b, i] = y[i, b]
            status[lo + b] = st[b]
            done[lo + b] = dn[b]
            crossings[lo + b] += cr[b]
