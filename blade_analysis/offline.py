"""Offline analysis: the analyzer node's stream pipeline (:class:`~blade_analysis.stream.
StreamAnalyzer`, same window, update schedule and point segmentation, driven by the same stamps)
over a recorded bag, so that the offline numbers equal the live ones; and the report's JSON."""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .bag import (BagError, Measurements, Skipped, check_chunks, iter_measurements,
                  read_programme_marks)
from .points import FlutterMonitor, FlutterSummary, PointResult, PointSettings, TestPoint
from .rolling import format_metrics
from .stream import StreamAnalyzer, StreamSettings
from .wire import point_keys, prediction_keys

__all__ = ["OfflineAnalysis", "analyze_bag", "analyze_offline", "write_report"]


@dataclass
class OfflineAnalysis:
    """The stream pipeline's output over a recording, typed: the per-point results and flutter
    summaries as objects; the wire strings of ``/analysis/points`` and ``/analysis/flutter``
    (``points``, ``flutter``: what the live node published, compared key by key) and the
    metrics updates as the node formats them. :meth:`as_report` is the JSON of
    ``blade-tunnel bag analyze``."""

    bag: str
    window_s: float
    update_period_s: float
    received: int
    missing: int
    updates: list[dict[str, Any]]
    points: list[dict[str, str]]
    flutter: list[dict[str, str]]
    results: list[PointResult]
    summaries: list[FlutterSummary]
    monitor: FlutterMonitor
    #: measurement messages skipped as the live analyzer drops them (malformed, NaN)
    skipped: Skipped = field(default_factory=Skipped)

    def as_report(self) -> dict[str, Any]:
        """The JSON report: ``updates`` (one per analyzer update: ``stamp`` and, per channel,
        the keys and string formats of ``/analysis/metrics``), ``points`` (the keys of
        ``/analysis/points``), ``flutter`` (after each point, the keys of
        ``/analysis/flutter``), ``point_results`` (the full per-point results), ``received``,
        ``missing``, ``skipped`` (measurement messages dropped as the live analyzer drops
        them, and the first one's reason)."""
        return {"bag": self.bag, "window_s": self.window_s,
                "update_period_s": self.update_period_s, "received": self.received,
                "missing": self.missing, "updates": self.updates, "points": self.points,
                "flutter": self.flutter, "point_results": [r.as_dict() for r in self.results],
                "skipped": {"count": self.skipped.count, "first": self.skipped.first}}


def analyze_offline(path: str | Path, *, channels: Iterable[str] = ("root_pitch", "tip_twist",
                                                                     "tip_flap", "tip_lag"),
                    window: float = 2.0, update_period: float = 0.5, sample_rate: float = 1000.0,
                    noise_floor: float = 1e-7, growth_threshold: float = 0.2,
                    point_settings: PointSettings | None = None, reference: str | None = None,
                    modal_method: str = "mp", samples: Measurements | None = None,
                    marks: Sequence[tuple[float, int | None]] | None = None,
                    skipped: Skipped | None = None) -> OfflineAnalysis:
    """The analyzer node's pipeline (:class:`~blade_analysis.stream.StreamAnalyzer`) over a
    bag; the same numbers the live node published.

    ``point_settings`` (default: ``channels``, ``reference`` — default ``tip_twist`` if among
    them, else the first — ``modal_method`` and ``noise_floor``) are the per-point settings.
    The samples are streamed from the bag (bounded memory) unless ``samples`` (the bag's
    :func:`~blade_analysis.bag.read_measurements`) and the programme ``marks`` (its
    :func:`~blade_analysis.bag.read_programme_marks`) are given, read already by the caller
    (with what that read ``skipped``). A measurement message the live analyzer drops (a
    malformed block, NaN values) is skipped and counted, as the analyzer counts it.
    """
    skipped = Skipped() if skipped is None else skipped
    # a bag read already (``samples``) passed rosbags' chunk checks; else name a damaged chunk
    damaged = check_chunks(path) if samples is None and Path(path).exists() else []
    if damaged:
        raise BagError(f"{path}: {len(damaged)} damaged chunk(s), not analysed: "
                       + "; ".join(d.describe() for d in damaged[:3])
                       + ". `blade-tunnel bag recover` keeps the sound chunks")
    chans = list(channels)
    if point_settings is None:
        ref = reference or ("tip_twist" if "tip_twist" in chans else chans[0])
        try:
            point_settings = PointSettings(channels=tuple(chans), noise_floor=noise_floor,
                                           reference=ref, modal_method=modal_method)
        except ValueError as exc:
            raise BagError(str(exc)) from exc
    stream = StreamAnalyzer(StreamSettings(
        sample_rate=sample_rate, window=window, update_period=update_period,
        growth_threshold=growth_threshold, points=point_settings, rolling_channels=tuple(chans)))
    points: list[dict[str, str]] = []
    flutter: list[dict[str, str]] = []
    results: list[PointResult] = []
    summaries: list[FlutterSummary] = []

    def analyse(closed: list[TestPoint]) -> None:
        for point in closed:
            result, summary = stream.analyze(point)
            points.append(point_keys(result))
            flutter.append(prediction_keys(summary))
            results.append(result)
            summaries.append(summary)

    for time, index in (read_programme_marks(path) if marks is None else marks):
        stream.mark(time, index)

    def rows() -> Iterator[tuple[float, list[str], list[float]]]:
        if samples is None:
            for stamp, names, row in iter_measurements(path, skipped=skipped):   # streamed
                yield float(stamp), names, row.tolist()
        else:
            names = samples.channels
            for stamp, row in zip(samples.stamps.tolist(), samples.values.tolist()):
                yield stamp, names, row

    updates = []
    seen_names: list[str] | None = None
    for stamp, names, row in rows():
        if names is not seen_names:
            missing = [c for c in chans if c not in names]
            if missing:
                raise BagError(f"{path}: channels {missing} are not in the measurements")
            seen_names = names
        step = stream.add(stamp, names, row)
        if step.update is not None:
            updates.append({"stamp": step.update.stamp,
                            "channels": {m.channel: format_metrics(m, stream.rolling)
                                         for m in step.update.metrics}})
        analyse(step.points)
    analyse(stream.close())
    return OfflineAnalysis(str(path), window, update_period, stream.rolling.received,
                           stream.rolling.gaps, updates, points, flutter, results, summaries,
                           stream.monitor, skipped)


def analyze_bag(path: str | Path, **settings: Any) -> dict[str, Any]:
    """:func:`analyze_offline` (same settings) as the JSON report of ``blade-tunnel bag
    analyze`` (:meth:`OfflineAnalysis.as_report`)."""
    return analyze_offline(path, **settings).as_report()


def write_report(report: dict[str, Any], path: str | Path) -> Path:
    """Write an offline-analysis report as JSON."""
    p = Path(path)
    p.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    return p
