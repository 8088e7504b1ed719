"""The analyzer's stream pipeline as one pure object (no rclpy): :class:`StreamAnalyzer`.

The live ``analyzer`` node, ``blade-tunnel bag analyze`` (:func:`blade_analysis.bag.
analyze_bag`) and the campaign report all run this object, so that the same samples give the
same numbers live and offline by construction, not by keeping copies in step:

* :meth:`StreamAnalyzer.add` — one sample (stamp [s], channel names, values): the rolling
  window (:class:`~blade_analysis.rolling.RollingAnalyzer`) and, when an update is due (a stamp
  on the ``update_period`` grid, window full), a :class:`MetricsUpdate`; the point segmenter
  (:class:`~blade_analysis.points.PointSegmenter`) and the test points it closes;
* :meth:`StreamAnalyzer.mark` — a programme point starts (closes the point before it);
* :meth:`StreamAnalyzer.close` — end of the stream (the point in progress);
* :meth:`StreamAnalyzer.analyze` — a closed point's :class:`~blade_analysis.points.PointResult`
  and the :class:`~blade_analysis.points.FlutterSummary` over every point so far (the node runs
  :func:`~blade_analysis.points.analyze_and_predict`, the same function, in a worker process
  and hands the result back with :meth:`StreamAnalyzer.record`).

Results are typed (dataclasses); the key/value strings of the ROS topics are made from them at
the edge (:func:`~blade_analysis.wire.point_keys`, :func:`~blade_analysis.wire.
prediction_keys`, :func:`~blade_analysis.rolling.format_metrics`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .points import (FlutterMonitor, FlutterSummary, PointResult, PointSegmenter, PointSettings,
                     TestPoint, analyze_and_predict)
from .rolling import ChannelMetrics, RollingAnalyzer

__all__ = ["StreamSettings", "MetricsUpdate", "StreamStep", "StreamAnalyzer", "analyze_stream"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class StreamSettings:
    """The rolling tier's settings (msg_docs/nodes/analyzer.md) and the per-point ones."""

    sample_rate: float = 1000.0
    window: float = 2.0                   # s
    update_period: float = 0.5            # s
    growth_threshold: float = 0.2
    point_analysis: bool = True
    rolling_analysis: bool = True
    points: PointSettings = field(default_factory=PointSettings)
    rolling_channels: tuple[str, ...] | None = None   # default: the points' channels

    def __post_init__(self) -> None:
        for name in ("sample_rate", "window", "update_period"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r} must be finite and > 0")

    @property
    def channels(self) -> tuple[str, ...]:
        """The channels of the rolling tier."""
        return self.points.channels if self.rolling_channels is None else self.rolling_channels


@dataclass(frozen=True)
class MetricsUpdate:
    """One rolling update: per-channel metrics and the Welch PSDs of the window."""

    stamp: float
    metrics: list[ChannelMetrics]
    frequency: FloatArray
    psds: dict[str, FloatArray]
    received: int
    missing: int


@dataclass
class StreamStep:
    """What one input produced: at most one metrics update and the points it closed."""

    update: MetricsUpdate | None = None
    points: list[TestPoint] = field(default_factory=list)


class StreamAnalyzer:
    """The analyzer's pipeline over one stream (see the module docstring)."""

    def __init__(self, settings: StreamSettings = StreamSettings()) -> None:
        self.settings = settings
        s = settings
        channels = list(s.channels)
        self.rolling = RollingAnalyzer(channels, s.sample_rate, s.window,
                                       noise_floor={c: s.points.noise_floor for c in channels},
                                       growth_threshold=s.growth_threshold)
        self.segmenter = PointSegmenter(s.points.channels, s.sample_rate, s.points)
        self.monitor = FlutterMonitor(s.points)
        self.summary: FlutterSummary | None = None

    @property
    def results(self) -> list[PointResult]:
        return self.monitor.results

    def add(self, stamp: float, names: Sequence[str], values: Sequence[float]) -> StreamStep:
        """One sample (``names`` and ``values`` of every measured channel)."""
        step = StreamStep()
        row = dict(zip(names, values))
        if self.settings.rolling_analysis:
            self.rolling.add(stamp, {c: row[c] for c in self.rolling.channels if c in row})
        if self.settings.rolling_analysis and self.rolling.full \
                and self.rolling.update_due(stamp, self.settings.update_period):
            metrics, freq, psds = self.rolling.compute()
            step.update = MetricsUpdate(stamp, metrics, freq, psds, self.rolling.received,
                                        self.rolling.gaps)
        if self.settings.point_analysis:
            step.points = self.segmenter.add(stamp, row)
        return step

    def mark(self, time: float, index: int | None = None) -> list[TestPoint]:
        """A programme point starts at ``time`` [s]: the points this closes."""
        return self.segmenter.mark(time, index) if self.settings.point_analysis else []

    def close(self) -> list[TestPoint]:
        """End of the stream: the point in progress, if it qualifies."""
        return self.segmenter.close() if self.settings.point_analysis else []

    def analyze(self, point: TestPoint) -> tuple[PointResult, FlutterSummary]:
        """Analyse a closed point here (offline) and record it."""
        result, summary = analyze_and_predict(point, self.settings.points, self.results)
        self.record(result, summary)
        return result, summary

    def record(self, result: PointResult, summary: FlutterSummary) -> None:
        """A point analysed elsewhere (the node's worker) joins the tracks."""
        self.monitor.add(result)
        self.summary = summary


def analyze_stream(times: FloatArray, data: Mapping[str, FloatArray], sample_rate: float,
                   settings: PointSettings = PointSettings(),
                   marks: Sequence[tuple[float, int | None]] = ()) -> FlutterMonitor:
    """Offline: a whole recorded stream (with programme ``marks`` (time, index) if known)
    through :class:`StreamAnalyzer`; returns its flutter monitor."""
    stream = StreamAnalyzer(StreamSettings(sample_rate=sample_rate, points=settings,
                                           rolling_analysis=False))
    names = list(data)
    columns = np.column_stack([np.asarray(data[c], dtype=float) for c in names])
    for time, index in marks:
        stream.mark(time, index)
    for stamp, row in zip(times, columns.tolist()):
        for point in stream.add(float(stamp), names, row).points:
            stream.analyze(point)
    for point in stream.close():
        stream.analyze(point)
    return stream.monitor
