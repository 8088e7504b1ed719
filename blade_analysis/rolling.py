"""Rolling-window metrics of measured channels (pure; used live by the analyzer node).

Per channel over the last ``window`` seconds: RMS about the mean, peak bounds, Welch PSD
(scipy.signal.welch, Hann), the dominant frequency (:func:`blade_analysis.spectra.dominant_peak`),
and a motion state from the envelope growth rate:

* ``quiet`` — RMS below the channel's noise floor;
* ``decaying`` / ``steady`` / ``growing`` — the growth rate σ of the Hilbert envelope of the
  band-passed dominant mode (:func:`blade_analysis.lco.envelope_growth`, the rule the per-point
  analysis uses too), compared with ±``growth_threshold`` [1/s] (steady is an LCO candidate).

The deeper methods (modal identification, flutter prediction, chaos) plug in behind the same
interface in the signal-analysis issue.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.signal import welch

from .lco import envelope_growth
from .spectra import dominant_peak

__all__ = ["ChannelMetrics", "RollingAnalyzer", "channel_metrics",
           "format_metrics"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ChannelMetrics:
    """Metrics of one channel over one window (channel units; frequencies in Hz)."""

    channel: str
    samples: int
    mean: float
    rms: float
    maximum: float
    minimum: float
    dominant_frequency: float
    growth_rate: float
    state: str


def channel_metrics(name: str, x: FloatArray, sample_rate: float, *, nperseg: int = 1024,
                    nfft: int = 8192, noise_floor: float = 0.0,
                    growth_threshold: float = 0.2) -> tuple[ChannelMetrics, FloatArray, FloatArray]:
    """(metrics, frequency axis, PSD) of one window of one channel."""
    n = x.size
    mean = float(np.mean(x))
    rms = float(np.sqrt(np.mean((x - mean) ** 2)))
    seg = min(nperseg, n)
    freq, psd = welch(x, fs=sample_rate, window="hann", nperseg=seg, nfft=max(nfft, seg),
                      detrend="constant")
    peak = dominant_peak(freq, psd)
    dominant = peak.frequency if peak is not None else 0.0
    growth = envelope_growth(x, sample_rate, frequency=dominant or None, rel_tol=0.0,
                             abs_tol=growth_threshold, noise_floor=noise_floor)
    return (ChannelMetrics(name, n, mean, rms, float(np.max(x)), float(np.min(x)), dominant,
                           growth.rate, growth.state), freq, psd)


class RollingAnalyzer:
    """Keeps the last ``window`` seconds of each channel and computes metrics on demand."""

    def __init__(self, channels: list[str], sample_rate: float, window: float = 2.0, *,
                 noise_floor: dict[str, float] | None = None, growth_threshold: float = 0.2) -> None:
        self.channels = list(channels)
        self.sample_rate = sample_rate
        self.capacity = max(8, int(round(window * sample_rate)))
        self._buffers: dict[str, deque[float]] = {c: deque(maxlen=self.capacity)
                                                  for c in self.channels}
        self._stamps: deque[float] = deque(maxlen=self.capacity)
        self.noise_floor = noise_floor or {}
        self.growth_threshold = growth_threshold
        self.received = 0
        self.gaps = 0
        self._last_stamp: float | None = None

    def add(self, stamp: float, values: dict[str, float]) -> None:
        """Append one sample (stamp in s); counts gaps in the sample grid."""
        if self._last_stamp is not None:
            expected = self._last_stamp + 1.0 / self.sample_rate
            if stamp > expected + 0.5 / self.sample_rate:
                self.gaps += int(round((stamp - self._last_stamp) * self.sample_rate)) - 1
        self._last_stamp = stamp
        self._stamps.append(stamp)
        self.received += 1
        for c in self.channels:
            self._buffers[c].append(values.get(c, math.nan))

    @staticmethod
    def update_due(stamp: float, period: float) -> bool:
        """True on the sample whose stamp lands on the absolute grid k × ``period`` (±½ µs)."""
        k = round(stamp / period)
        return k > 0 and abs(stamp - k * period) < 5e-7

    @property
    def full(self) -> bool:
        """True once a whole window is buffered."""
        return len(self._stamps) == self.capacity

    def compute(self) -> tuple[list[ChannelMetrics], FloatArray, dict[str, FloatArray]]:
        """Metrics and PSDs of every channel over the buffered window."""
        metrics, psds = [], {}
        freq = np.zeros(0)
        for c in self.channels:
            x = np.asarray(self._buffers[c], dtype=float)
            if x.size < 8 or not np.all(np.isfinite(x)):
                continue
            m, freq, psd = channel_metrics(c, x, self.sample_rate,
                                           noise_floor=self.noise_floor.get(c, 0.0),
                                           growth_threshold=self.growth_threshold)
            metrics.append(m)
            psds[c] = psd
        return metrics, freq, psds


def format_metrics(m: ChannelMetrics, analyzer: RollingAnalyzer) -> dict[str, str]:
    """The metric key/value strings of ``/analysis/metrics`` (live and offline use this)."""
    return {"state": m.state, "samples": str(m.samples), "mean": f"{m.mean:.9g}",
            "rms": f"{m.rms:.9g}", "max": f"{m.maximum:.9g}", "min": f"{m.minimum:.9g}",
            "dominant_frequency_hz": f"{m.dominant_frequency:.6g}",
            "growth_rate_per_s": f"{m.growth_rate:.6g}",
            "window_s": f"{analyzer.capacity / analyzer.sample_rate:g}"}
