"""Rolling metrics on synthetic signals with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from blade_analysis.rolling import RollingAnalyzer, channel_metrics

FS = 1000.0


def test_damped_sine_frequency_rate_and_state():
    t = np.arange(0, 2, 1 / FS)
    x = np.exp(-1.5 * t) * np.sin(2 * np.pi * 18.6 * t)
    m, freq, psd = channel_metrics("x", x, FS)
    assert m.dominant_frequency == pytest.approx(18.6, rel=5e-3)
    assert m.growth_rate == pytest.approx(-1.5, rel=0.05) and m.state == "decaying"
    assert np.argmax(psd) == np.argmin(np.abs(freq - 18.6))


def test_steady_and_growing_and_quiet():
    t = np.arange(0, 2, 1 / FS)
    assert channel_metrics("x", 0.1 * np.sin(2 * np.pi * 12 * t), FS)[0].state == "steady"
    grow = channel_metrics("x", np.exp(2.0 * t) * np.sin(2 * np.pi * 12 * t), FS)[0]
    assert grow.state == "growing" and grow.growth_rate == pytest.approx(2.0, rel=0.05)
    assert channel_metrics("x", 1e-9 * np.sin(2 * np.pi * 12 * t), FS,
                           noise_floor=1e-6)[0].state == "quiet"
    rms = channel_metrics("x", 0.1 * np.sin(2 * np.pi * 12 * t), FS)[0].rms
    assert rms == pytest.approx(0.1 / np.sqrt(2), rel=1e-3)
    assert channel_metrics("x", np.zeros(100), FS)[0].state == "quiet"


def test_rolling_window_and_gap_count():
    ra = RollingAnalyzer(["a"], FS, window=0.1)
    for k in range(1, 151):
        if k == 120:
            continue  # one missing sample
        ra.add(k / FS, {"a": np.sin(k / 10.0)})
    assert ra.full and ra.gaps == 1 and ra.received == 149
    metrics, _f, psds = ra.compute()
    assert metrics[0].samples == 100 and "a" in psds
