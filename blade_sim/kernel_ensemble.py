"""Compiled ensembles: many trajectories of one model, vectorised across trajectories and run
on all cores.

The same model as :mod:`blade_sim.kernel` (the same :class:`~blade_sim.kernel.KernelModel`), with
the trajectory index as the innermost, contiguous axis: every array is ``[..., trajectory]``, so
each loop of the right-hand side runs over a batch of trajectories and compiles to SIMD code.
Batches of :data:`BATCH` trajectories run in parallel (numba ``prange``). What differs from the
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

from .aero import AERO_STATES_PER_STRIP
from .kernel import (STATUS_DONE, STATUS_EVENT, STATUS_LIMIT, STATUS_NONFINITE, KernelModel,
                     _substep_with_events)

__all__ = ["BATCH", "rhs_batch", "integrate_ensemble_block"]

FloatArray = NDArray[np.float64]

#: Trajectories per vectorised batch (one batch per parallel task).
BATCH = 8

_JIT = {"cache": True, "error_model": "numpy"}


@njit(**_JIT)
def _deficits_batch(km: KernelModel, alpha: FloatArray, value: FloatArray, slope: FloatArray,
                    width: int) -> None:
    """PCHIP ΔC(α), ∂ΔC/∂α of (lift, drag, moment) per trajectory (kernel._deficits)."""
    x = km.polar_x
    lo, hi = x[0], x[-1]
    last = x.size - 2
    for b in range(width):
        a = min(max(alpha[b], lo), hi)
        i = np.searchsorted(x, a, side="right") - 1
        i = min(max(i, 0), last)
        d = a - x[i]
        for z in range(3):
            c0, c1, c2, c3 = (km.polar_c[0, i, z], km.polar_c[1, i, z], km.polar_c[2, i, z],
                              km.polar_c[3, i, z])
            value[z, b] = ((c0 * d + c1) * d + c2) * d + c3
            slope[z, b] = (3.0 * c0 * d + 2.0 * c1) * d + c2
        if alpha[b] < lo:
            for z in range(3):
                value[z, b] += km.polar_end_slopes[0, z] * (alpha[b] - lo)
                slope[z, b] = km.polar_end_slopes[0, z]
        elif alpha[b] > hi:
            for z in range(3):
                value[z, b] += km.polar_end_slopes[1, z] * (alpha[b] - hi)
                slope[z, b] = km.polar_end_slopes[1, z]


@njit(**_JIT)
def rhs_batch(km: KernelModel, airspeed: FloatArray, y: FloatArray, cam_pitch: float,
              table_velocity: float, table_acceleration: float, ydot: FloatArray,
              mass: FloatArray, j_alpha: FloatArray, rows: FloatArray) -> None:
    """ẏ[:, b] of kernel.rhs for the columns y[:, b], b < width, written into ``ydot``.

    Scratch: ``mass`` (3N, 3N, B), ``j_alpha`` (NN, 3N, B), ``rows`` (3N + 3 NN + 7, B).
    Airspeeds must be > 0 when aerodynamics is on (the ensemble checks).
    """
    n = km.n
    n3 = 3 * n
    nn = km.nn
    width = y.shape[1]
    force = rows[:n3]
    alpha_arr = rows[n3:n3 + nn]
    alpha_dot0 = rows[n3 + nn:n3 + 2 * nn]
    phi_dot_arr = rows[n3 + 2 * nn:n3 + 3 * nn]
    r0 = n3 + 3 * nn
    value = rows[r0:r0 + 3]
    slope = rows[r0 + 3:r0 + 6]
    fac = rows[r0 + 6]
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
            twist = -cam_pitch
            for i in range(n3):
                twist += km.root[i] * y[i, b]
            clipped = min(max(twist, km.band_lo), km.band_hi)
            fac[b] = ks * cam_pitch - (km.preload - ks * clipped)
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
    s_l, kv_l, sigma_l, lam, alpha_l, a0 = cf[0], cf[1], cf[2], cf[3], cf[4], cf[5]
    s_m, sigma_m, kv_m, s_d = cf[6], cf[7], cf[8], cf[9]
    chord = km.chord
    R = km.span
    th0 = km.theta0
    cs, sn = np.cos(th0), np.sin(th0)
    a_base = 2 * n3
    for l in range(nn):
        for b in range(width):
            U = airspeed[b]
            tt = km.semichord / U
            pressure = 0.5 * km.density * U * U
            vdot = table_velocity
            wdot = 0.0
            phi = 0.0
            phi_dot = 0.0
            for j in range(n):
                vdot += R * km.psi[l, j] * y[n3 + j, b]
                wdot += R * km.psi[l, j] * y[n3 + n + j, b]
                phi += km.theta[l, j] * y[2 * n + j, b]
                phi_dot += km.theta[l, j] * y[n3 + 2 * n + j, b]
            if km.inflow == 0:
                d = U + vdot
                inflow = wdot / d
                d_dw = 1.0 / d
                d_dv = -wdot / (d * d)
            elif km.inflow == 1:
                d = U + vdot + wdot * th0
                inflow = wdot / d
                d_dw = (U + vdot) / (d * d)
                d_dv = -wdot / (d * d)
            else:
                num = wdot * cs + vdot * sn
                den = U + vdot * cs - wdot * sn
                r2 = num * num + den * den
                inflow = np.arctan2(num, den)
                d_dw = (cs * den + sn * num) / r2
                d_dv = (sn * den - cs * num) / r2
            alpha = th0 + phi - inflow
            a_dot0 = phi_dot - d_dv * table_acceleration
            alpha_arr[l, b] = alpha
            alpha_dot0[l, b] = a_dot0
            phi_dot_arr[l, b] = phi_dot
            for j in range(n):
                j_alpha[l, j, b] = -d_dv * R * km.psi[l, j]
                j_alpha[l, n + j, b] = -d_dw * R * km.psi[l, j]
                j_alpha[l, 2 * n + j, b] = 0.0
            base_l = y[a_base + l, b] + y[a_base + nn + l, b]
            base_d = km.cd0 + km.kd * alpha * alpha + y[a_base + 3 * nn + l, b]
            base_m = km.cm0 + sigma_m * tt * phi_dot + y[a_base + 5 * nn + l, b]
            da_l, da_d, da_m = s_l * tt, s_d * tt * alpha, s_m * tt
            dp_l, dp_m = kv_l * tt * tt, kv_m * tt * tt
            cl0 = base_l + da_l * a_dot0
            cd0 = base_d + da_d * a_dot0
            cm0 = base_m + da_m * a_dot0
            lever = inflow - th0
            fw0 = pressure * chord * (cl0 - lever * cd0)
            fv0 = pressure * chord * (-cd0 - lever * cl0)
            mx0 = pressure * chord * chord * cm0 + km.d_ac * fw0
            for i in range(n):
                force[i, b] += km.project_bending[i, l] * fv0
                force[n + i, b] += km.project_bending[i, l] * fw0
                force[2 * n + i, b] += km.project_torsion[i, l] * mx0
            for col in range(n3):
                ja = j_alpha[l, col, b]
                jp = km.theta[l, col - 2 * n] if col >= 2 * n else 0.0
                gl = da_l * ja + dp_l * jp
                gd = da_d * ja
                gm = da_m * ja + dp_m * jp
                gw = pressure * chord * (gl - lever * gd)
                gv = pressure * chord * (-gd - lever * gl)
                gx = pressure * chord * chord * gm + km.d_ac * gw
                for i in range(n):
                    mass[i, col, b] -= km.project_bending[i, l] * gv
                    mass[n + i, col, b] -= km.project_bending[i, l] * gw
                    mass[2 * n + i, col, b] -= km.project_torsion[i, l] * gx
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

    for l in range(nn):
        for b in range(width):
            U = airspeed[b]
            tt = km.semichord / U
            a_dot = alpha_dot0[l, b]
            phi_dd = 0.0
            for col in range(n3):
                a_dot += j_alpha[l, col, b] * force[col, b]
            for j in range(n):
                phi_dd += km.theta[l, j] * force[2 * n + j, b]
            alpha_dot0[l, b] = a_dot
            ydot[a_base + l, b] = (
                lam * (a0 * alpha_arr[l, b] + sigma_l * tt * phi_dot_arr[l, b] - y[a_base + l, b])
                + alpha_l * (tt * a0 * a_dot + tt * tt * sigma_l * phi_dd)) / tt
        if not km.stall:
            for row in range(1, AERO_STATES_PER_STRIP):
                for b in range(width):
                    ydot[a_base + row * nn + l, b] = 0.0
            continue
        _deficits_batch(km, alpha_arr[l], value, slope, width)
        for b in range(width):
            U = airspeed[b]
            tt = km.semichord / U
            a_dot = alpha_dot0[l, b]
            dcl2 = value[0, b] * value[0, b]
            root_r = cf[10] + cf[11] * dcl2
            r = root_r * root_r
            damp = cf[12] + cf[13] * dcl2
            e = cf[14] + cf[15] * dcl2
            for z in range(3):
                rate_term = e * tt * slope[z, b] * a_dot
                if km.e_paper:
                    forcing = -r * (value[z, b] + rate_term)
                else:
                    forcing = -(r * value[z, b] + rate_term)
                iv = a_base + (1 + 2 * z) * nn + l
                idv = a_base + (2 + 2 * z) * nn + l
                ydot[iv, b] = y[idv, b]
                ydot[idv, b] = (forcing - damp * tt * y[idv, b] - r * y[iv, b]) / (tt * tt)


@njit(**_JIT)
def _rk4_batch(km: KernelModel, airspeed: FloatArray, y: FloatArray, h: float, exc: FloatArray,
               out: FloatArray, stages: FloatArray, mass: FloatArray, j_alpha: FloatArray,
               rows: FloatArray) -> None:
    """One RK4 step of every column; ``stages`` is (5, size, B) scratch."""
    size, width = y.shape
    k1, k2, k3, k4, tmp = stages[0], stages[1], stages[2], stages[3], stages[4]
    rhs_batch(km, airspeed, y, exc[0, 0], exc[0, 1], exc[0, 2], k1, mass, j_alpha, rows)
    for i in range(size):
        for b in range(width):
            tmp[i, b] = y[i, b] + 0.5 * h * k1[i, b]
    rhs_batch(km, airspeed, tmp, exc[1, 0], exc[1, 1], exc[1, 2], k2, mass, j_alpha, rows)
    for i in range(size):
        for b in range(width):
            tmp[i, b] = y[i, b] + 0.5 * h * k2[i, b]
    rhs_batch(km, airspeed, tmp, exc[1, 0], exc[1, 1], exc[1, 2], k3, mass, j_alpha, rows)
    for i in range(size):
        for b in range(width):
            tmp[i, b] = y[i, b] + h * k3[i, b]
    rhs_batch(km, airspeed, tmp, exc[2, 0], exc[2, 1], exc[2, 2], k4, mass, j_alpha, rows)
    for i in range(size):
        for b in range(width):
            out[i, b] = y[i, b] + (h / 6.0) * (k1[i, b] + 2.0 * (k2[i, b] + k3[i, b]) + k4[i, b])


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
    stages = np.empty((5, size, width))
    mass = np.empty((n3, n3, width))
    j_alpha = np.empty((nn, n3, width))
    rows = np.empty((n3 + 3 * nn + 7, width))
    # single-trajectory scratch for the substeps cut at band edges
    y1 = np.empty(size)
    out1 = np.empty(size)
    trial = np.empty(size)
    stages1 = np.empty((5, size))
    work1 = np.empty((n3 + nn + 6, max(n3, nn, 3)))
    part = np.empty((3, 3))
    g0 = np.empty(2)
    g1 = np.empty(2)
    channels = km.output_matrix.shape[0]
    for s in range(samples):
        for k in range(substeps):
            e = exc[s * substeps + k]
            _rk4_batch(km, airspeed, y, h, e, y_new, stages, mass, j_alpha, rows)
            if check_events:
                for b in range(width):
                    if status[b] != STATUS_DONE:
                        continue
                    t0 = -e[0, 0]
                    t1 = -e[2, 0]
                    for i in range(n3):
                        t0 += km.root[i] * y[i, b]
                        t1 += km.root[i] * y_new[i, b]
                    crossed = False
                    for edge in (km.band_lo, km.band_hi):
                        ga, gb = t0 - edge, t1 - edge
                        if abs(ga) > 1e-13 and (ga > 0.0) != (gb > 0.0):
                            crossed = True
                    if not crossed:
                        continue
                    for i in range(size):
                        y1[i] = y[i, b]
                    located = _substep_with_events(km, airspeed[b], y1, h, e, out1, trial,
                                                   stages1, work1, part, g0, g1)
                    if located < 0:
                        status[b] = STATUS_EVENT
                        continue
                    crossings[b] += located
                    for i in range(size):
                        y_new[i, b] = out1[i]
            for b in range(width):
                if status[b] == STATUS_DONE:
                    for i in range(size):
                        y[i, b] = y_new[i, b]
        for b in range(width):
            if status[b] != STATUS_DONE:
                continue
            finite = True
            for i in range(size):
                if not np.isfinite(y[i, b]):
                    finite = False
            if not finite:
                status[b] = STATUS_NONFINITE
                continue
            for r in range(channels):
                acc = 0.0
                for i in range(size):
                    acc += km.output_matrix[r, i] * y[i, b]
                outputs[b, s, r] = acc
            beyond = False
            for r in km.deflection_rows:
                if abs(outputs[b, s, r]) > limit_deflection:
                    beyond = True
            for r in km.twist_rows:
                if abs(outputs[b, s, r]) > limit_twist:
                    beyond = True
            if beyond:
                status[b] = STATUS_LIMIT
                continue
            done[b] += 1
            for i in range(size):
                last[i, b] = y[i, b]
    for b in range(width):
        for i in range(size):
            y[i, b] = last[i, b]


@njit(parallel=True, **_JIT)
def integrate_ensemble_block(km: KernelModel, airspeed: FloatArray, states: FloatArray, h: float,
                             substeps: int, samples: int, exc: FloatArray, check_events: bool,
                             limit_deflection: float, limit_twist: float, outputs: FloatArray,
                             status: NDArray[np.int64], done: NDArray[np.int64],
                             crossings: NDArray[np.int64]) -> None:
    """Advance the trajectories ``states`` (M, size) in place by ``samples`` samples, in batches
    of :data:`BATCH` run in parallel. ``outputs`` is (M, samples, channels); ``status``, ``done``
    (samples completed in this call) and ``crossings`` are per trajectory. A trajectory whose
    status is not DONE keeps its state (the last valid sample)."""
    total, size = states.shape
    batches = (total + BATCH - 1) // BATCH
    for index in prange(batches):
        lo = index * BATCH
        hi = min(lo + BATCH, total)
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
