"""Static equilibrium (Eq. 15 and its nonlinear-aerodynamics version) by Newton-Raphson.

At rest (q̇ = 0, no excitation) the ONERA states take their steady values: C_lγ = a₀α and, with
stall on, C_zb = −ΔC_z(α), so the loads are the static polar. The 3N residual is the structural
force of :class:`~blade_sim.system.BladeSystem` evaluated with those states, i.e. the production
load path, not a separate static formula:

* ``stall=False`` in the operating point gives the paper's Eq. (15), linear static aerodynamics
  C_l = a₀α, C_d = C_d0 + k_dα², C_m = C_m0;
* ``stall=True`` gives the nonlinear static aerodynamics (the paper's "3N + 2" system, with C_l
  and C_m evaluated per strip rather than span-independent, physics.md §3.3).

The Jacobian is formed by central differences (3N columns) and the Newton step is damped by
backtracking on the residual norm.

**Freeplay** (a dead band Δ₋ … Δ₊ in the root spring, Eq. 4) puts a kink in the residual, and
Newton's method cycles across it (model II, φ_a = 1.5°, θ₀ = 5°, 9-20 m/s: no convergence in
60 iterations, ≈ 0.29 s each). The solve is then branch-wise (:func:`solve_static`): the three
smooth problems of the piecewise-linear moment law — the spring engaged at the lower edge
(M_k = M_pre + K_φ (Δ − Δ₋)), free inside the band (M_k = M_pre), engaged at the upper edge —
are each solved by Newton, and the solution that lies in its own branch's range of Δ is kept
(the branch of the starting point first, then the nearer edge's). Two consistent solutions are
possible (the band's edges as two rest positions); the first found is returned, so a sweep
that starts from the previous point stays on its branch.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .aero import CDB, CLB, CLG, CMB
from .errors import BladeSimError
from .system import BladeSystem

__all__ = ["ConvergenceError", "StaticEquilibrium", "solve_static", "steady_state"]

FloatArray = NDArray[np.float64]


class ConvergenceError(BladeSimError):
    """Newton-Raphson did not converge (the message says how far it got)."""


@dataclass(frozen=True)
class StaticEquilibrium:
    """A static solution.

    Attributes
    ----------
    state : the full state y* (velocities zero, aero states steady).
    tip_flap, tip_lag : w_t, v_t [m].
    tip_twist, root_pitch, tip_elastic_twist : φ_t, φ_r, φ_te [rad] about θ₀.
    angle_of_attack : α per strip [rad].
    iterations : Newton iterations used.
    residual : final residual norm [J].
    jacobian : the last static Jacobian used (3N × 3N); pass it to the next solve of a sweep.
    """

    state: FloatArray
    tip_flap: float
    tip_lag: float
    tip_twist: float
    root_pitch: float
    tip_elastic_twist: float
    angle_of_attack: FloatArray
    iterations: int
    residual: float
    jacobian: FloatArray | None = field(default=None, compare=False, repr=False)


def steady_state(system: BladeSystem, q: FloatArray) -> FloatArray:
    """The full state at displacements ``q`` with zero rates and steady aero states."""
    lay = system.layout
    y = np.zeros(lay.size)
    y[lay.displacements] = q
    if not (system.aerodynamics_on and system.airspeed > 0.0):
        return y
    n = lay.modes
    alpha = system.setting_angle + system._theta @ q[2 * n:]  # noqa: SLF001  (φ_λ = 0 at rest)
    aero = np.zeros((7, lay.strips))
    aero[CLG] = system.aero.c.lift_curve_slope * alpha
    if system.aero.deficits is not None:
        deficit = system.aero.deficits(alpha)[0]
        aero[CLB], aero[CDB], aero[CMB] = -deficit[0], -deficit[1], -deficit[2]
    y[lay.aero] = aero.ravel()
    return y


@dataclass(frozen=True)
class _BranchSpring:
    """One smooth branch of a freeplay spring (:func:`solve_static`): what ``RootSpring.
    nonlinear_part`` gives on that branch, the clip replaced by its value there."""

    stiffness: float
    preload: float
    edge: float | None            # the engaged edge, or None inside the band (spring free)
    half_width: float = 0.0

    def nonlinear_part(self, twist: float) -> float:
        return self.preload - self.stiffness * (twist if self.edge is None else self.edge)


def _on_branch(system: BladeSystem, branch: str) -> BladeSystem:
    spring = system._spring  # noqa: SLF001
    if spring is None:
        raise ValueError("a branch of the freeplay statics needs a blade with a root spring")
    lo, hi = spring.band
    edge = {"lower": lo, "upper": hi, "inside": None}[branch]
    fixed = copy.copy(system)
    fixed._spring = _BranchSpring(spring.stiffness, spring.preload, edge)  # noqa: SLF001
    return fixed


def _spring_twist(system: BladeSystem, q: FloatArray) -> float:
    return float(system._root @ q)  # noqa: SLF001  (no cam at rest)


def _residual(system: BladeSystem, q: FloatArray) -> FloatArray:
    _mass, force, _context = system._affine_parts(0.0, steady_state(system, q))  # noqa: SLF001
    return force


def solve_static(system: BladeSystem, initial: FloatArray | None = None, *,
                 tolerance: float = 1e-11, max_iterations: int = 60,
                 jacobian: FloatArray | None = None) -> StaticEquilibrium:
    """Solve the 3N static equations by damped Newton-Raphson (branch-wise with freeplay,
    see the module docstring).

    With ``jacobian`` (e.g. the previous point of a sweep) the first iterations reuse it (a chord
    method) while it keeps halving the residual; then the true Jacobian is formed again. The
    convergence test is the same either way.

    Parameters
    ----------
    system : BladeSystem
        Airspeed, θ₀, stall switch (linear or nonlinear static aero) and type 0/1 come from it.
    initial : ndarray, optional
        Starting displacements q (3N), e.g. the previous point of a sweep; default zero.
    tolerance : float
        Convergence when the Newton step is below ``tolerance`` (in V, W, Φ units) and the
        residual is below ``tolerance`` × (stiffness scale).

    Raises
    ------
    ConvergenceError
        No convergence within ``max_iterations``, or a non-finite residual; with freeplay, no
        branch with a solution in its own range.
    """
    spring = getattr(system, "_spring", None)
    if spring is None or spring.half_width <= 0.0:
        return _newton(system, initial, tolerance, max_iterations, jacobian)
    lo, hi = spring.band
    n3 = 3 * system.structure.n
    start = _spring_twist(system, np.zeros(n3) if initial is None else np.asarray(initial))
    first = "lower" if start < lo else "upper" if start > hi else "inside"
    nearer = "lower" if abs(start - lo) <= abs(start - hi) else "upper"
    order = list(dict.fromkeys([first, nearer, "inside", "lower", "upper"]))
    slack = 1e-9 + 1e-6 * (hi - lo)
    tried = []
    for branch in order:
        smooth = _on_branch(system, branch)
        try:
            eq = _newton(smooth, initial, tolerance, max_iterations,
                         jacobian if branch == first else None)
        except ConvergenceError as exc:
            tried.append(f"{branch}: {exc}")
            continue
        twist = _spring_twist(system, eq.state[system.layout.displacements])
        inside = {"lower": twist <= lo + slack, "upper": twist >= hi - slack,
                  "inside": lo - slack <= twist <= hi + slack}[branch]
        if inside:
            return eq
        tried.append(f"{branch}: Δ = {np.degrees(twist):.4g} deg is outside that branch")
    raise ConvergenceError(
        f"no static equilibrium on any freeplay branch at U = {system.airspeed:g} m/s, theta0 = "
        f"{np.degrees(system.setting_angle):.3g} deg (band {np.degrees(lo):.4g} … "
        f"{np.degrees(hi):.4g} deg): " + "; ".join(tried))


def _newton(system: BladeSystem, initial: FloatArray | None, tolerance: float,
            max_iterations: int, jacobian: FloatArray | None) -> StaticEquilibrium:
    """Damped Newton-Raphson on one smooth problem (see :func:`solve_static`)."""
    n3 = 3 * system.structure.n
    q = np.zeros(n3) if initial is None else np.array(initial, dtype=float)
    scale = float(np.max(np.abs(np.diag(system.structure.stiffness))))
    r = _residual(system, q)
    norm = float(np.linalg.norm(r))
    chord = jacobian is not None and np.shape(jacobian) == (n3, n3)
    jac = np.array(jacobian, dtype=float) if chord else None
    for iteration in range(1, max_iterations + 1):
        if not chord:
            jac = np.empty((n3, n3))
            for j in range(n3):
                h = 1e-7 * max(1.0, abs(q[j]))
                dq = np.zeros(n3)
                dq[j] = h
                jac[:, j] = (_residual(system, q + dq) - _residual(system, q - dq)) / (2.0 * h)
        try:
            step = np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError as exc:
            raise ConvergenceError(f"singular static Jacobian at iteration {iteration} "
                                   f"(U = {system.airspeed:g} m/s): {exc}") from exc
        factor = 1.0
        while True:
            trial = q + factor * step
            r_trial = _residual(system, trial)
            norm_trial = float(np.linalg.norm(r_trial))
            if np.isfinite(norm_trial) and (norm_trial < norm or factor < 1e-4):
                break
            factor *= 0.5
        if not np.isfinite(norm_trial):
            raise ConvergenceError(f"non-finite static residual at iteration {iteration}")
        if chord and not (factor == 1.0 and norm_trial <= 0.5 * norm):
            chord = False                  # the old Jacobian no longer serves: form it again
        q, r, norm = trial, r_trial, norm_trial
        if np.max(np.abs(factor * step)) < tolerance and norm < tolerance * scale:
            return _equilibrium(system, q, iteration, norm, jac)
    raise ConvergenceError(
        f"Newton-Raphson did not converge in {max_iterations} iterations at U = "
        f"{system.airspeed:g} m/s, theta0 = {np.degrees(system.setting_angle):.3g} deg: "
        f"residual {norm:.3g} J, last step {np.max(np.abs(step)):.3g}")


def _equilibrium(system: BladeSystem, q: FloatArray, iterations: int,
                 residual: float, jacobian: FloatArray | None = None) -> StaticEquilibrium:
    y = steady_state(system, q)
    out = dict(zip(system.output_channels, system.outputs(y)))
    n = system.structure.n
    alpha = system.setting_angle + system._theta @ q[2 * n:]  # noqa: SLF001
    return StaticEquilibrium(state=y, tip_flap=out["tip_flap"], tip_lag=out["tip_lag"],
                             tip_twist=out["tip_twist"], root_pitch=out["root_pitch"],
                             tip_elastic_twist=out["tip_elastic_twist"], angle_of_attack=alpha,
                             iterations=iterations, residual=residual, jacobian=jacobian)
