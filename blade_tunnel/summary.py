"""The run summary of a campaign, typed: what :func:`blade_tunnel.report.build_report` finds,
what ``blade-tunnel run`` prints and what ``summary.json`` holds (:meth:`RunSummary.as_json`,
the only place the summary becomes plain JSON; schema: msg_docs/campaign_file.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["LiveVsOffline", "PointRow", "RunStats", "RunSummary"]


@dataclass
class RunStats:
    """How the run went: from the campaign runner (mode, times, pace, how it ended) and from the
    bag (what was recorded)."""

    mode: str
    wall_time: float
    simulated_time: float
    real_time_factor: float | None
    sample_rate: float
    samples_published: int | None
    late_commands: int | None
    stopped_early: bool
    stopped_by: str | None
    stop_reason: str | None
    stop_expected: bool
    #: {"signal": "SIGINT", "point": k, "time": t} when a signal stopped the run
    interrupted: dict[str, Any] | None
    #: requested, achieved, worst_lag_s, … (the simulator's ``pace_*``) and held
    pace: dict[str, Any]
    samples_recorded: int = 0
    grid_gaps: int = 0
    duplicates: int = 0
    bag_messages: int = 0
    bag_topics: dict[str, int] = field(default_factory=dict)
    namespace: str = ""                     # the run's ROS namespace ("" = the root)
    #: foreign subscribers seen on the rig's topics (harmless: a ``ros2 topic echo``)
    watchers: list[str] = field(default_factory=list)

    def as_json(self) -> dict[str, Any]:
        return {"mode": self.mode, "wall_time": self.wall_time,
                "simulated_time": self.simulated_time,
                "real_time_factor": self.real_time_factor, "sample_rate": self.sample_rate,
                "samples_published": self.samples_published,
                "late_commands": self.late_commands, "stopped_early": self.stopped_early,
                "stopped_by": self.stopped_by, "stop_reason": self.stop_reason,
                "stop_expected": self.stop_expected, "interrupted": self.interrupted,
                "pace": self.pace, "samples_recorded": self.samples_recorded,
                "grid_gaps": self.grid_gaps, "duplicates": self.duplicates,
                "bag_messages": self.bag_messages, "bag_topics": self.bag_topics,
                "namespace": self.namespace, "watchers": self.watchers}


@dataclass
class PointRow:
    """One programme point of the run: what was asked, its status, and, when it was analysed,
    what the offline analysis found (the point's last analysed record) and the flutter
    prediction after it."""

    point: int
    label: str
    airspeed_m_s: float
    setting_angle_deg: float | None
    excitation: str
    status: str
    motion: str | None
    analysed: bool = False
    dominant_frequency_hz: float | None = None
    #: the identified mode nearest the theory's critical mode, else the least damped
    #: (:meth:`blade_analysis.modal.Mode.as_dict`)
    critical_mode: dict[str, Any] | None = None
    lco_upper: float | None = None
    lco_lower: float | None = None
    classification: str | None = None
    period: int | None = None
    means: dict[str, float] = field(default_factory=dict)
    forced: dict[str, Any] | None = None
    theory_frequency_hz: float | None = None
    theory_damping: float | None = None
    abort_message: str | None = None
    zw_speed_m_s: float | None = None
    zw_confidence: str | None = None
    damping_speed_m_s: float | None = None
    envelope_speed_m_s: float | None = None
    alarm: str = ""
    psd_peaks_hz: dict[str, list[float]] = field(default_factory=dict)
    #: the point's keys on ``/analysis/points``, offline
    analysis_keys: dict[str, str] = field(default_factory=dict)

    def as_json(self) -> dict[str, Any]:
        head = {"point": self.point, "label": self.label, "airspeed_m_s": self.airspeed_m_s,
                "setting_angle_deg": self.setting_angle_deg, "excitation": self.excitation,
                "status": self.status, "motion": self.motion}
        if not self.analysed:
            return head
        return {**head, "dominant_frequency_hz": self.dominant_frequency_hz,
                "critical_mode": self.critical_mode, "lco_upper": self.lco_upper,
                "lco_lower": self.lco_lower, "classification": self.classification,
                "period": self.period, "means": self.means, "forced": self.forced,
                "theory_frequency_hz": self.theory_frequency_hz,
                "theory_damping": self.theory_damping, "abort_message": self.abort_message,
                "zw_speed_m_s": self.zw_speed_m_s, "zw_confidence": self.zw_confidence,
                "damping_speed_m_s": self.damping_speed_m_s,
                "envelope_speed_m_s": self.envelope_speed_m_s, "alarm": self.alarm,
                "psd_peaks_hz": self.psd_peaks_hz, "analysis_keys": self.analysis_keys}


@dataclass
class LiveVsOffline:
    """The live analyzer's results (recorded in the bag) against the offline re-analysis."""

    points_identical: bool
    flutter_identical: bool
    points_live: int
    points_offline: int
    differing_points: list[int]

    @property
    def identical(self) -> bool:
        return self.points_identical and self.flutter_identical

    def as_json(self) -> dict[str, Any]:
        return {"points_identical": self.points_identical,
                "flutter_identical": self.flutter_identical, "points_live": self.points_live,
                "points_offline": self.points_offline, "differing_points": self.differing_points}


@dataclass
class RunSummary:
    """Everything ``summary.json`` holds."""

    campaign: str | None
    description: str
    blade: str | None
    machine: str
    run: RunStats
    points: list[PointRow]
    #: the keys of ``/analysis/flutter`` after the last point (offline)
    flutter_prediction: dict[str, str]
    live_vs_offline: LiveVsOffline
    theory: dict[str, Any]
    paper: dict[str, Any]
    events: list[dict[str, str]]

    @property
    def clean(self) -> bool:
        """Live = offline and no sample missing from the grid."""
        return self.live_vs_offline.identical and self.run.grid_gaps == 0

    def as_json(self) -> dict[str, Any]:
        return {"campaign": self.campaign, "description": self.description,
                "blade": self.blade, "machine": self.machine, "run": self.run.as_json(),
                "points": [p.as_json() for p in self.points],
                "flutter_prediction": self.flutter_prediction,
                "live_vs_offline": self.live_vs_offline.as_json(), "theory": self.theory,
                "paper": self.paper, "events": self.events}
