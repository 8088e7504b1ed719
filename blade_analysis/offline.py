"""Offline analysis: the analyzer node's stream pipeline (:class:`~blade_analysis.stream.
StreamAnalyzer`, same window, update schedule and point segmentation, driven by the same stamps)
over a recorded bag, so that the offline numbers equal the live ones; and the report's JSON."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .bag import BagError, check_chunks, iter_measurements, read_programme_marks
from .points import PointSettings, TestPoint, point_keys, prediction_keys
from .rolling import format_metrics
from .stream import StreamAnalyzer, StreamSettings

__all__ = ["analyze_bag", "write_report"]


def analyze_bag(path: str | Path, *, channels: Iterable[str] = ("root_pitch", "tip_twist",
                                                                 "tip_flap", "tip_lag"),
                window: float = 2.0, update_period: float = 0.5, sample_rate: float = 1000.0,
                noise_floor: float = 1e-7, growth_threshold: float = 0.2,
                point_settings: PointSettings | None = None, reference: str | None = None,
                modal_method: str = "mp", keep_monitor: bool = False) -> dict[str, Any]:
    """The analyzer node's pipeline (:class:`~blade_analysis.stream.StreamAnalyzer`) over a
    bag; the same numbers the live node published.

    ``point_settings`` (default: ``channels``, ``reference`` — default ``tip_twist`` if among
    them, else the first — ``modal_method`` and ``noise_floor``) are the per-point settings.
    Returns a report: ``updates`` (one per analyzer update: ``stamp`` and, per channel, the
    same keys and string formats as ``/analysis/metrics``), ``points`` (per airspeed plateau,
    the keys of ``/analysis/points``), ``flutter`` (after each point, the keys of
    ``/analysis/flutter``), ``point_results`` (the full per-point results, JSON-ready), plus
    ``received`` and ``missing``. With ``keep_monitor``, also the typed objects: ``monitor``
    (the :class:`~blade_analysis.points.FlutterMonitor`) and ``summaries`` (a
    :class:`~blade_analysis.points.FlutterSummary` after each point).
    """
    damaged = check_chunks(path) if Path(path).exists() else []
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
    points, flutter, results, summaries = [], [], [], []

    def analyse(closed: list[TestPoint]) -> None:
        for point in closed:
            result, summary = stream.analyze(point)
            points.append(point_keys(result))
            flutter.append(prediction_keys(summary))
            results.append(result.as_dict())
            summaries.append(summary)

    for time, index in read_programme_marks(path):
        stream.mark(time, index)

    updates = []
    seen_names: list[str] | None = None
    for stamp, names, row in iter_measurements(path):      # streamed: bounded memory
        if names is not seen_names:
            missing = [c for c in chans if c not in names]
            if missing:
                raise BagError(f"{path}: channels {missing} are not in the measurements")
            seen_names = names
        step = stream.add(float(stamp), names, row.tolist())
        if step.update is not None:
            updates.append({"stamp": step.update.stamp,
                            "channels": {m.channel: format_metrics(m, stream.rolling)
                                         for m in step.update.metrics}})
        analyse(step.points)
    analyse(stream.close())
    report = {"bag": str(path), "window_s": window, "update_period_s": update_period,
              "received": stream.rolling.received, "missing": stream.rolling.gaps,
              "updates": updates, "points": points, "flutter": flutter,
              "point_results": results}
    if keep_monitor:
        report["monitor"] = stream.monitor
        report["summaries"] = summaries
    return report


def write_report(report: dict[str, Any], path: str | Path) -> Path:
    """Write an offline-analysis report as JSON."""
    p = Path(path)
    p.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    return p
