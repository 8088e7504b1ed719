"""Excitation commands received as time-stamped trajectory points, interpolated exactly.

The excitation node sends the cam pitch θ(t) and the table displacement v_b(t) ahead of time as
points (t, x, ẋ, ẍ). Between two points the command is the quintic Hermite polynomial that
matches value, first and second derivative at both ends, so polynomial waveforms up to degree 5
are reproduced exactly and sines to O(h⁶); the commanded acceleration (a force on the blade) is
continuous. DDS jitter only changes when points arrive, never the waveform.

A segment (one :meth:`CommandBuffer.add`) replaces the stored points within its own time span
[first, last] and nothing else, so segments that agree where they overlap give the same
command in whatever order they arrive. Between segments whose spans touch or overlap the
command is interpolated; across a gap (a time covered by no segment) it holds the last value
with zero rate and takes the next segment's first value at its first time (it is not
interpolated over the gap). Before the first point the command is zero; after the last one it
holds that value with zero rate (the cam stops where it is).

A time exactly on a point gets that point's values, whichever segments have arrived since; a
time between two points depends only on those two points. So the command at a time depends on
the segments covering it, not on when they arrived (what makes a run with commands sent ahead
of time reproducible bit for bit).

This module is pure (no rclpy); the simulator node feeds it from ``trajectory_msgs`` messages.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import SimulationError

__all__ = ["CommandBuffer", "GatedSignal"]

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
        self._gap_before = np.zeros(0, dtype=bool)   # the interval ending at point i is a gap
        self._spans = np.zeros((0, 2))                # merged [first, last] of the segments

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
        """Insert a segment of points; it replaces the stored points within its time span.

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
        keep = (self._t < t[0]) | (self._t > t[-1])
        times = np.concatenate([self._t[keep], t])
        order = np.argsort(times, kind="stable")
        self._t = times[order]
        self._x = np.vstack([self._x[keep], np.column_stack([x, v, a])])[order]
        self._spans = _merge_span(self._spans, t[0], t[-1])
        self._update_gaps()

    def _update_gaps(self) -> None:
        """Mark each interval between consecutive points that no merged span covers."""
        gaps = np.zeros(self._t.size, dtype=bool)
        if self._t.size > 1:
            left, right = self._t[:-1], self._t[1:]
            i = np.searchsorted(self._spans[:, 0], left, side="right") - 1
            covered = (i >= 0) & (self._spans[np.maximum(i, 0), 1] >= right)
            gaps[1:] = ~covered
        self._gap_before = gaps

    def prune(self, before: float) -> None:
        """Forget points no longer needed for times ≥ ``before`` (keeps one point before it)."""
        if self._t.size < 3:
            return
        i = int(np.searchsorted(self._t, before, side="left")) - 1
        if i > 0:
            self._t, self._x, self._gap_before = self._t[i:], self._x[i:], self._gap_before[i:]
            self._spans = self._spans[self._spans[:, 1] >= self._t[0]]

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
            k = np.clip(np.searchsorted(self._t, ti, side="left") - 1, 0, self._t.size - 2)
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
            dx, ddx = dx / h, ddx / (h * h)
            gap = self._gap_before[k + 1]                # across a gap: hold the last value
            if np.any(gap):
                x, dx, ddx = np.where(gap, p0, x), np.where(gap, 0.0, dx), np.where(gap, 0.0, ddx)
            knot = ti == t1                              # on a point: its values, exactly
            if np.any(knot):
                end = self._x[k + 1]
                x, dx, ddx = (np.where(knot, end[:, 0], x), np.where(knot, end[:, 1], dx),
                              np.where(knot, end[:, 2], ddx))
            out[0, inside], out[1, inside], out[2, inside] = x, dx, ddx
        return out[0], out[1], out[2]

    def __call__(self, t: float) -> tuple[float, float, float]:
        x, dx, ddx = self.evaluate(np.array([t]))
        return float(x[0]), float(dx[0]), float(ddx[0])


def _merge_span(spans: FloatArray, first: float, last: float) -> FloatArray:
    """Sorted, disjoint spans with [first, last] added (spans that touch are merged)."""
    touching = (spans[:, 1] >= first) & (spans[:, 0] <= last)
    lo = min(first, float(spans[touching, 0].min())) if np.any(touching) else first
    hi = max(last, float(spans[touching, 1].max())) if np.any(touching) else last
    merged = np.vstack([spans[~touching], [[lo, hi]]])
    return merged[np.argsort(merged[:, 0], kind="stable")]


class GatedSignal:
    """A command signal the safety interlock can hold at zero.

    While closed (from the time given to :meth:`close` until the time given to :meth:`open`)
    the signal is zero with zero rates: the cam and the table stand at neutral and
    the blade, restarted at rest, sees no excitation. Outside that interval it is the wrapped
    signal. Only the most recent interval matters: the rig evaluates times from its current
    sample onward.
    """

    def __init__(self, signal: CommandBuffer) -> None:
        self.signal = signal
        self._closed_from = math.inf
        self._open_from = math.inf

    @property
    def closed(self) -> bool:
        """True while the gate holds the signal at zero (no release time yet)."""
        return math.isfinite(self._closed_from) and not math.isfinite(self._open_from)

    def close(self, time: float) -> None:
        """Hold at zero from ``time`` [s] on."""
        self._closed_from, self._open_from = time, math.inf

    def open(self, time: float) -> None:
        """Follow the signal again from ``time`` [s] on."""
        if math.isfinite(self._closed_from):
            self._open_from = max(time, self._closed_from)

    def evaluate(self, t: ArrayLike) -> Triple:
        """(x, ẋ, ẍ) at the times ``t``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        x, dx, ddx = self.signal.evaluate(t)
        held = (t >= self._closed_from) & (t < self._open_from)
        if np.any(held):
            x, dx, ddx = np.where(held, 0.0, x), np.where(held, 0.0, dx), np.where(held, 0.0, ddx)
        return x, dx, ddx

    def __call__(self, t: float) -> tuple[float, float, float]:
        x, dx, ddx = self.evaluate(np.array([t]))
        return float(x[0]), float(dx[0]), float(ddx[0])
