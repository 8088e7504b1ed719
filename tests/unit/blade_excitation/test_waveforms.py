"""Excitation waveforms: exact derivatives, frequencies and edges."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_excitation.waveforms import Burst, Constant, LinearSweep, LogSweep, Sine, Step, Sum

SIGNALS = [
    Sine(0.02, 5.0, phase=0.3, start=0.1, stop=0.9, ramp=0.05),
    LinearSweep(0.01, 2.0, 20.0, duration=1.0, start=0.05, ramp=0.02),
    LogSweep(0.01, 2.0, 20.0, duration=1.0, ramp=0.02),
    Step(0.03, time=0.2, rise_time=0.05),
    Burst(0.01, 8.0, cycles=3, start=0.1),
    Sum((Sine(0.01, 3.0), Constant(0.02))),
]


@pytest.mark.parametrize("signal", SIGNALS, ids=lambda s: type(s).__name__)
def test_derivatives_match_finite_differences(signal):
    h = 1e-6
    for t in np.linspace(0.0, 1.2, 97) + 1.234e-4:  # off the edges of the abrupt Burst
        x, dx, ddx = signal(t)
        xp, dxp, _ = signal(t + h)
        xm, dxm, _ = signal(t - h)
        scale = 1.0 + abs(dx)
        assert dx == pytest.approx((xp - xm) / (2 * h), abs=1e-5 * scale)
        assert ddx == pytest.approx((dxp - dxm) / (2 * h), abs=1e-3 * (1.0 + abs(ddx)))


def test_paper_cosine_and_zero_crossings():
    theta_c, omega = math.radians(1.0), 2 * math.pi * 4.3
    cam = Sine(theta_c, 4.3, phase=math.pi / 2)
    for t in (0.0, 0.1, 0.37):
        assert cam(t)[0] == pytest.approx(theta_c * math.cos(omega * t))


@pytest.mark.parametrize("cls,expected", [(LinearSweep, lambda t: 2.0 + 9.0 * t),
                                            (LogSweep, lambda t: 2.0 * 10.0 ** (t / 2.0))])
def test_sweeps_follow_their_instantaneous_frequency(cls, expected):
    """Zero-crossing spacing near the end of a 2-20 Hz, 2 s sweep gives f(t)."""
    sweep = cls(1.0, 2.0, 20.0, duration=2.0)
    t = np.linspace(1.8, 1.999, 200001)
    x = sweep.evaluate(t)[0]
    zeros = t[np.flatnonzero(np.sign(x[:-1]) != np.sign(x[1:]))]
    local = 0.5 / np.diff(zeros)
    mid = 0.5 * (zeros[1:] + zeros[:-1])
    np.testing.assert_allclose(local, expected(mid), rtol=2e-3)
    assert sweep(2.5) == (0.0, 0.0, 0.0)


def test_invalid_waveforms_are_rejected():
    with pytest.raises(ValueError, match="frequency"):
        Sine(0.01, 0.0)
    with pytest.raises(ValueError, match="amplitude"):
        Sine(float("nan"), 1.0)
    with pytest.raises(ValueError, match="stop"):
        Sine(0.01, 1.0, start=1.0, stop=0.5)
    with pytest.raises(ValueError, match="f0 != f1"):
        LogSweep(0.01, 5.0, 5.0, duration=1.0)


@pytest.mark.parametrize("signal", SIGNALS, ids=lambda s: type(s).__name__)
def test_vectorised_evaluation_equals_the_scalar_call(signal):
    t = np.linspace(-0.1, 1.3, 301)
    x, dx, ddx = signal.evaluate(t)
    scalar = np.array([signal(tt) for tt in t])
    np.testing.assert_array_equal(np.column_stack([x, dx, ddx]), scalar)
