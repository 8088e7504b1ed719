"""Excitation commands received as time-stamped trajectory points, interpolated exactly.

The excitation node sends the cam pitch θ(t) and the table displacement v_b(t) ahead of time as
points (t, x, ẋ, ẍ). Between two points the command is the quintic Hermite polynomial that
matches value, first and second derivative at both ends, so polynomial waveforms up to degree 5
are reproduced exactly and sines to O(h⁶); the commanded acceleration (a force on the blade) is
continuous. DDS jitter only changes when points arrive, never the waveform. Before the first
point the command is zero; after the last one it holds that value with zero rate (the cam
stops where it is).

This module is pure (no rclpy); the simulator node feeds it from ``trajectory_msgs`` messages.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import SimulationError

__all__ = ["CommandBuffer"]

FloatArray = NDArray[np.float64]
Triple = tuple[FloatArray, FloatArray, FloatArray]


class CommandBuffer:
    """Piecewise-quintic command signal built from (t, x, ẋ, ẍ) points.

    Implements the ``TimeSignal`` protocol (scalar call) and the vectorised ``evaluate``.
    """

    def __init__(self, name: str = "command") -> None:
        self.name = name
        self._t = np.zeros(0)
        self._x = np.zeros((0, 3))

    @property
    def size(self) -> int:
        """Number of stored points."""
        return self._t.size

    @property
    def horizon(self) -> float:
        """Time of the last point (−inf when empty)."""
        return float(self._t[-1]) if self._t.size else -math.inf

    def add(self, times: ArrayLike, position: ArrayLike, velocity: ArrayLike | None = None,
            acceleration: ArrayLike | None = None) -> None:
        """Insert points; they replace every stored point at or after their first time.

        Raises
        ------
        SimulationError
            Non-finite values, times not strictly increasing, or mismatched lengths. Nothing
            is stored then.
        """
        t = np.asarray(times, dtype=float).ravel()
        x = np.asarray(position, dtype=float).ravel()
        v = np.zeros_like(t) if velocity is None else np.asarray(velocity, dtype=float).ravel()
        a = np.zeros_like(t) if acceleration is None else np.asarray(acceleration, dtype=float).ravel()
        if not (t.size == x.size == v.size == a.size):
            raise SimulationError(f"{self.name}: times, positions, velocities and accelerations "
                                  f"differ in length ({t.size}, {x.size}, {v.size}, {a.size})")
        if t.size == 0:
            return
        for label, arr in (("time", t), ("position", x), ("velocity", v), ("acceleration", a)):
            if not np.all(np.isfinite(arr)):
                raise SimulationError(f"{self.name}: a {label} is NaN or infinite")
        if np.any(np.diff(t) <= 0):
            raise SimulationError(f"{self.name}: point times must be strictly increasing")
        keep = self._t < t[0]
        self._t = np.concatenate([self._t[keep], t])
        self._x = np.vstack([self._x[keep], np.column_stack([x, v, a])])

    def prune(self, before: float) -> None:
        """Forget points no longer needed for times ≥ ``before`` (keeps one point before it)."""
        if self._t.size < 3:
            return
        i = int(np.searchsorted(self._t, before, side="right")) - 1
        if i > 0:
            self._t, self._x = self._t[i:], self._x[i:]

    def evaluate(self, t: ArrayLike) -> Triple:
        """(x, ẋ, ẍ) at the times ``t``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((3, t.size))
        if self._t.size == 0:
            return out[0], out[1], out[2]
        last = t > self._t[-1]
        out[0, last] = self._x[-1, 0]
        first = t < self._t[0]
        inside = ~(last | first)
        if np.any(inside) and self._t.size > 1:
            ti = t[inside]
            k = np.clip(np.searchsorted(self._t, ti, side="right") - 1, 0, self._t.size - 2)
            t0, t1 = self._t[k], self._t[k + 1]
            h = t1 - t0
            s = (ti - t0) / h
            p0, v0, a0 = self._x[k, 0], self._x[k, 1] * h, self._x[k, 2] * h * h
            p1, v1, a1 = self._x[k + 1, 0], self._x[k + 1, 1] * h, self._x[k + 1, 2] * h * h
            # quintic Hermite basis on s ∈ [0, 1]
            c0, c1, c2 = p0, v0, 0.5 * a0
            c3 = 10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
            c4 = -15 * (p1 - p0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
            c5 = 6 * (p1 - p0) - 3 * (v0 + v1) - 0.5 * (a0 - a1)
            x = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
            dx = c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))
            ddx = 2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))
            out[0, inside], out[1, inside], out[2, inside] = x, dx / h, ddx / (h * h)
        return out[0], out[1], out[2]

    def __call__(self, t: float) -> tuple[float, float, float]:
        x, dx, ddx = self.evaluate(np.array([t]))
        return float(x[0]), float(dx[0]), float(ddx[0])
