"""Campaign files: one emulated tunnel entry (pure; no rclpy). Format: msg_docs/campaign_file.md.

A campaign names the rig configuration (blade file, θ₀, root condition, freeplay, aerodynamic
model), the test points (airspeed, dwell, excitation, optionally θ₀ per point), the safety
limits, the sample rate and the pace (fast or real time), the analysis settings and, for the
report, the paper's values to set beside ours. :func:`load_campaign` validates all of it before
anything starts; every error names the file, the line and the field::

    campaigns/bad.yaml:14: points[2].airspeed: must be ≥ 0, got -3

Units are SI, except where the key says otherwise: ``*_deg`` keys are degrees and ``*_mm`` keys
millimetres (converted here, at the edge, to rad and m).
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from blade_sim.errors import BladeSimError
from blade_tunnel.errors import BladeTunnelError
from blade_sim.params import load_blade
from blade_sim.textfiles import InputFileError, load_yaml, read_text_file
from blade_sim.tunnel import MAX_AIRSPEED

from blade_excitation.programme import ProgrammeError, TestProgramme, parse_programme

__all__ = ["Campaign", "CampaignError", "SafetyLimits", "find_campaign", "load_campaign",
           "parse_campaign", "shipped_campaigns"]

TOP_LEVEL = {"campaign", "description", "blade", "setting_angle_deg", "root", "aerodynamics",
             "sample_rate", "mode", "rate_factor", "stream", "tunnel", "sensors", "safety",
             "analysis", "points", "paper", "theory"}
ROOT_KEYS = {"condition", "freeplay_half_width_deg"}
AERO_KEYS = {"stall", "geometric_nonlinearity", "modes", "strips"}
SAFETY_KEYS = {"twist_limit_deg", "tip_deflection_limit_mm", "on_abort", "abort_expected"}
ANALYSIS_KEYS = {"reference_channel", "channels", "modal_method", "min_dwell",
                 "airspeed_tolerance", "max_frequency", "lco_window", "flutter_margin",
                 "min_damping"}
#: Characters of a campaign's name (it names the run folder and the report).
MAX_NAME_CHARS = 200
POINT_KEYS = {"airspeed", "airspeeds", "dwell", "excitation", "setting_angle_deg", "label"}
THEORY = ("none", "flutter", "statics")


#: Samples per measurement block in fast mode (0.1 s at 1 kHz; benchmarks/bench_nodes.py).
FAST_BLOCK_SAMPLES = 100


class CampaignError(BladeTunnelError):
    """A malformed campaign file; the message names the file, line and field."""


class CampaignInterrupted(BaseException):
    """SIGINT or SIGTERM arrived during ``blade-tunnel run`` (a BaseException, like
    KeyboardInterrupt: it passes through the harness, which logs and skips what a callback
    raises). The runner then stops the rig in order and writes the report."""

    def __init__(self, signum: int) -> None:
        import signal

        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@dataclass(frozen=True)
class SafetyLimits:
    """The interlock (simulator ``limit_*``): |twist| [rad], |tip deflection| [m], what a
    trip does to the rest of the campaign ("continue" with the next point, or "stop"), and
    whether a stop by the interlock is this campaign's expected end (a flutter search that
    steps up until the blade diverges): then the run still exits 0."""

    twist: float = math.radians(40.0)
    tip_deflection: float = 0.25
    on_abort: str = "continue"
    abort_expected: bool = False


@dataclass(frozen=True)
class Campaign:
    """A validated campaign (SI, radians)."""

    name: str
    path: Path
    blade: str
    description: str = ""
    setting_angle: float = 0.0
    root_condition: str = ""
    freeplay_half_width: float | None = None
    stall: bool = True
    geometric_nonlinearity: bool = True
    modes: int = 0
    strips: int = 0
    sample_rate: float = 1000.0
    mode: str = "fast"
    rate_factor: float = 5.0
    stream: str = "blocks"            # measurements as blocks (fast, lossless) or per sample
    ramp_rate: float = 10.0
    initial_airspeed: float = 0.0     # the tunnel runs at this speed when the blade starts at rest
    noise: dict[str, float] = field(default_factory=dict)
    turbulence: dict[str, Any] = field(default_factory=dict)  # intensity, length_scale, seed
    safety: SafetyLimits = field(default_factory=SafetyLimits)
    analysis: dict[str, Any] = field(default_factory=dict)
    programme: TestProgramme = field(default_factory=lambda: TestProgramme(()))
    labels: tuple[str, ...] = ()
    paper: dict[str, Any] = field(default_factory=dict)
    theory: str = "none"

    @property
    def setting_angles(self) -> tuple[float | None, ...]:
        """θ₀ [rad] set at each point's start (None: the campaign's ``setting_angle_deg``)."""
        return tuple(p.setting_angle for p in self.programme.points)

    @property
    def pace(self) -> float:
        """The simulator's ``rate_factor``: 1 in real time, the campaign's in fast mode."""
        return 1.0 if self.mode == "real_time" else self.rate_factor

    @property
    def slug(self) -> str:
        return re.sub(r"[^a-z0-9]+", "_", self.name.lower()).strip("_") or "campaign"

    def programme_dict(self) -> dict[str, Any]:
        """The test programme in the excitation node's file format (SI)."""
        points = []
        for p in self.programme.points:
            e = p.excitation
            spec: dict[str, Any] = {"type": e.type}
            for key in ("channel", "amplitude", "frequency", "f_start", "f_stop", "duration",
                        "cycles", "step_duration", "start", "ramp"):
                value = getattr(e, key)
                if value not in (0.0, "cam_pitch") or key in ("amplitude",):
                    spec[key] = value
            if e.frequencies:
                spec["frequencies"] = list(e.frequencies)
            if math.isfinite(e.stop):
                spec["stop"] = e.stop
            point = {"airspeed": p.airspeed, "dwell": p.dwell, "excitation": spec}
            if p.setting_angle is not None:
                point["setting_angle"] = p.setting_angle
            points.append(point)
        return {"points": points}

    def simulator_parameters(self) -> dict[str, Any]:
        """ROS parameters of the simulator for this campaign."""
        params: dict[str, Any] = {
            "blade_file": self.blade, "setting_angle": self.setting_angle,
            "stall": self.stall, "geometric_nonlinearity": self.geometric_nonlinearity,
            "sample_rate": self.sample_rate, "rate_factor": self.pace,
            "airspeed": self.initial_airspeed,
            "airspeed_ramp_rate": self.ramp_rate, "limit_twist": self.safety.twist,
            "limit_tip_deflection": self.safety.tip_deflection, "modes": self.modes,
            "strips": self.strips, "root_condition": self.root_condition,
            "publish_samples": self.stream == "samples", "publish_blocks": True,
            "on_trip": self.safety.on_abort,
            # real time: short ticks and blocks for latency (p99 6 ms); fast: long ones for
            # throughput. A block size that depends on the mode only, never on the pace.
            "tick_rate": 200.0 if self.mode == "real_time" else 50.0,
            "block_samples": 5 if self.mode == "real_time" else FAST_BLOCK_SAMPLES}
        if self.freeplay_half_width is not None:
            params["freeplay_half_width"] = self.freeplay_half_width
        params.update({f"noise_{k}": v for k, v in self.noise.items()})
        params.update({f"turbulence_{k}": v for k, v in self.turbulence.items()})
        return params

    def analyzer_parameters(self) -> dict[str, Any]:
        """ROS parameters of the analyzer for this campaign."""
        params: dict[str, Any] = {"sample_rate": self.sample_rate, "input": self.stream,
                                  "follow_programme": True}
        params.update(self.analysis)
        return params


def _parse_path(where: str) -> tuple:
    """'points[2].excitation.frequency' → ('points', 2, 'excitation', 'frequency')."""
    out: list[Any] = []
    for part in re.findall(r"[^.\[\]]+|\[\d+\]", where):
        out.append(int(part[1:-1]) if part.startswith("[") else part)
    return tuple(out)


class _Context:
    """Builds error messages with the file and the line of the offending field."""

    def __init__(self, path: Path, lines: Mapping[tuple, int], point_rows: Sequence[int]):
        self.path, self.lines, self.point_rows = path, lines, point_rows

    def error(self, where: str, problem: str) -> CampaignError:
        key = _parse_path(where)
        # programme paths index the expanded points; map back to the file's rows
        if len(key) >= 2 and key[0] == "points" and isinstance(key[1], int) \
                and key[1] < len(self.point_rows):
            row = self.point_rows[key[1]]
            where = re.sub(r"^points\[\d+\]", f"points[{row}]", where)
            key = ("points", row) + key[2:]
        line = None
        while key and line is None:
            line = self.lines.get(key)
            key = key[:-1]
        prefix = f"{self.path}:{line}" if line else f"{self.path}"
        return CampaignError(f"{prefix}: {where}: {problem}")


def _mapping(ctx: _Context, value: Any, where: str, allowed: set[str]) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ctx.error(where, "must be a mapping")
    unknown = sorted(set(value) - allowed)
    if unknown:
        raise ctx.error(f"{where}.{unknown[0]}" if where else unknown[0],
                        f"unknown field (allowed: {', '.join(sorted(allowed))})")
    return dict(value)


def _number(ctx: _Context, value: Any, where: str, *, low: float | None = None,
            high: float | None = None, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.error(where, f"must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ctx.error(where, f"must be finite, got {value!r}")
    if positive and x <= 0:
        raise ctx.error(where, f"must be > 0, got {value!r}")
    if low is not None and x < low:
        raise ctx.error(where, f"must be ≥ {low:g}, got {value!r}")
    if high is not None and x > high:
        raise ctx.error(where, f"must be ≤ {high:g}, got {value!r}")
    return x


def _bool(ctx: _Context, value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise ctx.error(where, f"must be true or false, got {value!r}")
    return value


def _excitation_si(spec: Any) -> Any:
    """Convert ``*_deg`` / ``*_mm`` keys of an excitation mapping to the SI keys."""
    if not isinstance(spec, Mapping):
        return spec
    out = {}
    for k, v in spec.items():
        if isinstance(k, str) and k.endswith("_deg") and isinstance(v, (int, float)) \
                and not isinstance(v, bool):
            out[k[:-4]] = math.radians(v)
        elif isinstance(k, str) and k.endswith("_mm") and isinstance(v, (int, float)) \
                and not isinstance(v, bool):
            out[k[:-3]] = v / 1000.0
        else:
            out[k] = v
    return out


# ------------------------------------------------------------------------------------ parsing
def parse_campaign(text: str, path: str | Path = "<campaign>") -> Campaign:
    """Validate a campaign document (YAML text); relative blade paths resolve against ``path``."""
    path = Path(path)
    try:
        data, lines = load_yaml(text)
    except InputFileError as exc:
        raise CampaignError(f"{path}: {exc}") from exc
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark else str(path)
        raise CampaignError(f"{where}: not valid YAML: {getattr(exc, 'problem', exc)}") from exc
    ctx = _Context(path, lines, [])
    top = _mapping(ctx, data, "", TOP_LEVEL)
    for key in ("campaign", "blade", "points"):
        if key not in top:
            raise ctx.error(key, "required")
    name = top["campaign"]
    if not isinstance(name, str) or not name.strip():
        raise ctx.error("campaign", "must be a non-empty name")
    if len(name) > MAX_NAME_CHARS:
        raise ctx.error("campaign", f"a name of {len(name)} characters; at most {MAX_NAME_CHARS}")

    # blade: a shipped name or a file relative to the campaign file
    blade = top["blade"]
    if not isinstance(blade, str) or not blade:
        raise ctx.error("blade", "must be a blade file path or a shipped model name")
    candidate = (path.parent / blade) if not Path(blade).is_absolute() else Path(blade)
    blade_ref = str(candidate.resolve()) if candidate.suffix in (".yaml", ".yml") else blade
    if candidate.suffix in (".yaml", ".yml") and not candidate.exists():
        raise ctx.error("blade", f"blade file {candidate} does not exist")

    root = _mapping(ctx, top.get("root"), "root", ROOT_KEYS)
    condition = root.get("condition", "")
    if condition not in ("", "clamped", "spring"):
        raise ctx.error("root.condition", f"must be clamped or spring, got {condition!r}")
    freeplay = None
    if "freeplay_half_width_deg" in root:
        freeplay = math.radians(_number(ctx, root["freeplay_half_width_deg"],
                                        "root.freeplay_half_width_deg", low=0.0, high=28.0))
    aero = _mapping(ctx, top.get("aerodynamics"), "aerodynamics", AERO_KEYS)
    stall = _bool(ctx, aero.get("stall", True), "aerodynamics.stall")
    geometric = _bool(ctx, aero.get("geometric_nonlinearity", True),
                      "aerodynamics.geometric_nonlinearity")
    modes = int(_number(ctx, aero.get("modes", 0), "aerodynamics.modes", low=0, high=8))
    strips = int(_number(ctx, aero.get("strips", 0), "aerodynamics.strips", low=0, high=64))
    overrides: dict[str, Any] = {}
    if condition:
        overrides["root.condition"] = condition
    if freeplay is not None:
        overrides["root.freeplay_half_width"] = freeplay
    if modes:
        overrides["discretisation.modes"] = modes
    if strips:
        overrides["discretisation.strips"] = strips
    try:
        model = load_blade(blade_ref, overrides)
    except (BladeSimError, ValueError) as exc:
        raise ctx.error("blade", f"{exc}") from exc

    theta0 = math.radians(_number(ctx, top.get("setting_angle_deg", 0.0), "setting_angle_deg",
                                  low=-28.0, high=28.0))
    sample_rate = _number(ctx, top.get("sample_rate", 1000.0), "sample_rate", low=10.0,
                          high=20000.0)
    mode = top.get("mode", "fast")
    if mode not in ("fast", "real_time"):
        raise ctx.error("mode", f"must be fast or real_time, got {mode!r}")
    rate = _number(ctx, top.get("rate_factor", 5.0), "rate_factor", low=0.0, high=1000.0)
    stream = top.get("stream", "blocks")
    if stream not in ("blocks", "samples"):
        raise ctx.error("stream", f"must be blocks or samples, got {stream!r}")
    tunnel = _mapping(ctx, top.get("tunnel"), "tunnel",
                      {"ramp_rate", "initial_airspeed", "turbulence"})
    ramp = _number(ctx, tunnel.get("ramp_rate", 10.0), "tunnel.ramp_rate", low=0.01, high=50.0)
    initial_airspeed = _number(ctx, tunnel.get("initial_airspeed", 0.0), "tunnel.initial_airspeed",
                               low=0.0, high=MAX_AIRSPEED)
    gusts = _mapping(ctx, tunnel.get("turbulence"), "tunnel.turbulence",
                     {"intensity", "length_scale", "seed"})
    turbulence = {
        "intensity": _number(ctx, gusts.get("intensity", 0.0), "tunnel.turbulence.intensity",
                             low=0.0, high=0.2),
        "length_scale": _number(ctx, gusts.get("length_scale", 0.2),
                                "tunnel.turbulence.length_scale", low=0.001, high=100.0),
        "seed": gusts.get("seed", 0)}
    if isinstance(turbulence["seed"], bool) or not isinstance(turbulence["seed"], int) \
            or not 0 <= turbulence["seed"] < 2**31:
        raise ctx.error("tunnel.turbulence.seed", f"must be an integer 0 … 2147483647, "
                        f"got {turbulence['seed']!r}")
    sensors = _mapping(ctx, top.get("sensors"), "sensors",
                       {"noise_angle", "noise_deflection", "noise_strain"})
    noise = {k.removeprefix("noise_"): _number(ctx, v, f"sensors.{k}", low=0.0, high=0.1)
             for k, v in sensors.items()}

    s = _mapping(ctx, top.get("safety"), "safety", SAFETY_KEYS)
    on_abort = s.get("on_abort", "continue")
    if on_abort not in ("continue", "stop"):
        raise ctx.error("safety.on_abort", f"must be continue or stop, got {on_abort!r}")
    safety = SafetyLimits(
        math.radians(_number(ctx, s.get("twist_limit_deg", 40.0), "safety.twist_limit_deg",
                             low=0.6, high=85.0)),
        _number(ctx, s.get("tip_deflection_limit_mm", 250.0), "safety.tip_deflection_limit_mm",
                low=1.0, high=1000.0) / 1000.0, on_abort,
        _bool(ctx, s.get("abort_expected", False), "safety.abort_expected"))

    analysis = _mapping(ctx, top.get("analysis"), "analysis", ANALYSIS_KEYS)
    for key, value in analysis.items():
        if key in ("reference_channel", "modal_method"):
            if not isinstance(value, str):
                raise ctx.error(f"analysis.{key}", "must be a string")
        elif key == "channels":
            if not (isinstance(value, list) and value and all(isinstance(c, str) for c in value)):
                raise ctx.error("analysis.channels", "must be a non-empty list of channel names")
        else:
            analysis[key] = _number(ctx, value, f"analysis.{key}", low=0.0)
    if analysis.get("modal_method", "mp") not in ("mp", "era"):
        raise ctx.error("analysis.modal_method", "must be mp or era")
    from blade_sim.interface import DEFAULT_ANALYSIS_CHANNELS, RIG_CHANNELS
    from blade_sim.system import output_channel_names

    measured = [*output_channel_names(model.instruments), *RIG_CHANNELS]
    for i, channel in enumerate(analysis.get("channels", ())):
        if channel not in measured:
            raise ctx.error(f"analysis.channels[{i}]", f"{channel!r} is not a measured channel "
                            f"of this blade; one of {', '.join(measured)}")
    reference = analysis.get("reference_channel")
    if reference is not None and reference not in analysis.get("channels",
                                                               DEFAULT_ANALYSIS_CHANNELS):
        raise ctx.error("analysis.reference_channel", f"{reference!r} is not among the "
                        "analysed channels")

    # points: expand `airspeeds: [...]` rows; keep the row of each expanded point for errors
    raw_points = top["points"]
    if not isinstance(raw_points, list) or not raw_points:
        raise ctx.error("points", "must be a non-empty list of test points")
    expanded, rows, labels = [], [], []
    for i, entry in enumerate(raw_points):
        where = f"points[{i}]"
        point = _mapping(ctx, entry, where, POINT_KEYS)
        if ("airspeed" in point) == ("airspeeds" in point):
            raise ctx.error(where, "give exactly one of airspeed or airspeeds")
        speeds = point.get("airspeeds", [point.get("airspeed")])
        if not isinstance(speeds, list) or not speeds:
            raise ctx.error(f"{where}.airspeeds", "must be a non-empty list")
        for j, u in enumerate(speeds):
            field_name = f"{where}.airspeeds[{j}]" if "airspeeds" in point else f"{where}.airspeed"
            _number(ctx, u, field_name, low=0.0, high=MAX_AIRSPEED)
            entry_si = {"airspeed": u, "dwell": point.get("dwell"),
                        "excitation": _excitation_si(point.get("excitation"))}
            angle = point.get("setting_angle_deg")
            if angle is not None:
                entry_si["setting_angle"] = math.radians(
                    _number(ctx, angle, f"{where}.setting_angle_deg", low=-28.0, high=28.0))
            expanded.append(entry_si)
            rows.append(i)
            labels.append(str(point.get("label", "")))
    ctx.point_rows = rows
    try:
        programme = parse_programme(expanded, max_airspeed=MAX_AIRSPEED,
                                    nyquist=0.5 * sample_rate)
    except ProgrammeError as exc:
        where, _, problem = str(exc).partition(": ")
        raise ctx.error(where, problem) from exc

    paper = top.get("paper") or {}
    if not isinstance(paper, Mapping):
        raise ctx.error("paper", "must be a mapping of the paper's values")
    theory = top.get("theory", "none")
    if theory not in THEORY:
        raise ctx.error("theory", f"must be one of {', '.join(THEORY)}, got {theory!r}")
    description = top.get("description", "")
    return Campaign(name=name.strip(), path=path, blade=blade_ref,
                    description=str(description).strip(), setting_angle=theta0,
                    root_condition=condition, freeplay_half_width=freeplay, stall=stall,
                    geometric_nonlinearity=geometric, modes=modes, strips=strips,
                    sample_rate=sample_rate, mode=mode, rate_factor=rate, stream=stream,
                    ramp_rate=ramp,
                    initial_airspeed=initial_airspeed,
                    noise=noise, turbulence=turbulence, safety=safety, analysis=analysis, programme=programme,
                    labels=tuple(labels), paper=dict(paper),
                    theory=theory)


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file (a path, or the name of a shipped campaign)."""
    p = find_campaign(path)
    try:
        text = read_text_file(p)
    except InputFileError as exc:
        raise CampaignError(str(exc)) from exc
    return parse_campaign(text, p)


def _shipped_dirs() -> list[Path]:
    here = Path(__file__).resolve().parents[1] / "campaigns"        # a source checkout
    installed = Path(sys.prefix) / "share" / "blade_excitation" / "campaigns"
    return [d for d in (Path.cwd() / "campaigns", here, installed) if d.is_dir()]


def shipped_campaigns() -> list[Path]:
    """The campaign files shipped with blade-tunnel (``campaigns/*.yaml``)."""
    seen: dict[str, Path] = {}
    for d in _shipped_dirs():
        for f in sorted(d.glob("*.yaml")):
            seen.setdefault(f.name, f)
    return sorted(seen.values(), key=lambda f: f.name)


def find_campaign(name: str | Path) -> Path:
    """A path as given if it exists, else a shipped campaign by file name or stem."""
    p = Path(name)
    if p.exists():
        return p
    for f in shipped_campaigns():
        if str(name) in (f.name, f.stem) or f.stem.split("_", 1)[-1] == str(name):
            return f
    return p


# ------------------------------------------------------------------------ analysis and theory
def point_settings(campaign: Campaign) -> Any:
    """The analyzer's :class:`~blade_analysis.points.PointSettings` for this campaign (the live
    node gets the same values as ROS parameters, the offline re-analysis gets these)."""
    from blade_analysis.points import PointSettings
    from blade_sim.interface import DEFAULT_ANALYSIS_CHANNELS

    a = campaign.analysis
    names = {"reference_channel": "reference", "modal_method": "modal_method",
             "min_dwell": "min_dwell", "airspeed_tolerance": "airspeed_tolerance",
             "max_frequency": "max_frequency", "lco_window": "lco_window",
             "flutter_margin": "flutter_margin", "min_damping": "min_damping"}
    kwargs = {names[k]: v for k, v in a.items() if k in names}
    kwargs["channels"] = tuple(a.get("channels", DEFAULT_ANALYSIS_CHANNELS))
    try:
        return PointSettings(**kwargs)
    except ValueError as exc:
        raise CampaignError(f"{campaign.path}: analysis: {exc}") from exc


def campaign_info(campaign: Campaign) -> dict[str, Any]:
    """The plain description of the campaign the report needs."""
    points = []
    starts = campaign.programme.starts(0.0)       # campaigns start their programme at t = 0
    for i, p in enumerate(campaign.programme.points):
        e = p.excitation
        if e.type == "pluck":
            text = f"pluck {math.degrees(e.amplitude):g}°"
        elif e.type == "none":
            text = "none"
        else:
            unit = (f"{math.degrees(e.amplitude):g}°" if e.channel == "cam_pitch"
                    else f"{e.amplitude * 1000:g} mm")
            freq = f" {e.frequency:g} Hz" if e.frequency else ""
            text = f"{e.channel} {e.type} {unit}{freq}"
        angle = campaign.setting_angles[i] if i < len(campaign.setting_angles) else None
        points.append({"airspeed": p.airspeed, "dwell": p.dwell, "start": starts[i],
                       "excitation": text,
                       "setting_angle_deg": math.degrees(angle if angle is not None
                                                         else campaign.setting_angle),
                       "label": campaign.labels[i] if i < len(campaign.labels) else ""})
    return {"name": campaign.name, "description": campaign.description, "blade": campaign.blade,
            "points": points, "paper": campaign.paper}


def theory_reference(campaign: Campaign) -> dict[str, Any]:
    """Our model's theory for the report: the eigen flutter search (``theory: flutter``) or the
    static equilibrium at every point (``theory: statics``), from blade_sim (no ROS)."""
    import numpy as np

    from blade_sim import BladeSystem, OperatingPoint
    from blade_sim.stability import flutter_search
    from blade_sim.statics import ConvergenceError, solve_static

    overrides: dict[str, Any] = {}
    if campaign.root_condition:
        overrides["root.condition"] = campaign.root_condition
    if campaign.freeplay_half_width is not None:
        overrides["root.freeplay_half_width"] = campaign.freeplay_half_width
    if campaign.modes:
        overrides["discretisation.modes"] = campaign.modes
    if campaign.strips:
        overrides["discretisation.strips"] = campaign.strips
    model = load_blade(campaign.blade, overrides)
    speeds_used = [p.airspeed for p in campaign.programme.points]
    out: dict[str, Any] = {"kind": campaign.theory}
    if campaign.theory == "flutter":
        top = max(speeds_used) + 6.0
        grid = np.arange(max(1.0, min(s for s in speeds_used if s > 0) - 2.0), top, 0.25)
        r = flutter_search(model, grid, setting_angle=campaign.setting_angle,
                           geometric_nonlinearity=campaign.geometric_nonlinearity)
        out.update({"flutter_speed": r.flutter_speed, "flutter_frequency": r.flutter_frequency,
                    "speeds": r.airspeeds.tolist(), "frequency": r.frequency.tolist(),
                    "damping": r.damping.tolist(), "mode_labels": r.mode_labels,
                    "note": "linear (Eq. 16) about the statics, attached flow"})
        if r.flutter_mode is not None:
            col = r.flutter_mode
            out["critical"] = [float(np.interp(u, r.airspeeds, r.frequency[:, col]))
                               for u in speeds_used]
            out["critical_damping"] = [float(np.interp(u, r.airspeeds, r.damping[:, col]))
                                       for u in speeds_used]
            out["critical_mode"] = r.mode_labels[col] if col < len(r.mode_labels) else str(col)
    elif campaign.theory == "statics":
        rows: list[dict[str, Any]] = []
        for i, p in enumerate(campaign.programme.points):
            angle = campaign.setting_angles[i] if i < len(campaign.setting_angles) \
                and campaign.setting_angles[i] is not None else campaign.setting_angle
            system = BladeSystem(model, OperatingPoint(
                airspeed=p.airspeed, setting_angle=angle,
                geometric_nonlinearity=campaign.geometric_nonlinearity, stall=campaign.stall))
            try:
                eq = solve_static(system)
            except ConvergenceError as exc:
                rows.append({"error": str(exc)})
                continue
            values = system.outputs(eq.state)
            rows.append({c: float(values[system.output_channels.index(c)])
                         for c in ("tip_flap", "tip_lag", "tip_elastic_twist", "tip_twist")})
        out["statics"] = rows
    return out
