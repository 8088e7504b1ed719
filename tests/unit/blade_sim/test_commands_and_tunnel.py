"""Command interpolation and the tunnel ramp (pure parts of the simulator node)."""

from __future__ import annotations

import math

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


def test_tunnel_ramps_at_its_rate_and_rejects_bad_setpoints():
    tunnel = Tunnel(10.0, 10.0, ramp_rate=2.0)
    tunnel.set(15.0)
    assert tunnel.advance(1.0) == pytest.approx(12.0)
    assert tunnel.advance(10.0) == 15.0
    for bad in (-1.0, MAX_AIRSPEED + 0.1, float("nan"), float("inf")):
        with pytest.raises(SimulationError, match="airspeed"):
            tunnel.set(bad)
    assert tunnel.setpoint == 15.0
    assert MAX_AIRSPEED == pytest.approx(89.3, abs=0.05)
