"""Synthetic signals of analysis.md §6 (fixed seeds), shared by the acceptance tests."""

from __future__ import annotations

import math

import numpy as np
from scipy import signal as sps

from blade_analysis.synthetic import binary_flutter_poles  # noqa: F401  (AT-6, one definition)

MODES = ((15.8, 0.02, 1.0), (41.0, 0.01, 0.5))


def free_decay(duration: float, snr_db: float, *, fs: float = 1000.0, seed: int = 1,
               modes=MODES) -> np.ndarray:
    """Σ A e^{−ζω_n t} cos(2π f_d t) plus white noise at the given SNR (AT-1, AT-2)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration * fs))) / fs
    x = np.zeros_like(t)
    for f, z, a in modes:
        wn = 2 * math.pi * f / math.sqrt(1 - z * z)
        x += a * np.exp(-z * wn * t) * np.cos(2 * math.pi * f * t)
    noise = rng.standard_normal(t.size) * math.sqrt(np.mean(x ** 2) / 10 ** (snr_db / 10))
    return x + noise


def random_response(duration: float, *, fs: float = 500.0, seed: int = 1,
                    sensor_noise: float = 0.05) -> np.ndarray:
    """Two channels of a white-noise-forced 2-mode modal model (exact discrete poles), with
    ``sensor_noise`` × RMS white noise per channel (AT-4, AT-5)."""
    rng = np.random.default_rng(seed)
    n = int(round(duration * fs))
    q = []
    for f, z, _ in MODES:
        wn = 2 * math.pi * f / math.sqrt(1 - z * z)
        p = np.exp(complex(-z * wn, 2 * math.pi * f) / fs)
        q.append(sps.lfilter([1.0], [1.0, -2 * p.real, abs(p) ** 2], rng.standard_normal(n)))
    y = np.column_stack(q) @ np.array([[1.0, 0.6], [0.5, -1.0]]).T
    return y + sensor_noise * np.std(y, axis=0) * rng.standard_normal(y.shape)
