"""Limit-cycle metrics of a response window (pure; no rclpy). analysis.md §3 and §5 items 4–5.

* :func:`envelope_growth` — σ [1/s] and its standard error from a line fit of the log Hilbert
  envelope of the dominant mode (band-passed ±30 % around it, 10 % trimmed at each end); the
  state is ``decaying`` / ``steady`` / ``growing`` by |σ| against max(``abs_tol``,
  ``rel_tol`` · ω).
* :func:`peak_bounds` — LC_u / LC_l: the largest cycle maximum and the smallest cycle minimum of
  the window (the paper's upper and lower LCO bounds), the means of the cycle maxima and
  minima and the coefficient of variation of the cycle peak-to-peak amplitude (scatter; small
  for a true LCO).
* :func:`lco_metrics` — the above per channel, the LCO frequency (interpolated PSD peak) and the
  phase of each channel relative to the reference channel at that frequency (from the
  cross-spectrum).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy import signal as sps

from .spectra import SpectrumSettings, dominant_peak, power_spectrum

__all__ = ["Growth", "PeakBounds", "LCOMetrics", "envelope_growth", "peak_bounds",
           "lco_metrics"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Growth:
    """Envelope growth rate σ [1/s] ± its standard error, and the resulting state."""

    rate: float
    rate_std: float
    frequency: float
    state: str          # "decaying", "steady", "growing" or "quiet"


@dataclass(frozen=True)
class PeakBounds:
    """Peak statistics [channel units]."""

    upper: float             # LC_u: the largest maximum
    lower: float             # LC_l: the smallest minimum
    mean_upper: float
    mean_lower: float
    amplitude_cv: float      # std / mean of the cycle peak-to-peak amplitudes
    cycles: int


@dataclass(frozen=True)
class LCOMetrics:
    """LCO metrics of one window over its channels."""

    frequency: float
    state: str
    growth: dict[str, Growth] = field(default_factory=dict)
    bounds: dict[str, PeakBounds] = field(default_factory=dict)
    phase_deg: dict[str, float] = field(default_factory=dict)   # relative to the reference
    reference: str = ""

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


@lru_cache(maxsize=256)
def _bandpass(order: int, low: float, high: float, sample_rate: float) -> np.ndarray:
    """Butterworth band-pass in second-order sections (designs are cached: they recur)."""
    return sps.butter(order, [low, high], btype="bandpass", fs=sample_rate, output="sos")


def _band(frequency: float, sample_rate: float, order: int) -> np.ndarray | None:
    lo, hi = 0.7 * frequency, min(1.3 * frequency, 0.45 * sample_rate)
    if not (frequency > 0 and hi > lo):
        return None
    return _bandpass(order, float(f"{lo:.6g}"), float(f"{hi:.6g}"), float(sample_rate))


def envelope_growth(x: FloatArray, sample_rate: float, *, frequency: float | None = None,
                    rel_tol: float = 1e-3, abs_tol: float = 0.05, trim: float = 0.1,
                    noise_floor: float = 0.0) -> Growth:
    """σ from the Hilbert envelope of the band-passed dominant mode (analysis.md §3)."""
    x = np.asarray(x, float)
    x = x - np.mean(x)
    rms = float(np.sqrt(np.mean(x * x)))
    if rms <= noise_floor or rms == 0.0:
        return Growth(0.0, 0.0, 0.0, "quiet")
    if frequency is None:
        peak = dominant_peak(*power_spectrum(x, sample_rate))
        frequency = peak.frequency if peak else 0.0
    sos = _band(frequency, sample_rate, 4)
    y = sps.sosfiltfilt(sos, x) if sos is not None else x
    env = np.abs(sps.hilbert(y))
    n = y.size
    sel = slice(int(trim * n), max(int((1 - trim) * n), int(trim * n) + 3))
    t = np.arange(n)[sel] / sample_rate
    e = np.log(np.maximum(env[sel], 1e-300))
    (slope, icept), cov = np.polyfit(t, e, 1, cov=True) if t.size > 3 else (np.polyfit(t, e, 1), np.zeros((2, 2)))
    # The envelope samples are strongly correlated: inflate the standard error by the number of
    # samples per cycle (one independent value per cycle).
    per_cycle = sample_rate / frequency if frequency > 0 else 1.0
    std = float(math.sqrt(max(cov[0, 0], 0.0) * per_cycle))
    tol = max(abs_tol, rel_tol * 2 * math.pi * frequency)
    state = "growing" if slope > tol else "decaying" if slope < -tol else "steady"
    return Growth(float(slope), std, float(frequency), state)


def peak_bounds(x: FloatArray, sample_rate: float, frequency: float) -> PeakBounds:
    """LC_u, LC_l and the cycle-amplitude scatter.

    Cycles are cut at the upward crossings of the fundamental (x band-passed ±30 % around
    ``frequency``); in each cycle the maximum and minimum are taken from x smoothed by a cubic
    Savitzky–Golay filter over ≈ 1/12 period (harmonics kept, sensor noise reduced). LC_u is
    the largest cycle maximum and LC_l the smallest cycle minimum.
    """
    x = np.asarray(x, float)
    if not (frequency > 0 and 0.45 * sample_rate > 1.3 * frequency):
        return PeakBounds(float(np.max(x)), float(np.min(x)), float(np.max(x)),
                          float(np.min(x)), math.nan, 0)
    per = sample_rate / frequency
    window = max(5, int(per / 12) | 1)
    smooth = sps.savgol_filter(x, window, 3) if x.size > window else x
    fundamental = sps.sosfiltfilt(_band(frequency, sample_rate, 2), x - np.mean(x))
    ups = np.flatnonzero((fundamental[:-1] < 0) & (fundamental[1:] >= 0)) + 1
    if ups.size < 2:
        return PeakBounds(float(np.max(smooth)), float(np.min(smooth)), float(np.max(smooth)),
                          float(np.min(smooth)), math.nan, 0)
    highs = np.maximum.reduceat(smooth[ups[0]:ups[-1]], ups[:-1] - ups[0])
    lows = np.minimum.reduceat(smooth[ups[0]:ups[-1]], ups[:-1] - ups[0])
    p2p = highs - lows
    mean = float(np.mean(p2p))
    cv = float(np.std(p2p) / mean) if mean > 0 else math.nan
    return PeakBounds(float(np.max(highs)), float(np.min(lows)), float(np.mean(highs)),
                      float(np.mean(lows)), cv, int(p2p.size))


def lco_metrics(channels: Mapping[str, FloatArray], sample_rate: float, *,
                reference: str | None = None, settings: SpectrumSettings = SpectrumSettings(),
                noise_floor: Mapping[str, float] | None = None, rel_tol: float = 1e-3,
                abs_tol: float = 0.05) -> LCOMetrics:
    """LCO frequency (from the reference channel), per-channel growth and bounds, phases."""
    names: Sequence[str] = list(channels)
    if not names:
        raise ValueError("no channels")
    ref = reference or names[0]
    if ref not in channels:
        raise ValueError(f"reference channel {ref!r} is not among {list(names)}")
    floors = noise_floor or {}
    f, p = power_spectrum(channels[ref], sample_rate, settings)
    peak = dominant_peak(f, p)
    freq = peak.frequency if peak else 0.0
    growth = {c: envelope_growth(channels[c], sample_rate, frequency=freq or None,
                                 rel_tol=rel_tol, abs_tol=abs_tol,
                                 noise_floor=floors.get(c, 0.0)) for c in names}
    bounds = {c: peak_bounds(channels[c], sample_rate, freq) for c in names}
    phase = {}
    if peak is not None:
        block = np.vstack([np.asarray(channels[c], float) for c in names])
        kwargs = settings.welch_kwargs(block.shape[1])
        _, g = sps.csd(np.asarray(channels[ref], float)[None, :], block, fs=sample_rate,
                       axis=-1, **kwargs)
        phase = {c: float(np.degrees(np.angle(g[i, peak.index]))) for i, c in enumerate(names)}
    state = growth[ref].state
    return LCOMetrics(freq, state, growth, bounds, phase, ref)
