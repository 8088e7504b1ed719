"""Excitation specifications and test programmes (pure; parsed from parameters or YAML).

An excitation spec is a mapping::

    {type: sine | stepped_sine | linear_sweep | log_sweep | burst | pluck | none,
     channel: cam_pitch | table_lateral,     # pluck always acts on the root pitch
     amplitude: ...,                         # rad (cam, pluck) or m (table)
     frequency: ..., f_start: ..., f_stop: ..., duration: ..., cycles: ...,
     frequencies: [...], step_duration: ...,  # stepped sine
     start: 0.0, stop: inf, ramp: 0.0}        # s, relative to the point (or programme) start

A test programme is a list of points ``{airspeed, dwell, excitation}``; point i starts when point
i − 1 has dwelt, and its excitation times are relative to its start. Errors name the point and
field, e.g. ``points[2].excitation.frequency: must be > 0``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from blade_sim.rig import CAM_LIMIT, MAX_SETTING_ANGLE, TABLE_LIMIT

from .waveforms import Burst, LinearSweep, LogSweep, Sine, Sum, Waveform

__all__ = ["ExcitationSpec", "ProgrammeError", "TestPoint", "TestProgramme", "load_programme",
           "parse_excitation"]

TYPES = ("none", "sine", "stepped_sine", "linear_sweep", "log_sweep", "burst", "pluck")
CHANNELS = ("cam_pitch", "table_lateral")
#: Rig limits (defined by the rig, blade_sim.rig): the cam cannot exceed 5° of pitch, the table
#: 10 mm of travel.
#: Points of one programme at most (a campaign's expanded airspeed lists included): a flutter
#: search has tens; a fine map belongs in ``blade-tunnel map``.
MAX_PROGRAMME_POINTS = 10_000
#: Simulated seconds of one programme's dwell at most (24 h: one tunnel entry; a bag of 24 h
#: at 1 kHz is already ~10 GB).
MAX_TOTAL_DWELL = 86_400.0
MAX_CAM_AMPLITUDE = CAM_LIMIT
MAX_TABLE_AMPLITUDE = TABLE_LIMIT


class ProgrammeError(ValueError):
    """A bad excitation spec or programme; the message names the field."""


@dataclass(frozen=True)
class ExcitationSpec:
    """A validated excitation; :meth:`waveform` builds it shifted to an absolute start time."""

    type: str = "none"
    channel: str = "cam_pitch"
    amplitude: float = 0.0
    frequency: float = 0.0
    f_start: float = 0.0
    f_stop: float = 0.0
    duration: float = 0.0
    cycles: float = 0.0
    frequencies: tuple[float, ...] = ()
    step_duration: float = 0.0
    start: float = 0.0
    stop: float = math.inf
    ramp: float = 0.0

    def waveform(self, origin: float = 0.0) -> Waveform | None:
        """The waveform with its times offset by ``origin`` [s]; None for none and pluck."""
        t0 = origin + self.start
        stop = origin + self.stop
        a = self.amplitude
        if self.type == "sine":
            return Sine(a, self.frequency, start=t0, stop=stop, ramp=self.ramp)
        if self.type == "linear_sweep":
            return LinearSweep(a, self.f_start, self.f_stop, self.duration, start=t0, ramp=self.ramp)
        if self.type == "log_sweep":
            return LogSweep(a, self.f_start, self.f_stop, self.duration, start=t0, ramp=self.ramp)
        if self.type == "burst":
            return Burst(a, self.frequency, self.cycles, start=t0)
        if self.type == "stepped_sine":
            parts = tuple(Sine(a, f, start=t0 + i * self.step_duration,
                               stop=t0 + (i + 1) * self.step_duration, ramp=self.ramp)
                          for i, f in enumerate(self.frequencies))
            return Sum(parts)
        return None

    @property
    def pluck(self) -> float | None:
        """The root-pitch disturbance [rad] of a pluck, else None."""
        return self.amplitude if self.type == "pluck" else None

    @property
    def max_frequency(self) -> float:
        """Highest frequency the excitation commands [Hz]."""
        return max([self.frequency, self.f_start, self.f_stop, *self.frequencies, 0.0])


def _num(where: str, key: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ProgrammeError(f"{where}.{key}: must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise ProgrammeError(f"{where}.{key}: must be > 0, got {value!r}")
    if nonneg and value < 0:
        raise ProgrammeError(f"{where}.{key}: must be >= 0, got {value!r}")
    return float(value)


def parse_excitation(spec: Mapping[str, Any] | None, where: str = "excitation", *,
                     nyquist: float = math.inf) -> ExcitationSpec:
    """Validate an excitation mapping (see the module docstring)."""
    if spec is None:
        return ExcitationSpec()
    if not isinstance(spec, Mapping):
        raise ProgrammeError(f"{where}: must be a mapping")
    allowed = set(ExcitationSpec.__dataclass_fields__)
    unknown = set(spec) - allowed
    if unknown:
        raise ProgrammeError(f"{where}.{sorted(unknown)[0]}: unknown field; allowed {sorted(allowed)}")
    kind = spec.get("type", "none")
    if kind not in TYPES:
        raise ProgrammeError(f"{where}.type: must be one of {list(TYPES)}, got {kind!r}")
    channel = spec.get("channel", "cam_pitch")
    if channel not in CHANNELS:
        raise ProgrammeError(f"{where}.channel: must be one of {list(CHANNELS)}, got {channel!r}")
    values: dict[str, Any] = {"type": kind, "channel": channel}
    for key in ("amplitude", "frequency", "f_start", "f_stop", "duration", "cycles",
                "step_duration", "start", "ramp"):
        if key in spec:
            values[key] = _num(where, key, spec[key], nonneg=key in ("start", "ramp"))
    if "stop" in spec:  # +inf (the default) means "no stop"
        stop = spec["stop"]
        values["stop"] = math.inf if stop == math.inf else _num(where, "stop", stop)
    if "frequencies" in spec:
        freqs = spec["frequencies"]
        if not isinstance(freqs, Sequence) or not freqs:
            raise ProgrammeError(f"{where}.frequencies: must be a non-empty list")
        values["frequencies"] = tuple(_num(where, f"frequencies[{i}]", f, positive=True)
                                      for i, f in enumerate(freqs))
    needs = {"sine": ("amplitude", "frequency"), "burst": ("amplitude", "frequency", "cycles"),
             "linear_sweep": ("amplitude", "f_start", "f_stop", "duration"),
             "log_sweep": ("amplitude", "f_start", "f_stop", "duration"),
             "stepped_sine": ("amplitude", "frequencies", "step_duration"), "pluck": ("amplitude",),
             "none": ()}[kind]
    for key in needs:
        if key not in values:
            raise ProgrammeError(f"{where}.{key}: required for type {kind}")
    for key in ("frequency", "f_start", "f_stop", "duration", "cycles", "step_duration"):
        if key in needs and key in values and values[key] <= 0:
            raise ProgrammeError(f"{where}.{key}: must be > 0, got {values[key]!r}")
    if kind not in ("pluck", "none") and values.get("amplitude", 0.0) < 0:
        # a pluck may be nose-down; a waveform's sign is its phase, so its amplitude is ≥ 0
        raise ProgrammeError(f"{where}.amplitude: must be ≥ 0 for type {kind} (a pluck may be "
                             f"negative), got {values['amplitude']!r}")
    result = ExcitationSpec(**values)
    limit = MAX_TABLE_AMPLITUDE if channel == "table_lateral" and kind != "pluck" else MAX_CAM_AMPLITUDE
    if abs(result.amplitude) > limit:
        unit = "m" if limit == MAX_TABLE_AMPLITUDE else "rad"
        raise ProgrammeError(f"{where}.amplitude: {result.amplitude:g} {unit} exceeds the rig "
                             f"limit {limit:g} {unit}")
    if result.max_frequency >= nyquist:
        raise ProgrammeError(f"{where}: frequency {result.max_frequency:g} Hz is at or above the "
                             f"Nyquist frequency {nyquist:g} Hz")
    if result.stop <= result.start:
        raise ProgrammeError(f"{where}.stop: must be after start")
    return result


@dataclass(frozen=True)
class TestPoint:
    """One programme point: airspeed [m/s], dwell [s], excitation, and the root setting θ₀
    [rad] set at its start (None: leave it as it is)."""

    __test__ = False   # not a pytest class

    airspeed: float
    dwell: float
    excitation: ExcitationSpec = field(default_factory=ExcitationSpec)
    setting_angle: float | None = None


@dataclass(frozen=True)
class TestProgramme:
    """An ordered list of test points."""

    points: tuple[TestPoint, ...]

    def starts(self, origin: float = 0.0) -> list[float]:
        """Start time of each point [s]."""
        out, t = [], origin
        for p in self.points:
            out.append(t)
            t += p.dwell
        return out

    @property
    def duration(self) -> float:
        """Total dwell [s]."""
        return sum(p.dwell for p in self.points)


def parse_programme(data: Any, *, max_airspeed: float = 293 * 0.3048,
                    nyquist: float = math.inf) -> TestProgramme:
    """Validate a programme: a list of points, or a mapping with key ``points``."""
    if isinstance(data, Mapping):
        data = data.get("points")
    if not isinstance(data, Sequence) or isinstance(data, (str, bytes)) or not data:
        raise ProgrammeError("points: must be a non-empty list of test points")
    if len(data) > MAX_PROGRAMME_POINTS:
        raise ProgrammeError(f"points: {len(data)} test points; at most {MAX_PROGRAMME_POINTS}")
    points = []
    total = 0.0
    for i, entry in enumerate(data):
        where = f"points[{i}]"
        if not isinstance(entry, Mapping):
            raise ProgrammeError(f"{where}: must be a mapping with airspeed, dwell, excitation")
        unknown = set(entry) - {"airspeed", "dwell", "excitation", "setting_angle"}
        if unknown:
            raise ProgrammeError(f"{where}.{sorted(unknown)[0]}: unknown field")
        for key in ("airspeed", "dwell"):
            if key not in entry:
                raise ProgrammeError(f"{where}.{key}: required")
        speed = _num(where, "airspeed", entry["airspeed"], nonneg=True)
        if speed > max_airspeed:
            raise ProgrammeError(f"{where}.airspeed: {speed:g} m/s exceeds the tunnel maximum "
                                 f"{max_airspeed:.1f} m/s")
        dwell = _num(where, "dwell", entry["dwell"], positive=True)
        total += dwell
        if total > MAX_TOTAL_DWELL:
            raise ProgrammeError(f"{where}.dwell: the programme's dwell reaches {total:g} s "
                                 f"here; at most {MAX_TOTAL_DWELL:g} s (24 h) in all")
        angle = entry.get("setting_angle")
        if angle is not None:
            angle = _num(where, "setting_angle", angle)
            if abs(angle) > MAX_SETTING_ANGLE:
                raise ProgrammeError(f"{where}.setting_angle: {angle:g} rad is beyond the root "
                                     f"support's ±{MAX_SETTING_ANGLE:g} rad")
        points.append(TestPoint(speed, dwell, parse_excitation(entry.get("excitation"),
                                                               f"{where}.excitation",
                                                               nyquist=nyquist), angle))
    return TestProgramme(tuple(points))


def load_programme(path: str | Path, **kwargs: float) -> TestProgramme:
    """Read and validate a programme YAML file."""
    from blade_sim.textfiles import InputFileError, load_yaml, read_text_file

    try:
        data, _lines = load_yaml(read_text_file(path))
    except InputFileError as exc:
        raise ProgrammeError(f"programme_file: {exc}") from exc
    except yaml.YAMLError as exc:
        raise ProgrammeError(f"programme_file: {path} is not valid YAML: {exc}") from exc
    return parse_programme(data, **kwargs)
