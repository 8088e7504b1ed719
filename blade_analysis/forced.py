"""Forced response to stepped or slow sine excitation (pure; no rclpy). analysis.md §5 item 10.

* :func:`harmonic_fit` — least-squares fit of x(t) = c + Σ_h [a_h cos hΩt + b_h sin hΩt] over
  the largest whole number of excitation periods in the window (h = ½, 1, 2, 3 by default:
  the sub-harmonic reveals period doubling). Returned as amplitude and phase per harmonic.
* :func:`first_harmonic_response` — amplitude ratio and phase of the response's first harmonic
  relative to the command channel's (the reference, as on the rig: the cam RVDT or the table
  accelerometer), plus the harmonic and sub-harmonic content of the response.
* :func:`sweep_hysteresis` — compares an up sweep with a down sweep: the jump frequencies
  (largest step-to-step amplitude change in each direction) and whether the two branches differ
  by more than ``tolerance`` anywhere (hysteresis flag).

Phases are in degrees in (−180, 180]; a response lagging the command has a negative phase.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["HarmonicFit", "ForcedPoint", "Hysteresis", "harmonic_fit",
           "first_harmonic_response", "refine_frequency", "sweep_hysteresis"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class HarmonicFit:
    """x ≈ mean + Σ amplitude_h cos(h Ω t + phase_h); ``periods`` whole periods were fitted."""

    frequency: float
    mean: float
    amplitude: dict[float, float]
    phase_deg: dict[float, float]
    periods: int
    residual_rms: float


@dataclass(frozen=True)
class ForcedPoint:
    """First-harmonic response at one excitation frequency."""

    frequency: float
    gain: float                 # |X₁| / |C₁| [response units per command unit]
    phase_deg: float            # ∠X₁ − ∠C₁
    response_amplitude: float
    command_amplitude: float
    subharmonic_ratio: float    # |X_½| / |X₁|
    harmonic_ratios: dict[float, float]  # |X_h| / |X₁| for h = 2, 3

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


@dataclass(frozen=True)
class Hysteresis:
    """Up/down sweep comparison."""

    hysteresis: bool
    max_difference: float       # largest |A_up − A_down| / max(A) on the common frequencies
    jump_up: float | None       # frequency of the jump on the up sweep [Hz], None if none
    jump_down: float | None     # likewise on the down sweep

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def _wrap(deg: float) -> float:
    return float((deg + 180.0) % 360.0 - 180.0) if deg != 180.0 else 180.0


def harmonic_fit(x: FloatArray, sample_rate: float, frequency: float, *,
                 harmonics: Sequence[float] = (0.5, 1.0, 2.0, 3.0),
                 start: float = 0.0) -> HarmonicFit:
    """Least-squares harmonic fit over whole periods of 1/``frequency`` (of the lowest
    harmonic, so that sub-harmonics are orthogonal too), starting at ``start`` seconds."""
    x = np.asarray(x, float)
    if not (math.isfinite(frequency) and frequency > 0):
        raise ValueError(f"frequency={frequency!r} must be finite and > 0")
    base = frequency * min(harmonics)
    i0 = int(round(start * sample_rate))
    per = sample_rate / base
    periods = int((x.size - i0) // per)
    if periods < 1:
        raise ValueError("the window holds less than one period of the lowest harmonic")
    n = int(round(periods * per))
    seg = x[i0:i0 + n]
    t = (i0 + np.arange(n)) / sample_rate
    cols = [np.ones(n)]
    for h in harmonics:
        w = 2 * math.pi * h * frequency
        cols += [np.cos(w * t), np.sin(w * t)]
    basis = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(basis, seg, rcond=None)
    amp, phase = {}, {}
    for i, h in enumerate(harmonics):
        a, b = coef[1 + 2 * i], coef[2 + 2 * i]
        amp[h] = float(math.hypot(a, b))
        phase[h] = _wrap(math.degrees(math.atan2(-b, a)))
    resid = float(np.sqrt(np.mean((seg - basis @ coef) ** 2)))
    return HarmonicFit(frequency, float(coef[0]), amp, phase, periods, resid)


def refine_frequency(x: FloatArray, sample_rate: float, guess: float, *,
                     span: float | None = None) -> float:
    """The frequency of a sine in x near ``guess``: the maximum of the sine |Σ x e^{−iωt}| (a DFT bin at any f) over [guess − span, guess + span] (default
    span: 3 lines of a whole-record FFT),
    on a grid of quarter lines and then by bounded Brent search around the best grid point.
    Exact for a pure sine to far below a spectral line, which a stroboscopic section needs."""
    from scipy.optimize import minimize_scalar

    x = np.asarray(x, float) - np.mean(x)
    t = np.arange(x.size) / sample_rate
    line = sample_rate / x.size
    width = span if span is not None else 3.0 * line

    def negative_amplitude(f: float) -> float:
        z = np.exp(-2j * math.pi * f * t) @ x     # one DFT bin at f (Hann-free: a pure sine)
        return -abs(z)

    grid = np.arange(max(guess - width, 0.25 * line), guess + width + 1e-12, 0.25 * line)
    best = float(grid[int(np.argmin([negative_amplitude(f) for f in grid]))])
    res = minimize_scalar(negative_amplitude, bounds=(max(best - 0.25 * line, 1e-6),
                                                      best + 0.25 * line),
                          method="bounded", options={"xatol": 1e-7 * max(guess, 1.0)})
    return float(res.x)


def first_harmonic_response(response: FloatArray, command: FloatArray, sample_rate: float,
                            frequency: float, *, start: float = 0.0) -> ForcedPoint:
    """Gain and phase of the response's first harmonic against the command's."""
    r = harmonic_fit(response, sample_rate, frequency, start=start)
    c = harmonic_fit(command, sample_rate, frequency, start=start)
    c1 = c.amplitude[1.0]
    if c1 <= 0:
        raise ValueError("the command channel has no first harmonic at this frequency")
    x1 = r.amplitude[1.0]
    ratios = {h: (r.amplitude[h] / x1 if x1 > 0 else 0.0) for h in (2.0, 3.0)}
    return ForcedPoint(frequency, x1 / c1, _wrap(r.phase_deg[1.0] - c.phase_deg[1.0]), x1, c1,
                       r.amplitude[0.5] / x1 if x1 > 0 else 0.0, ratios)


def sweep_hysteresis(up: Sequence[ForcedPoint], down: Sequence[ForcedPoint], *,
                     tolerance: float = 0.1, jump_ratio: float = 0.3) -> Hysteresis:
    """Up vs down sweep: hysteresis when the amplitudes at common frequencies differ by more
    than ``tolerance`` of the largest amplitude; a jump is a step change of more than
    ``jump_ratio`` of the larger amplitude between adjacent steps."""
    fu = np.array([p.frequency for p in up])
    au = np.array([p.response_amplitude for p in up])
    fd = np.array([p.frequency for p in down])
    ad = np.array([p.response_amplitude for p in down])
    order_u, order_d = np.argsort(fu), np.argsort(fd)
    fu, au, fd, ad = fu[order_u], au[order_u], fd[order_d], ad[order_d]
    lo, hi = max(fu[0], fd[0]), min(fu[-1], fd[-1])
    common = fu[(fu >= lo) & (fu <= hi)]
    scale = max(float(np.max(au)), float(np.max(ad)), 1e-300)
    diff = float(np.max(np.abs(np.interp(common, fu, au) - np.interp(common, fd, ad)))) / scale \
        if common.size else 0.0

    def jump(f: FloatArray, a: FloatArray) -> float | None:
        """Midpoint of the largest step change, if it exceeds ``jump_ratio`` of the larger."""
        if f.size < 2:
            return None
        d = np.abs(np.diff(a)) / np.maximum(np.maximum(a[1:], a[:-1]), 1e-300)
        k = int(np.argmax(d))
        return float(0.5 * (f[k] + f[k + 1])) if d[k] > jump_ratio else None

    return Hysteresis(diff > tolerance, diff, jump(fu, au), jump(fd, ad))
