"""Flutter-onset prediction from subcritical test points (pure; no rclpy).

Three estimators, side by side (analysis.md §2; Dimitriadis & Cooper, J. Aircraft 38(2), 2001):

* :func:`damping_extrapolation` — fit ζ of the critical mode against dynamic pressure q
  (linear and quadratic) and extrapolate to ζ = 0. Known to mislead on "hard" (hump-mode)
  flutter (Kehoe, NASA TM-4720): it answers "not applicable" when the damping rises with
  airspeed anywhere (a hump mode), reports ``low`` when the two fits disagree, and no speed
  when neither crosses zero ahead.
* :func:`zimmerman_weissenburger` — flutter margin of Zimmerman & Weissenburger (J. Aircraft
  1(4), 1964): from the four poles of the two coupling modes, the characteristic polynomial
  s⁴ + a₁s³ + a₂s² + a₃s + a₄ gives F = a₂(a₃/a₁) − (a₃/a₁)² − a₄ (Routh), ≈ quadratic in q.
  F(q) = B₂q² + B₁q + B₀ is fitted and solved for F = 0.
* :func:`envelope_prediction` — the envelope function of Cooper, Emslie & Wright (J. Aircraft
  30(5), 1993): the time centroid T_c of the Hilbert envelope of the free decay (an impulse
  response) grows without bound at flutter. On a finite record of length T the centroid of an
  undamped envelope is T/2, so the margin used is 1/T_c − 2/T (→ 0 at flutter), extrapolated
  linearly in U.

Every estimator refuses to predict from fewer than 3 points and gives a standard deviation
of the predicted speed by Monte Carlo over the stated uncertainties of its inputs (fixed seed).
Confidence ``high`` needs a spread < 2 % *and* a prediction within 10 % of the highest tested
airspeed (``medium``: 10 %, 30 %): the spread covers the noise, not the extrapolation.
:func:`flutter_alarm` flags a prediction within ``margin`` of the current speed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal as sps

__all__ = ["Prediction", "damping_extrapolation", "zimmerman_weissenburger",
           "flutter_margin", "flutter_margins", "envelope_margin", "envelope_prediction", "flutter_alarm",
           "MIN_POINTS"]

FloatArray = NDArray[np.float64]

#: Fewest subcritical points any estimator will predict from.
MIN_POINTS = 3
_DRAWS = 400


@dataclass(frozen=True)
class Prediction:
    """A predicted flutter speed [m/s] with its spread, or None with the reason."""

    method: str
    speed: float | None
    speed_std: float | None
    confidence: str        # "high", "medium", "low" or "none"
    points: int
    message: str

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def refused(method: str, n: int, why: str) -> Prediction:
    return Prediction(method, None, None, "none", n, why)


def _too_few(method: str, speeds: FloatArray) -> Prediction | None:
    """A refusal if there are fewer than MIN_POINTS points or distinct airspeeds."""
    n = int(np.size(speeds))
    if n < MIN_POINTS:
        return refused(method, n, f"needs at least {MIN_POINTS} points, has {n}")
    distinct = int(np.unique(np.round(np.asarray(speeds, float), 9)).size)
    if distinct < MIN_POINTS:
        return refused(method, n, f"needs at least {MIN_POINTS} distinct airspeeds, has "
                                  f"{distinct}")
    return None


def _dynamic_pressure(speeds: FloatArray, density: float) -> FloatArray:
    return 0.5 * density * np.asarray(speeds, dtype=float) ** 2


def _first_root_above(coeffs: FloatArray, lower: float) -> float | None:
    roots = np.roots(coeffs)
    real = roots[np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots.real))].real
    ahead = real[real > lower]
    return float(np.min(ahead)) if ahead.size else None


def _speed_where_fit_crosses_zero(q: FloatArray, values: FloatArray, degree: int,
                                  density: float) -> float | None:
    """Airspeed [m/s] at the first zero, beyond the largest q tested, of the degree-``degree``
    polynomial fitted to ``values`` against dynamic pressure ``q``; None if there is none."""
    root = _first_root_above(np.polyfit(q, values, degree), float(np.max(q)) * (1 - 1e-9))
    return None if root is None else math.sqrt(2 * root / density)


#: How far beyond the highest tested airspeed a prediction may lie and still be "high"
#: (resp. "medium") confidence: the Monte Carlo spread covers the measurement noise only, not
#: the error of the extrapolated trend, which grows with the distance (the issue-15 case: a
#: damping trend from three plucks extrapolated 41 % too far with a 3 % spread).
HIGH_REACH = 0.10
MEDIUM_REACH = 0.30


def _confidence(spread: float | None, speed: float, disagree: bool = False, *,
                highest: float | None = None) -> str:
    """high: spread < 2 % (its 90 % interval within ± 3.3 %) and within HIGH_REACH of
    ``highest``; medium: < 10 % (or no input uncertainty) and within MEDIUM_REACH; otherwise
    low."""
    if disagree:
        return "low"
    reach = speed / highest - 1.0 if highest else 0.0
    if spread is None or not math.isfinite(spread):
        return "medium" if reach <= MEDIUM_REACH else "low"   # no input uncertainty given
    rel = spread / speed
    if rel < 0.02 and reach <= HIGH_REACH:
        return "high"
    return "medium" if rel < 0.10 and reach <= MEDIUM_REACH else "low"


def _monte_carlo(solve, draws: list[FloatArray]) -> tuple[float | None, float]:
    """(std of the solutions, fraction that found one) over perturbed inputs."""
    out = [solve(*d) for d in zip(*draws)]
    ok = np.array([v for v in out if v is not None and math.isfinite(v)])
    if ok.size < 2:
        return None, ok.size / max(len(out), 1)
    return float(np.std(ok, ddof=1)), ok.size / len(out)


def damping_extrapolation(speeds: Sequence[float], damping: Sequence[float],
                          damping_std: Sequence[float] | None = None, *,
                          density: float = 1.225) -> Prediction:
    """ζ(q) of the critical mode, linear and quadratic fits, extrapolated to ζ = 0.

    The reported speed is the linear fit's (the quadratic needs 4 points to be more than an
    interpolation); the confidence is ``low`` when the quadratic disagrees by > 10 % or finds
    no crossing, or the Monte Carlo spread is large.
    """
    method = "damping extrapolation"
    u = np.asarray(speeds, float)
    z = np.asarray(damping, float)
    n = u.size
    refusal = _too_few(method, u)
    if refusal is not None:
        return refusal
    q = _dynamic_pressure(u, density)

    def solve(zz: FloatArray, degree: int = 1) -> float | None:
        return _speed_where_fit_crosses_zero(q, zz, degree, density)

    sd = np.asarray(damping_std, float) if damping_std is not None else np.full(n, 1e-3)
    order = np.argsort(q)
    zq, sq = z[order], sd[order]
    rise = np.flatnonzero(np.diff(zq) > 2.0 * np.hypot(sq[1:], sq[:-1]))
    if rise.size:
        i = int(rise[-1])
        return Prediction(method, None, None, "not applicable", n,
                          f"hump mode: the damping rises from {u[order][i]:g} to "
                          f"{u[order][i + 1]:g} m/s; a damping trend misleads on such (hard) "
                          "flutter (Kehoe 1995): use Zimmerman-Weissenburger")
    linear = solve(z, 1)
    quadratic = solve(z, 2) if n >= 4 else None
    if linear is None:
        return Prediction(method, None, None, "none", n,
                          "the damping trend does not cross zero ahead of the test points")
    rng = np.random.default_rng(0)
    spread, found = _monte_carlo(lambda zz: solve(zz, 1),
                                 [z[None, :] + sd[None, :] * rng.standard_normal((_DRAWS, n))])
    # the trend's form is not known: ζ linear in U is the other common reading; half the gap
    # between the two extrapolations joins the noise spread (measured coverage:
    # tests/unit/blade_analysis/test_prediction_coverage.py)
    in_u = _first_root_above(np.polyfit(u, z, 1), float(np.max(u)) * (1 - 1e-9))
    form = 0.5 * abs(in_u - linear) if in_u is not None else 0.5 * (linear - float(np.max(u)))
    if spread is not None:
        spread = math.hypot(spread, form)
    disagree = quadratic is None and n >= 4 or (
        quadratic is not None and abs(quadratic - linear) > 0.1 * linear)
    conf = _confidence(spread, linear, disagree or found < 0.9, highest=float(np.max(u)))
    note = (f"linear fit in q; in U {'%.2f m/s' % in_u if in_u else 'no crossing'}; quadratic "
            f"{'gives %.2f m/s' % quadratic if quadratic else 'finds no crossing'}"
            if n >= 4 else f"linear fit in q; in U {'%.2f m/s' % in_u if in_u else 'no crossing'}")
    return Prediction(method, linear, spread, conf, n, note)


def flutter_margin(freq1: float, zeta1: float, freq2: float, zeta2: float) -> float:
    """Zimmerman–Weissenburger F of two modes (Hz, ζ), by Routh on their quartic [s⁻⁴ units]."""
    return float(flutter_margins(np.array([[freq1, zeta1, freq2, zeta2]], float))[0])


def flutter_margins(rows: FloatArray) -> FloatArray:
    """:func:`flutter_margin` of every row (..., 4) of (f₁, ζ₁, f₂, ζ₂) at once.

    Each mode's poles are the roots of s² + 2ζω_n s + ω_n² (ω_n = 2πf/√(1 − ζ²)); the quartic
    is the product of the two: a₁ = b₁ + b₂, a₂ = c₁ + c₂ + b₁b₂, a₃ = b₁c₂ + b₂c₁, a₄ = c₁c₂.
    """
    rows = np.asarray(rows, float)
    f1, z1, f2, z2 = (rows[..., i] for i in range(4))
    wn1 = 2 * math.pi * f1 / np.sqrt(np.maximum(1.0 - z1 * z1, 1e-12))
    wn2 = 2 * math.pi * f2 / np.sqrt(np.maximum(1.0 - z2 * z2, 1e-12))
    b1, c1, b2, c2 = 2 * z1 * wn1, wn1 * wn1, 2 * z2 * wn2, wn2 * wn2
    a1, a2, a3, a4 = b1 + b2, c1 + c2 + b1 * b2, b1 * c2 + b2 * c1, c1 * c2
    with np.errstate(divide="ignore", invalid="ignore"):
        r = a3 / a1
        return np.where(a1 == 0, -np.inf, a2 * r - r * r - a4)


def zimmerman_weissenburger(speeds: Sequence[float], modes: Sequence[tuple[float, float, float, float]],
                            stds: Sequence[tuple[float, float, float, float]] | None = None, *,
                            density: float = 1.225) -> Prediction:
    """Flutter speed from F(q) = B₂q² + B₁q + B₀ = 0 (least squares for > 3 points).

    modes : per speed (f₁ [Hz], ζ₁, f₂ [Hz], ζ₂) of the two coupling modes; stds alike.
    F is normalised by its first value so that the fit is well scaled.
    """
    method = "Zimmerman-Weissenburger"
    u = np.asarray(speeds, float)
    m = np.asarray(modes, float)
    n = u.size
    refusal = _too_few(method, u)
    if refusal is not None:
        return refusal
    q = _dynamic_pressure(u, density)

    def solve(mm: FloatArray) -> float | None:
        F = flutter_margins(mm)
        if not np.all(np.isfinite(F)) or F[0] == 0:
            return None
        return _speed_where_fit_crosses_zero(q, F / abs(F[0]), 2, density)

    speed = solve(m)
    F_now = flutter_margin(*m[int(np.argmax(q))])
    if F_now <= 0:
        return Prediction(method, float(np.max(u)), 0.0, "high", n,
                          "flutter margin already ≤ 0 at the current point")
    if speed is None:
        return Prediction(method, None, None, "none", n,
                          "the flutter-margin fit does not reach zero ahead of the test points")
    s = np.asarray(stds, float) if stds is not None else np.zeros_like(m)
    spread, found = None, 1.0
    if np.any(s > 0):
        rng = np.random.default_rng(0)
        draws = m[None] + s[None] * rng.standard_normal((_DRAWS,) + m.shape)
        spread, found = _zw_spread(q, draws, density)
    conf = _confidence(spread, speed, found < 0.9, highest=float(np.max(u)))
    return Prediction(method, speed, spread, conf, n, "quadratic F(q)"
                      + (" (exact through 3 points)" if n == 3 else " (least squares)"))


def _zw_spread(q: FloatArray, draws: FloatArray, density: float) -> tuple[float | None, float]:
    """(std of the flutter speeds, fraction found) over Monte Carlo ``draws`` (D, n, 4) of the
    modes: :func:`zimmerman_weissenburger`'s solve for every draw at once (a quadratic F(q)
    per draw, its first real root beyond the highest q)."""
    F = flutter_margins(draws)                                   # (D, n)
    good = np.all(np.isfinite(F), axis=1) & (F[:, 0] != 0)
    if not np.any(good):
        return None, 0.0
    F = F[good] / np.abs(F[good, :1])
    a, b, c = np.polyfit(q, F.T, 2)                              # each (D,)
    qmax = float(np.max(q)) * (1 - 1e-9)
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = b * b - 4 * a * c
        root = np.sqrt(np.where(disc >= 0, disc, np.nan))
        r1, r2 = (-b - root) / (2 * a), (-b + root) / (2 * a)
        linear = -c / b
    r1 = np.where(a == 0, linear, r1)
    r2 = np.where(a == 0, np.nan, r2)
    lo, hi = np.fmin(r1, r2), np.fmax(r1, r2)
    first = np.where(lo > qmax, lo, np.where(hi > qmax, hi, np.nan))
    speeds = np.sqrt(2 * first[np.isfinite(first)] / density)
    fraction = speeds.size / draws.shape[0]
    if speeds.size < 2:
        return None, fraction
    return float(np.std(speeds, ddof=1)), fraction


def envelope_margin(y: FloatArray, sample_rate: float, *, trim: float = 0.05) -> float:
    """1/T_c − 2/T [1/s] of a free decay (columns = channels, each scaled to unit RMS).

    T_c is the time centroid of the envelope √Σ|analytic_c|² (Cooper et al. 1993); the ends
    (``trim`` of the record) are dropped against Hilbert end effects.
    """
    y = np.asarray(y, float)
    if y.ndim == 1:
        y = y[:, None]
    y = y - np.mean(y, axis=0)
    rms = np.sqrt(np.mean(y ** 2, axis=0))
    y = y / np.where(rms > 0, rms, 1.0)
    env = np.sqrt(np.sum(np.abs(sps.hilbert(y, axis=0)) ** 2, axis=1))
    k = y.shape[0]
    sel = slice(int(trim * k), int((1 - trim) * k))
    e = env[sel]
    t = np.arange(e.size) / sample_rate
    tc = float(np.sum(t * e) / np.sum(e))
    return 1.0 / tc - 2.0 / t[-1]


def envelope_prediction(speeds: Sequence[float], margins: Sequence[float]) -> Prediction:
    """Flutter speed where the envelope margin, fitted linearly in U, reaches zero."""
    method = "envelope function"
    u = np.asarray(speeds, float)
    g = np.asarray(margins, float)
    n = u.size
    refusal = _too_few(method, u)
    if refusal is not None:
        return refusal
    if not np.all(np.isfinite(g)):
        return refused(method, n, "non-finite envelope margins")
    coef, cov = np.polyfit(u, g, 1, cov=True) if n > 3 else (np.polyfit(u, g, 1), None)
    root = _first_root_above(coef, float(np.max(u)) * (1 - 1e-9))
    if root is None:
        return Prediction(method, None, None, "none", n,
                          "the envelope margin does not fall to zero ahead of the test points")
    spread = None
    if cov is not None and np.all(np.isfinite(cov)):
        rng = np.random.default_rng(0)
        draws = rng.multivariate_normal(coef, cov, _DRAWS)
        roots = [-b / a for a, b in draws if a < 0]
        roots = [r for r in roots if r > np.max(u)]
        spread = float(np.std(roots, ddof=1)) if len(roots) > 2 else None
    return Prediction(method, float(root), spread,
                      _confidence(spread, root, highest=float(np.max(u))), n, "linear in U")


def flutter_alarm(predictions: Sequence[Prediction], current_speed: float, margin: float
                  ) -> list[str]:
    """Methods whose predicted flutter speed is below current_speed × (1 + margin)."""
    return [p.method for p in predictions
            if p.speed is not None and p.speed < current_speed * (1.0 + margin)]
