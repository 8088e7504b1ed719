"""The wire formats of the analyzer's results, each encoder beside its decoder (round trips:
tests/unit/blade_analysis/test_results_wire.py):

* ``/analysis/points`` (``diagnostic_msgs/DiagnosticArray``, msg_docs/topics/
  analysis_points.md): :func:`point_keys` and :func:`point_message` ↔
  :func:`decode_point_status`;
* ``/analysis/flutter`` (analysis_flutter.md): :func:`prediction_keys` and
  :func:`flutter_message` ↔ :func:`decode_flutter_status`.

Written by the analyzer node and the offline analysis (the keys, compared string for string:
live = offline), read by the campaign runner and the run report. The keys are strings with a
fixed number of significant digits, so a decoded number is the result rounded to them.
Decoders take any message with the standard fields (rclpy live, rosbags from a bag); encoders
build the rclpy message types (message definitions, imported where used; not rclpy).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from blade_sim.interface import FRAME_ID, seconds_to_ns

from .points import FlutterSummary, PointResult

__all__ = ["FlutterReport", "PointReport", "decode_flutter_status", "decode_point_status",
           "flutter_message", "point_keys", "point_message", "prediction_keys"]

#: The short names of the prediction methods in the ``/analysis/flutter`` keys.
METHOD_SLUGS = {"damping extrapolation": "damping", "Zimmerman-Weissenburger": "zw",
                "envelope function": "envelope"}


def _g(value: float | None, digits: int = 9) -> str:
    return "" if value is None else f"{value:.{digits}g}"


def point_keys(result: PointResult) -> dict[str, str]:
    """The key/value strings of a point's status on ``/analysis/points`` (live and offline).

    Keys: msg_docs/topics/analysis_points.md. Modes are listed as ``mode<i>_*`` (i = 1, 2, …
    by frequency); LCO bounds per channel as ``lco_upper.<channel>`` / ``lco_lower.<channel>``.
    """
    keys = {"index": str(result.index), "airspeed_m_s": _g(result.airspeed),
            "start_s": _g(result.start), "duration_s": _g(result.duration),
            "motion": result.motion, "state": result.growth.state,
            "growth_rate_per_s": _g(result.growth.rate, 6),
            "dominant_frequency_hz": _g(result.dominant_frequency, 6),
            "spectral_flatness": _g(result.flatness, 4), "modes": str(len(result.modes)),
            "programme_point": "" if result.programme_point is None
            else str(result.programme_point)}
    if result.missing_samples:
        keys["missing_samples"] = str(result.missing_samples)
    for c, v in result.means.items():
        keys[f"mean.{c}"] = _g(v)
    for i, m in enumerate(result.modes, 1):
        keys[f"mode{i}_frequency_hz"] = _g(m.frequency, 6)
        keys[f"mode{i}_frequency_std_hz"] = _g(m.frequency_std, 3)
        keys[f"mode{i}_damping_ratio"] = _g(m.damping_ratio, 5)
        keys[f"mode{i}_damping_std"] = _g(m.damping_std, 3)
    if result.envelope_margin is not None:
        keys["envelope_margin_per_s"] = _g(result.envelope_margin, 6)
    if result.lco is not None:
        keys["lco_frequency_hz"] = _g(result.lco.frequency, 6)
        for c, b in result.lco.bounds.items():
            keys[f"lco_upper.{c}"] = _g(b.upper)
            keys[f"lco_lower.{c}"] = _g(b.lower)
            keys[f"lco_amplitude_cv.{c}"] = _g(b.amplitude_cv, 3)
        for c, ph in result.lco.phase_deg.items():
            if c != result.lco.reference:
                keys[f"phase_deg.{c}"] = _g(ph, 4)
    if result.classification is not None:
        keys["classification"] = result.classification.description
        if result.classification.k_statistic is not None:
            keys["zero_one_k"] = _g(result.classification.k_statistic, 3)
    if result.forced is not None:
        keys["forced_frequency_hz"] = _g(result.forced.frequency, 6)
        keys["forced_gain"] = _g(result.forced.gain, 6)
        keys["forced_phase_deg"] = _g(result.forced.phase_deg, 4)
    return keys


def prediction_keys(summary: FlutterSummary) -> dict[str, str]:
    """The key/value strings of ``/analysis/flutter`` for a :class:`FlutterSummary` (live and
    offline)."""
    keys = {"points": str(summary.points),
            "current_airspeed_m_s": _g(summary.current_airspeed),
            "critical_track": "" if summary.critical_track is None
            else str(summary.critical_track),
            "alarm": "; ".join(summary.alarm)}
    for p in summary.predictions:
        s = METHOD_SLUGS[p.method]
        keys[f"{s}.speed_m_s"] = _g(p.speed, 6)
        keys[f"{s}.speed_std_m_s"] = _g(p.speed_std, 3)
        keys[f"{s}.confidence"] = p.confidence
        keys[f"{s}.message"] = p.message
    return keys


def _array(stamp_s: float, status: Any) -> Any:
    from diagnostic_msgs.msg import DiagnosticArray

    array = DiagnosticArray()
    array.header.stamp.sec, array.header.stamp.nanosec = divmod(seconds_to_ns(stamp_s),
                                                                1_000_000_000)
    array.header.frame_id = FRAME_ID
    array.status.append(status)
    return array


def point_message(result: PointResult, stamp_s: float) -> Any:
    """A point's result on ``/analysis/points``, stamped at the sample that closed it (WARN
    when the motion grows)."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    status = DiagnosticStatus(level=DiagnosticStatus.WARN if result.motion == "growing"
                              else DiagnosticStatus.OK,
                              name=f"blade_analysis: point {result.index}",
                              hardware_id="analyzer",
                              message=f"U = {result.airspeed:g} m/s: {result.motion}")
    status.values = [KeyValue(key=k, value=v) for k, v in point_keys(result).items()]
    return _array(stamp_s, status)


def flutter_message(summary: FlutterSummary, stamp_s: float) -> Any:
    """The flutter summary after a point on ``/analysis/flutter`` (ERROR with the alarm)."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    keys = prediction_keys(summary)
    status = DiagnosticStatus(level=DiagnosticStatus.ERROR if summary.alarm
                              else DiagnosticStatus.OK,
                              name="blade_analysis: flutter prediction", hardware_id="analyzer",
                              message=("ALARM: " + keys["alarm"]) if summary.alarm else
                              f"{summary.points} modal points")
    status.values = [KeyValue(key=k, value=v) for k, v in keys.items()]
    return _array(stamp_s, status)


def _number(keys: dict[str, str], key: str) -> float | None:
    text = keys.get(key, "")
    try:
        return float(text) if text else None
    except ValueError:
        return None


@dataclass(frozen=True)
class PointReport:
    """What a reader of ``/analysis/points`` gets back: the point, its motion, its modes
    (frequency [Hz], damping ratio), the LCO frequency, the samples its record misses; and
    every key, as sent."""

    index: int
    airspeed: float | None
    motion: str
    modes: tuple[tuple[float, float], ...]
    lco_frequency: float | None
    missing_samples: int
    keys: dict[str, str] = field(compare=False)


def decode_point_status(status: Any) -> PointReport:
    """One ``DiagnosticStatus`` of ``/analysis/points``.

    Raises
    ------
    ValueError
        No ``index``, or a ``modes`` count whose modes are not all there as numbers.
    """
    keys = {kv.key: kv.value for kv in status.values}
    try:
        index = int(keys["index"])
        count = int(keys.get("modes", "0") or 0)
        modes = tuple((float(keys[f"mode{i}_frequency_hz"]), float(keys[f"mode{i}_damping_ratio"]))
                      for i in range(1, count + 1))
        missing = int(keys.get("missing_samples", "0") or 0)
    except KeyError as exc:
        raise ValueError(f"no {exc.args[0]!r} key") from None
    return PointReport(index, _number(keys, "airspeed_m_s"), keys.get("motion", ""), modes,
                       _number(keys, "lco_frequency_hz"), missing, keys)


@dataclass(frozen=True)
class FlutterReport:
    """What a reader of ``/analysis/flutter`` gets back: per method the predicted flutter speed
    [m/s] (None: no prediction) and its confidence, the alarm; and every key, as sent."""

    points: int
    speeds: dict[str, float | None]
    confidences: dict[str, str]
    alarm: str
    keys: dict[str, str] = field(compare=False)

    @property
    def zimmerman_weissenburger(self) -> float | None:
        return self.speeds.get("zw")


def decode_flutter_status(status: Any) -> FlutterReport:
    """One ``DiagnosticStatus`` of ``/analysis/flutter`` (ValueError without ``points``)."""
    keys = {kv.key: kv.value for kv in status.values}
    try:
        points = int(keys["points"])
    except KeyError:
        raise ValueError("no 'points' key") from None
    slugs = [s for s in METHOD_SLUGS.values() if f"{s}.speed_m_s" in keys]
    return FlutterReport(points, {s: _number(keys, f"{s}.speed_m_s") for s in slugs},
                         {s: keys.get(f"{s}.confidence", "") for s in slugs},
                         keys.get("alarm", ""), keys)
