"""Spectra as on the paper's SD 380 signal analyzer, by scipy.signal (pure; no rclpy).

* :class:`SpectrumSettings` — lines, window (Hann, flat-top, uniform), averaging (overlap), like
  the analyzer's front panel. ``lines`` spectral lines need an FFT of 2.56 × lines points
  (SD 380: 400 lines ↔ 1024 points); the record is cut into segments of that length and
  averaged (Welch 1967).
* :func:`power_spectrum`, :func:`cross_spectrum`, :func:`coherence` — one-sided densities
  (``scipy.signal.welch`` / ``csd`` / ``coherence``), units² / Hz.
* :func:`dominant_peak` — peak frequency refined by a parabola through the log-PSD at the
  three bins around the maximum (Gaussian interpolation; exact for a Gaussian-shaped lobe,
  within ≈ 0.1 bin for Hann).
* :func:`harmonic_content` — the power at f₀/2, 2f₀, 3f₀ relative to f₀ (sub-harmonics reveal
  period doubling).
* :func:`spectral_flatness` — Wiener entropy: geometric over arithmetic mean of the PSD
  (≈ 1 white noise, → 0 line spectrum).
* :func:`half_power_damping` — ζ ≈ Δf₋₃dB / (2 f_n), refused ("unresolved") when the −3 dB band
  spans fewer than ``min_lines`` lines (analysis.md §4: the window smears the peak).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import signal as sps

__all__ = ["SpectrumSettings", "Peak", "HalfPower", "power_spectrum", "cross_spectrum",
           "coherence", "dominant_peak", "find_peaks_spectrum", "harmonic_content",
           "spectral_flatness", "half_power_damping", "WINDOWS"]

FloatArray = NDArray[np.float64]

#: Front-panel window names → scipy.signal window names.
WINDOWS = {"hann": "hann", "flattop": "flattop", "uniform": "boxcar"}


@dataclass(frozen=True)
class SpectrumSettings:
    """Analyzer settings.

    lines : number of spectral lines (segment = 2.56 × lines samples, rounded to a power of two
        if ``power_of_two``); a record shorter than a segment is analysed in one segment.
    window : 'hann' (general), 'flattop' (amplitude accuracy), 'uniform' (transients).
    overlap : fraction of a segment shared by consecutive averages (0 ≤ overlap < 1).
    """

    lines: int = 800
    window: str = "hann"
    overlap: float = 0.5
    power_of_two: bool = True

    def __post_init__(self) -> None:
        if self.window not in WINDOWS:
            raise ValueError(f"window={self.window!r}: choose one of {sorted(WINDOWS)}")
        if not (isinstance(self.lines, int) and self.lines >= 8):
            raise ValueError(f"lines={self.lines!r} must be an integer ≥ 8")
        if not 0.0 <= self.overlap < 1.0:
            raise ValueError(f"overlap={self.overlap!r} must be in [0, 1)")

    def segment(self, samples: int) -> int:
        """Segment length for a record of ``samples`` samples."""
        n = int(math.ceil(2.56 * self.lines))
        if self.power_of_two:
            n = 1 << (n - 1).bit_length()
        return max(8, min(n, samples))

    def welch_kwargs(self, samples: int) -> dict[str, object]:
        nperseg = self.segment(samples)
        return {"window": WINDOWS[self.window], "nperseg": nperseg,
                "noverlap": int(self.overlap * nperseg), "detrend": "constant"}


@dataclass(frozen=True)
class Peak:
    """An interpolated spectral peak: frequency [Hz], PSD at the peak [units²/Hz], bin index."""

    frequency: float
    density: float
    index: int


@dataclass(frozen=True)
class HalfPower:
    """Half-power damping: ζ (None if unresolved), lines in the −3 dB band, and why."""

    damping_ratio: float | None
    lines: int
    message: str


def _check(x: FloatArray, sample_rate: float) -> FloatArray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 8:
        raise ValueError(f"need a 1-D record of at least 8 samples, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("the record holds NaN or inf samples")
    if not (math.isfinite(sample_rate) and sample_rate > 0):
        raise ValueError(f"sample_rate={sample_rate!r} must be finite and > 0")
    return x


def power_spectrum(x: FloatArray, sample_rate: float,
                   settings: SpectrumSettings = SpectrumSettings()) -> tuple[FloatArray, FloatArray]:
    """(f [Hz], one-sided PSD [units²/Hz]) by Welch averaging; Σ PSD·Δf = variance (Parseval)."""
    x = _check(x, sample_rate)
    return sps.welch(x, fs=sample_rate, **settings.welch_kwargs(x.size))


def cross_spectrum(x: FloatArray, y: FloatArray, sample_rate: float,
                   settings: SpectrumSettings = SpectrumSettings()) -> tuple[FloatArray, FloatArray]:
    """(f, one-sided CSD G_xy); the phase of G_xy is the phase of y relative to x."""
    x, y = _check(x, sample_rate), _check(y, sample_rate)
    return sps.csd(x, y, fs=sample_rate, **settings.welch_kwargs(min(x.size, y.size)))


def coherence(x: FloatArray, y: FloatArray, sample_rate: float,
              settings: SpectrumSettings = SpectrumSettings()) -> tuple[FloatArray, FloatArray]:
    """(f, magnitude-squared coherence γ²) between x and y."""
    x, y = _check(x, sample_rate), _check(y, sample_rate)
    return sps.coherence(x, y, fs=sample_rate, **settings.welch_kwargs(min(x.size, y.size)))


def _interpolate(freq: FloatArray, psd: FloatArray, k: int) -> Peak:
    df = freq[1] - freq[0]
    if 1 <= k < psd.size - 1 and np.all(psd[k - 1:k + 2] > 0):
        a, b, c = np.log(psd[k - 1:k + 2])
        denom = a - 2.0 * b + c
        if denom < 0:
            delta = 0.5 * (a - c) / denom
            return Peak(float(freq[k] + delta * df), float(np.exp(b - 0.25 * (a - c) * delta)), k)
    return Peak(float(freq[k]), float(psd[k]), k)


def dominant_peak(freq: FloatArray, psd: FloatArray, *, fmin: float = 0.0,
                  fmax: float = math.inf) -> Peak | None:
    """The largest peak in [fmin, fmax] (DC excluded), log-parabola interpolated; None if flat."""
    band = np.flatnonzero((freq > max(fmin, 0.0)) & (freq <= fmax))
    if band.size < 3 or not np.any(psd[band] > 0):
        return None
    k = int(band[np.argmax(psd[band])])
    return _interpolate(freq, psd, k)


def find_peaks_spectrum(freq: FloatArray, psd: FloatArray, *, count: int = 5,
                        min_ratio: float = 1e-4, fmin: float = 0.0) -> list[Peak]:
    """Up to ``count`` peaks (local maxima ≥ ``min_ratio`` × the largest), strongest first."""
    band = freq > fmin
    if np.count_nonzero(band) < 3:
        return []
    top = float(np.max(psd[band]))
    idx, _ = sps.find_peaks(np.where(band, psd, 0.0), height=min_ratio * top)
    idx = sorted(idx, key=lambda i: -psd[i])[:count]
    return [_interpolate(freq, psd, int(i)) for i in idx]


def _band_power(freq: FloatArray, psd: FloatArray, f: float, half_width: float) -> float:
    sel = np.abs(freq - f) <= half_width
    return float(np.sum(psd[sel]) * (freq[1] - freq[0])) if np.any(sel) else 0.0


def harmonic_content(freq: FloatArray, psd: FloatArray, fundamental: float, *,
                     bins: int = 3) -> dict[str, float]:
    """Power at f₀/2, 2f₀, 3f₀ as fractions of the power at f₀ (±``bins`` lines each).

    ``thd`` is √(P(2f₀) + P(3f₀)) / √P(f₀), the total harmonic distortion of the first two
    overtones.
    """
    df = freq[1] - freq[0]
    hw = bins * df
    p1 = _band_power(freq, psd, fundamental, hw)
    if p1 <= 0:
        return {"subharmonic_half": 0.0, "harmonic_2": 0.0, "harmonic_3": 0.0, "thd": 0.0}
    ratios = {"subharmonic_half": _band_power(freq, psd, fundamental / 2, hw) / p1,
              "harmonic_2": _band_power(freq, psd, 2 * fundamental, hw) / p1,
              "harmonic_3": _band_power(freq, psd, 3 * fundamental, hw) / p1}
    ratios["thd"] = math.sqrt(ratios["harmonic_2"] + ratios["harmonic_3"])
    return ratios


def spectral_flatness(psd: FloatArray, *, floor: float = 1e-300) -> float:
    """Wiener entropy exp(mean ln P) / mean P over the non-DC lines, in (0, 1]."""
    p = np.maximum(np.asarray(psd, dtype=float)[1:], floor)
    mean = float(np.mean(p))
    return float(np.exp(np.mean(np.log(p))) / mean) if mean > 0 else 0.0


def half_power_damping(freq: FloatArray, psd: FloatArray, *, fmin: float = 0.0,
                       fmax: float = math.inf, min_lines: int = 5) -> HalfPower:
    """ζ from the −3 dB bandwidth of the dominant peak in [fmin, fmax].

    The band edges are linearly interpolated; the estimate is refused when the band spans fewer
    than ``min_lines`` lines (segment too short to resolve the peak: analysis.md AT-5).
    """
    peak = dominant_peak(freq, psd, fmin=fmin, fmax=fmax)
    if peak is None:
        return HalfPower(None, 0, "no peak")
    k, half = peak.index, 0.5 * psd[peak.index]
    lo = k
    while lo > 0 and psd[lo] > half:
        lo -= 1
    hi = k
    while hi < psd.size - 1 and psd[hi] > half:
        hi += 1
    lines = hi - lo - 1
    if lines < min_lines or psd[lo] > half or psd[hi] > half:
        return HalfPower(None, max(lines, 0),
                         f"unresolved: {max(lines, 0)} lines in the -3 dB band (< {min_lines})")

    def edge(i_out: int, i_in: int) -> float:
        return float(np.interp(half, [psd[i_out], psd[i_in]], [freq[i_out], freq[i_in]]))

    f_lo = edge(lo, lo + 1)
    f_hi = float(np.interp(half, [psd[hi], psd[hi - 1]], [freq[hi], freq[hi - 1]]))
    return HalfPower((f_hi - f_lo) / (2.0 * peak.frequency), lines, "ok")
