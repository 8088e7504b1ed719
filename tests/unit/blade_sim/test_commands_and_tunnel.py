"""Command interpolation and the tunnel ramp (pure parts of the simulator node)."""

from __future__ import annotations


import numpy as np
import pytest

from blade_excitation.waveforms import Sine
from blade_sim.commands import CommandBuffer
from blade_sim.errors import SimulationError
from blade_sim.tunnel import MAX_AIRSPEED, Tunnel


def test_quintic_hermite_reproduces_polynomials_and_sines():
    buf = CommandBuffer()
    t = np.linspace(0.0, 1.0, 11)
    p = lambda x: 1 + 2 * x - 3 * x**2 + 0.5 * x**3 - x**4 + 0.3 * x**5  # noqa: E731
    dp = lambda x: 2 - 6 * x + 1.5 * x**2 - 4 * x**3 + 1.5 * x**4  # noqa: E731
    ddp = lambda x: -6 + 3 * x - 12 * x**2 + 6 * x**3  # noqa: E731
    buf.add(t, p(t), dp(t), ddp(t))
    x = np.linspace(0.0, 1.0, 1001)
    v, dv, ddv = buf.evaluate(x)
    np.testing.assert_allclose(v, p(x), atol=1e-12)
    np.testing.assert_allclose(dv, dp(x), atol=1e-10)
    np.testing.assert_allclose(ddv, ddp(x), atol=1e-8)
    sine = Sine(0.02, 4.3)
    t = np.arange(0.0, 1.0, 0.002)
    buf = CommandBuffer()
    buf.add(t, *sine.evaluate(t))
    x = np.linspace(0.0, 0.99, 777)
    np.testing.assert_allclose(buf.evaluate(x)[0], sine.evaluate(x)[0], atol=1e-12)


def test_new_segments_replace_the_future_and_the_end_holds():
    buf = CommandBuffer()
    buf.add([0.0, 1.0, 2.0], [0.0, 1.0, 2.0], [1.0, 1.0, 1.0])
    buf.add([1.5, 2.5], [5.0, 5.0])
    assert buf.size == 4 and buf.horizon == 2.5
    assert buf(3.0) == (5.0, 0.0, 0.0) and buf(-1.0) == (0.0, 0.0, 0.0)
    buf.prune(2.0)
    assert buf.size == 2 and buf(2.2)[0] == pytest.approx(5.0)


@pytest.mark.parametrize("times,values,match", [
    ([0.0, 0.0], [1.0, 2.0], "strictly increasing"),
    ([0.0, 1.0], [1.0, float("nan")], "NaN"),
    ([0.0, 1.0], [1.0], "differ in length"),
])
def test_bad_points_are_rejected_and_nothing_is_stored(times, values, match):
    buf = CommandBuffer("cam_pitch")
    with pytest.raises(SimulationError, match=match):
        buf.add(times, values)
    assert buf.size == 0


def test_segments_replace_their_span_only_whatever_the_arrival_order(rng):
    """Chunks that share their end points give one command in any order of arrival."""
    sine = Sine(0.02, 4.3, ramp=0.1)
    chunks = []
    for j in range(8):
        t = 0.1 * j + 0.002 * np.arange(51)
        chunks.append((t, *sine.evaluate(t)))
    x = np.linspace(0.0, 0.8, 4001)
    reference = CommandBuffer()
    for chunk in chunks:
        reference.add(*chunk)
    expected = reference.evaluate(x)
    np.testing.assert_allclose(expected[0], sine.evaluate(x)[0], atol=1e-11)
    for _ in range(5):
        shuffled = CommandBuffer()
        for i in rng.permutation(len(chunks)):
            shuffled.add(*chunks[i])
        for got, want in zip(shuffled.evaluate(x), expected):
            assert np.array_equal(got, want)


def test_a_gap_between_segments_holds_the_last_value():
    buf = CommandBuffer()
    buf.add([0.0, 1.0], [0.0, 0.2], [0.2, 0.2])
    buf.add([4.0, 5.0], [-1.0, 3.0], [4.0, 4.0])
    v, dv, _ = buf.evaluate(np.array([1.0, 2.0, 3.999, 4.0, 4.5]))
    np.testing.assert_array_equal(v[:3], 0.2)          # held across the gap, not interpolated
    np.testing.assert_array_equal(dv[1:3], 0.0)
    assert v[3] == -1.0 and -1.0 < v[4] < 3.0
    assert buf(0.0) == (0.0, 0.2, 0.0)                 # on a point: its values exactly


def test_tunnel_ramps_sample_by_sample_however_the_run_is_cut():
    tunnel = Tunnel(10.0, ramp_rate=2.0, sample_rate=1000.0)
    tunnel.set(15.0, 0)
    assert tunnel.speed(1000) == pytest.approx(12.0)
    assert tunnel.speed(2500) == 15.0 and tunnel.at_rest_from(0) == 2500
    pieces = np.concatenate([tunnel.speeds(0, 700), tunnel.speeds(700, 2300)])
    np.testing.assert_array_equal(pieces, tunnel.speeds(0, 3000))
    tunnel.set(0.0, 1200)                               # from 12.4 m/s, down at 2 m/s²
    assert tunnel.speed(1200) == pytest.approx(12.4) and tunnel.speed(7400) == 0.0
    for bad in (-1.0, MAX_AIRSPEED + 0.1, float("nan"), float("inf")):
        with pytest.raises(SimulationError, match="airspeed"):
            tunnel.set(bad, 1300)
    assert tunnel.setpoint == 0.0
    assert MAX_AIRSPEED == pytest.approx(89.3, abs=0.05)
