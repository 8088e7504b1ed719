"""Linear stability about the static equilibrium (Eq. 16): eigenvalues, tracked modes, flutter.

The perturbation equations M(y*) δẏ = (∂f/∂y) δy of Eq. (16) are the Jacobian of the explicit
right-hand side at the equilibrium, A = ∂ẏ/∂y (since f(y*) = 0, the generalised pair
(M A, M) has the eigenvalues of A). A is formed by central differences of the compiled
right-hand side (same equations as :meth:`BladeSystem.rhs`). With attached flow (Case A) the
state is the paper's 6N + NN (structure plus C_lγ per strip); with stall on, all 6N + 7NN.

Modes are tracked across airspeeds by matching eigenvector shapes (modal assurance criterion on
the displacement part) and eigenvalue continuity with an optimal assignment, not by sorting.
The flutter speed is the imaginary-axis crossing of a tracked mode, found by Brent's method on
its real part; divergence is a real eigenvalue crossing zero.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, linear_sum_assignment

from . import compilation, kernel
from .errors import BladeSimError
from .params import BladeModel
from .statics import StaticEquilibrium, solve_static
from .system import BladeSystem, OperatingPoint

__all__ = ["FlutterResult", "LinearModes", "flutter_search", "linear_modes", "jacobian"]

#: |Re λ| below this fraction of |λ| counts as neutral (no crossing).
_NEUTRAL_TOLERANCE = 1e-7

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def frequency_hz(eigenvalues: ComplexArray) -> FloatArray:
    """Im λ / 2π [Hz]."""
    return eigenvalues.imag / (2.0 * np.pi)


def damping_ratio(eigenvalues: ComplexArray) -> FloatArray:
    """ζ = −Re λ / |λ| (0 for λ = 0); the V-g damping is g = 2ζ."""
    mag = np.abs(eigenvalues)
    return np.where(mag > 0, -eigenvalues.real / np.where(mag > 0, mag, 1.0), 0.0)


def _kept_states(system: BladeSystem) -> NDArray[np.int64]:
    """Indices of the states in the linear model: 6N + NN attached, 6N + 7NN with stall."""
    lay = system.layout
    if system.aero.stall and system.aerodynamics_on:
        return np.arange(lay.size)
    structural = np.arange(6 * lay.modes)
    circulation = 6 * lay.modes + np.arange(lay.strips)  # C_lγ block comes first
    if not (system.aerodynamics_on and system.airspeed > 0.0):
        return structural
    return np.concatenate([structural, circulation])


def jacobian(system: BladeSystem, state: FloatArray) -> FloatArray:
    """A = ∂ẏ/∂y at ``state`` (central differences of the compiled right-hand side, step
    1e-6 · max(1, |y_j|), all columns in one compiled call: kernel.rhs_jacobian)."""
    km = kernel.pack(system, method="rk4")   # the right-hand side only: no step is taken
    y = np.ascontiguousarray(state, dtype=float)
    steps = 1e-6 * np.maximum(1.0, np.abs(y))
    with compilation.compiling("single"):
        return kernel.rhs_jacobian(km, float(system.airspeed), y, steps)


@dataclass(frozen=True)
class LinearModes:
    """Eigen-solution at one airspeed.

    ``eigenvalues`` [1/s] are the oscillatory roots (Im > 0, one of each pair) followed by the
    real roots; ``shapes`` are the matching displacement parts of the eigenvectors (3N, unit
    norm); ``frequency`` [Hz] = Im λ/2π; ``damping`` = −Re λ/|λ| (the damping ratio ζ; the
    paper's V-g damping is g = 2ζ).
    """

    airspeed: float
    eigenvalues: ComplexArray
    shapes: ComplexArray
    oscillatory: NDArray[np.bool_]
    equilibrium: StaticEquilibrium

    @property
    def frequency(self) -> FloatArray:
        """Im λ / 2π [Hz]."""
        return frequency_hz(self.eigenvalues)

    @property
    def damping(self) -> FloatArray:
        """ζ = −Re λ / |λ|."""
        return damping_ratio(self.eigenvalues)


def linear_modes(system: BladeSystem, equilibrium: StaticEquilibrium | None = None) -> LinearModes:
    """Eigenvalues about the static equilibrium of ``system`` (solved here if not given)."""
    if equilibrium is None:
        equilibrium = solve_static(system)
    keep = _kept_states(system)
    a = jacobian(system, equilibrium.state)[np.ix_(keep, keep)]
    values, vectors = np.linalg.eig(a)
    n3 = 3 * system.structure.n
    disp = vectors[:n3]
    # Structural participation: oscillatory roots with a visible displacement part.
    tol = 1e-9 * np.max(np.abs(values))
    osc = values.imag > tol
    real = np.abs(values.imag) <= tol
    order = np.concatenate([np.flatnonzero(osc)[np.argsort(values.imag[osc])],
                            np.flatnonzero(real)[np.argsort(-values.real[real])]])
    shapes = disp[:, order]
    norms = np.linalg.norm(shapes, axis=0)
    shapes = shapes / np.where(norms > 0, norms, 1.0)
    return LinearModes(system.airspeed, values[order], shapes, osc[order], equilibrium)


def _mac(a: ComplexArray, b: ComplexArray) -> FloatArray:
    """Modal assurance criterion matrix |aᴴb|² / (|a|²|b|²) between columns."""
    num = np.abs(a.conj().T @ b) ** 2
    den = np.outer(np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0))
    return num / np.where(den > 0, den, 1.0)


def _match(previous: LinearModes, tracked: NDArray[np.int64], current: LinearModes
           ) -> NDArray[np.int64]:
    """Continuation in ``current`` of each tracked root of ``previous`` (indices into it).

    Candidates are all roots with Im λ ≥ 0, so a mode that turns overdamped (real) stays
    tracked. Cost: (1 − MAC of the displacement shapes) + relative eigenvalue distance,
    minimised jointly (Hungarian assignment).
    """
    candidates = np.flatnonzero(current.eigenvalues.imag >= 0)
    mac = _mac(previous.shapes[:, tracked], current.shapes[:, candidates])
    lp, lc = previous.eigenvalues[tracked], current.eigenvalues[candidates]
    distance = np.abs(lp[:, None] - lc[None, :]) / np.maximum(np.abs(lp)[:, None], 1.0)
    rows, cols = linear_sum_assignment((1.0 - mac) + distance)
    out = np.empty(tracked.size, dtype=np.int64)
    out[rows] = candidates[cols]
    return out


@dataclass
class FlutterResult:
    """Tracked modes over an airspeed sweep and the instability crossings.

    Attributes
    ----------
    airspeeds : (S,) [m/s].
    frequency, damping : (S, M) tracked oscillatory modes (columns follow one mode each).
    eigenvalues : (S, M) complex.
    flutter_speed, flutter_frequency : first imaginary-axis crossing [m/s, Hz], or None.
    flutter_mode : column of the fluttering mode.
    divergence_speed : first real-root crossing [m/s], or None.
    """

    airspeeds: FloatArray
    eigenvalues: ComplexArray
    flutter_speed: float | None
    flutter_frequency: float | None
    flutter_mode: int | None
    divergence_speed: float | None
    mode_labels: list[str] = field(default_factory=list)

    @property
    def frequency(self) -> FloatArray:
        """Tracked frequencies [Hz]."""
        return frequency_hz(self.eigenvalues)

    @property
    def damping(self) -> FloatArray:
        """Tracked damping ratios ζ."""
        return damping_ratio(self.eigenvalues)


def _label(shape: ComplexArray, mass: FloatArray, n: int) -> str:
    """Name a mode by the direction holding most of its kinetic energy, and its largest term."""
    energy = []
    for k in range(3):
        block = slice(k * n, (k + 1) * n)
        energy.append(float(np.real(shape[block].conj() @ mass[block, block] @ shape[block])))
    names = ("lag", "flap", "torsion")
    k = int(np.argmax(energy))
    weights = np.abs(shape[k * n:(k + 1) * n]) ** 2 * np.diag(mass)[k * n:(k + 1) * n]
    return f"{names[k]} {int(np.argmax(weights)) + 1}"


def flutter_search(model: BladeModel, airspeeds: Sequence[float], *, setting_angle: float = 0.0,
                   geometric_nonlinearity: bool = True, stall: bool = False,
                   configure: Callable[[BladeModel], BladeModel] | None = None,
                   xtol: float = 1e-4) -> FlutterResult:
    """Track the linear modes over ``airspeeds`` and locate flutter and divergence.

    Statics are re-solved at each speed (continuation from the previous speed), so θ₀ ≠ 0
    linearises about the deformed blade, as Eq. (16) requires.

    Raises
    ------
    BladeSimError
        Fewer than two airspeeds, or non-increasing airspeeds.
    """
    speeds = np.asarray(airspeeds, dtype=float)
    if speeds.size < 2 or np.any(np.diff(speeds) <= 0) or speeds[0] <= 0:
        raise BladeSimError("airspeeds must be at least two increasing positive values")
    if configure is not None:
        model = configure(model)

    # One system for the whole sweep, its airspeed set per point (as the simulator node does
    # live): building a BladeSystem (structure, quadrature, polar) costs more than the solve.
    system = BladeSystem(model, OperatingPoint(airspeed=float(speeds[0]),
                                               setting_angle=setting_angle,
                                               geometric_nonlinearity=geometric_nonlinearity,
                                               stall=stall))

    def solve_at(U: float, guess: FloatArray | None,
                 static_jacobian: FloatArray | None = None) -> LinearModes:
        system.airspeed = float(U)
        eq = solve_static(system, guess, jacobian=static_jacobian)   # chord from the last speed
        return linear_modes(system, eq)

    first = solve_at(speeds[0], None)
    n_modes = int(np.count_nonzero(first.oscillatory))
    track = np.flatnonzero(first.oscillatory)
    eig = np.empty((speeds.size, n_modes), dtype=complex)
    eig[0] = first.eigenvalues[track]
    mass = BladeSystem(model, OperatingPoint()).structure.mass
    labels = [_label(first.shapes[:, i], mass, model.discretisation.modes) for i in track]
    history = [first]
    columns = [track]
    guess = first.equilibrium.state[: 3 * model.discretisation.modes]
    largest_real = [_largest_real(first)]
    for k in range(1, speeds.size):
        modes = solve_at(speeds[k], guess, history[-1].equilibrium.jacobian)
        guess = modes.equilibrium.state[: 3 * model.discretisation.modes]
        new_cols = _match(history[-1], columns[-1], modes)
        eig[k] = modes.eigenvalues[new_cols]
        history.append(modes)
        columns.append(new_cols)
        largest_real.append(_largest_real(modes))

    flutter_speed = flutter_freq = None
    flutter_mode = None
    # A crossing must be clear of round-off: modes with no aerodynamic damping at all (lag at
    # θ₀ = 0, whose loads use the free-stream ½ρU² as in Eq. 5) sit at Re λ ≈ ±1e-15.
    margin = _NEUTRAL_TOLERANCE * np.abs(eig)
    for k in range(1, speeds.size):
        crossing = np.flatnonzero((eig[k - 1].real < -margin[k - 1]) & (eig[k].real > margin[k]))
        if crossing.size:
            col = int(crossing[np.argmin(eig[k, crossing].real)])
            lo_modes = history[k - 1]
            lo_index = columns[k - 1][col: col + 1]
            guess_lo = lo_modes.equilibrium.state[: 3 * model.discretisation.modes]

            def tracked_root(U: float) -> complex:
                """The continuation of the crossing mode from the lower bracket (same rule)."""
                m = solve_at(U, guess_lo, lo_modes.equilibrium.jacobian)
                return complex(m.eigenvalues[_match(lo_modes, lo_index, m)[0]])

            def real_part(U: float) -> float:
                return tracked_root(U).real

            lo, hi = float(speeds[k - 1]), float(speeds[k])
            if real_part(lo) * real_part(hi) > 0:  # continuation ambiguous over the step: refine
                grid = np.linspace(lo, hi, 9)
                values = [real_part(u) for u in grid]
                sign_change = [i for i in range(8) if values[i] < 0 <= values[i + 1]]
                if not sign_change:
                    continue
                lo, hi = grid[sign_change[0]], grid[sign_change[0] + 1]
            flutter_speed = float(brentq(real_part, lo, hi, xtol=xtol))
            flutter_freq = tracked_root(flutter_speed).imag / (2 * np.pi)
            flutter_mode = col
            break

    divergence = None
    for k in range(1, speeds.size):
        if largest_real[k - 1] < 0 <= largest_real[k]:
            divergence = float(brentq(lambda U: _largest_real(solve_at(U, None)),
                                      speeds[k - 1], speeds[k], xtol=xtol))
            break
    return FlutterResult(speeds, eig, flutter_speed, flutter_freq, flutter_mode, divergence, labels)


def _largest_real(modes: LinearModes) -> float:
    real = modes.eigenvalues[~modes.oscillatory]
    return float(np.max(real.real)) if real.size else -np.inf
