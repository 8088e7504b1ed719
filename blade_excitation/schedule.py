"""A test programme as a stream of stamped rig commands (pure; no rclpy).

The excitation node sends the rig, ahead of time, everything the programme commands, each item
stamped with the simulated time at which it acts (msg_docs/topics/excitation_command.md):

* at the start s_i of point i: the tunnel setpoint U_i, and θ₀ if the point sets one;
* a pluck at s_i + ``start``;
* the cam and shake-table trajectories as segments of ``segment_ns`` (points every
  ``spacing_ns``): segment j covers [origin + j·S, origin + (j+1)·S], end points included, so
  consecutive segments share a point;
* at the end E: a ``rig_stop`` (or a setpoint of 0 without ``stop_at_end``).

Every item is a pure function of the programme and the origin: what is sent for a time does
not depend on when it is sent, and a segment point shared by two segments has one value (it is
evaluated on its own, never as a member of a longer array). The node publishes the items in
windows [H_prev, H) of stamps and then the horizon H (:meth:`CommandSchedule.horizon_after`),
promising that every command stamped before H has been sent.

Within a point, the cam (or table) follows that point's waveform; in a point without one on
that channel, and after the programme, it is at 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from blade_sim.interface import (AIRSPEED_JOINT, PLUCK_JOINT, SETTING_ANGLE_JOINT, STOP_JOINT,
                                 seconds_to_ns, stamps_to_seconds)
from blade_sim.rig import Command, Segment
from blade_sim.wire import ProgrammeMark

from .programme import ExcitationSpec, TestProgramme

__all__ = ["CommandSchedule", "ScheduledPoint"]


@dataclass(frozen=True)
class ScheduledPoint:
    """One point of a schedule: [start, end) [ns] (end None = open), its excitation, and the
    tunnel setpoint [m/s] and θ₀ [rad] it sets at its start (None = leave as is)."""

    start_ns: int
    end_ns: int | None
    excitation: ExcitationSpec
    airspeed: float | None = None
    setting_angle: float | None = None


class CommandSchedule:
    """The stamped commands of a list of :class:`ScheduledPoint` (see the module docstring).

    Parameters
    ----------
    points : the points, in time order.
    origin_ns : where segment 0 starts [ns].
    spacing_ns, segment_ns : trajectory point spacing and segment length [ns].
    stop_at_end : end the programme with ``rig_stop`` (else with a setpoint of 0).
    channels : trajectory channels to send even where no point uses them (as zeros): a live
        change that turns a waveform off must overwrite what was sent ahead for it.
    """

    def __init__(self, points: Sequence[ScheduledPoint], origin_ns: int, *,
                 spacing_ns: int = 2_000_000, segment_ns: int = 100_000_000,
                 stop_at_end: bool = False, channels: Sequence[str] = ()) -> None:
        if spacing_ns <= 0 or segment_ns < spacing_ns:
            raise ValueError(f"spacing {spacing_ns} ns and segment {segment_ns} ns: need "
                             "0 < spacing <= segment")
        self.points = tuple(points)
        self.origin_ns = int(origin_ns)
        self.spacing_ns = int(spacing_ns)
        self.segment_ns = int(segment_ns)
        self.stop_at_end = stop_at_end
        self.end_ns = self.points[-1].end_ns if self.points else None
        self.channels = sorted({p.excitation.channel for p in self.points
                                if p.excitation.waveform() is not None} | set(channels))
        self._waves = [p.excitation.waveform(p.start_ns * 1e-9) for p in self.points]

    @classmethod
    def from_programme(cls, programme: TestProgramme, origin_ns: int,
                       **kwargs: object) -> CommandSchedule:
        """A programme started at ``origin_ns``."""
        points, t = [], 0.0
        for p in programme.points:
            start = origin_ns + seconds_to_ns(t)
            t += p.dwell
            points.append(ScheduledPoint(start, origin_ns + seconds_to_ns(t), p.excitation,
                                         p.airspeed, p.setting_angle))
        return cls(points, origin_ns, **kwargs)

    # ------------------------------------------------------------------ what to send
    def horizon_after(self, time_ns: int) -> int:
        """The first segment boundary at or after ``time_ns`` (past the end: the end's)."""
        segments = max(0, math.ceil((time_ns - self.origin_ns) / self.segment_ns))
        horizon = self.origin_ns + segments * self.segment_ns
        if self.end_ns is not None:
            last = self.origin_ns + math.ceil((self.end_ns - self.origin_ns) / self.segment_ns
                                              ) * self.segment_ns
            horizon = min(horizon, last + self.segment_ns)
        return horizon

    @property
    def complete_ns(self) -> int | None:
        """The horizon past which nothing more is sent (None for an open schedule)."""
        return None if self.end_ns is None else self.horizon_after(2**62)

    def commands(self, start_ns: int, end_ns: int) -> list[Command]:
        """The stamped commands with stamps in [start_ns, end_ns), in stamp order."""
        out: list[Command] = []
        for p in self.points:
            if p.airspeed is not None:
                out.append(Command(AIRSPEED_JOINT, float(p.airspeed), p.start_ns))
            if p.setting_angle is not None:
                out.append(Command(SETTING_ANGLE_JOINT, float(p.setting_angle), p.start_ns))
            if p.excitation.pluck is not None:
                stamp = p.start_ns + seconds_to_ns(p.excitation.start)
                if p.end_ns is None or stamp < p.end_ns:
                    out.append(Command(PLUCK_JOINT, float(p.excitation.pluck), stamp))
        if self.end_ns is not None:
            out.append(Command(STOP_JOINT, 0.0, self.end_ns) if self.stop_at_end
                       else Command(AIRSPEED_JOINT, 0.0, self.end_ns))
        out = [c for c in out if start_ns <= c.stamp_ns < end_ns]  # type: ignore[operator]
        return sorted(out, key=lambda c: c.stamp_ns)

    def marks(self, start_ns: int, end_ns: int) -> list[ProgrammeMark]:
        """Point starts (and the programme's end) with stamps in [start_ns, end_ns)."""
        out = []
        for i, p in enumerate(self.points):
            speed = "" if p.airspeed is None else f"U = {p.airspeed:g} m/s, "
            out.append(ProgrammeMark(p.start_ns, i, f"point {i + 1}/{len(self.points)}: "
                                                    f"{speed}{p.excitation.type}"))
        if self.end_ns is not None:
            out.append(ProgrammeMark(self.end_ns, len(self.points), "programme finished"))
        return [m for m in out if start_ns <= m.stamp_ns < end_ns]

    def segments(self, start_ns: int, end_ns: int) -> list[Segment]:
        """The trajectory segments whose end lies in (start_ns, end_ns] (the segments a
        horizon of end_ns needs that a horizon of start_ns did not), one per channel used."""
        first = max(0, math.floor((start_ns - self.origin_ns) / self.segment_ns))
        last = math.floor((end_ns - self.origin_ns) / self.segment_ns)   # segment end ≤ end_ns
        out = []
        complete = self.complete_ns
        for j in range(first, last):
            seg_start = self.origin_ns + j * self.segment_ns
            seg_end = seg_start + self.segment_ns
            if seg_end <= start_ns or seg_end > end_ns:
                continue
            if complete is not None and seg_start >= complete:
                break
            times = np.arange(seg_start, seg_end + 1, self.spacing_ns, dtype=np.int64)
            if times[-1] != seg_end:
                times = np.append(times, seg_end)
            for channel in self.channels:
                out.append(Segment(channel, times, *self._evaluate(channel, times)))
        return out

    def _evaluate(self, channel: str, times: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, ẋ, ẍ) of ``channel`` at ``times`` [ns]; the two end points are evaluated on
        their own (each is shared with the neighbouring segment)."""
        x, dx, ddx = np.zeros(times.size), np.zeros(times.size), np.zeros(times.size)
        seconds = stamps_to_seconds(times)
        groups = [slice(0, 1), slice(1, times.size - 1), slice(times.size - 1, times.size)]
        for group in groups:
            t_ns, t = times[group], seconds[group]
            for i, p in enumerate(self.points):
                wave = self._waves[i]
                if wave is None or p.excitation.channel != channel:
                    continue
                inside = (t_ns >= p.start_ns) & ((t_ns < p.end_ns) if p.end_ns is not None
                                                 else True)
                if not np.any(inside):
                    continue
                a, b, c = wave.evaluate(t[inside])
                index = np.flatnonzero(inside) + (group.start or 0)
                x[index], dx[index], ddx[index] = a, b, c
        return x, dx, ddx
