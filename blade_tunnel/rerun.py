"""Re-simulate a recorded run from its bag alone and compare it with the recorded samples.

``blade-tunnel bag rerun BAG``: every bag of the rig is a checkable experiment. The bag holds
everything the run depended on:

* the rig's configuration at its first sample (the ``blade_sim: configuration`` event on
  ``/blade/events``: the simulator's parameters and the blade file's text);
* every command the rig applied and the sample at which it applied it (``blade_sim: command``
  events: stamped setpoints, θ₀, plucks and stops, and the operator's immediate changes too);
* the cam and table trajectories as they were sent (``/excitation/command``), and which
  segments arrived late and when (``blade_sim: late segment`` events).

:func:`rerun_bag` builds the same :class:`~blade_sim.rig.Rig`, applies the same commands at the
same samples and compares every recorded sample, channel by channel, bit for bit. The result is
"identical", or the first sample that differs. On another machine the rerun may differ by
rounding: the model's matrices come from LAPACK, whose kernels the CPU chooses (README,
"Determinism").
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from blade_sim.errors import BladeSimError
from blade_sim.interface import EVENT_NAMES, EVENTS, EXCITATION_COMMAND, TRAJECTORY_JOINTS
from blade_sim.params import shipped_blade_path
from blade_sim.rig import NOISE, Command, NoiseLevels, Rig, Segment, rig_config_from_parameters
from blade_sim.wire import commands_from_trajectory, programme_of

from blade_analysis.bag import BagError, iter_measurements, iter_messages, read_status_records

__all__ = ["RerunResult", "rerun_bag"]


@dataclass(frozen=True)
class RerunResult:
    """The comparison of a rerun with the recording.

    ``first_difference`` is None when every compared sample is identical; else it names the
    sample: {"sample": index in the recording, "time_s", "channel", "recorded", "rerun"}.
    """

    compared: int
    first_time: float | None
    last_time: float | None
    first_difference: dict[str, Any] | None
    note: str = ""

    @property
    def identical(self) -> bool:
        return self.first_difference is None and self.compared > 0

    def summary(self) -> str:
        if self.compared == 0:
            return f"nothing compared: {self.note or 'the bag has no measurement samples'}"
        span = f"t = {self.first_time:.3f} … {self.last_time:.3f} s"
        if self.first_difference is None:
            return (f"identical: {self.compared} samples ({span}), every channel bit for bit"
                    + (f"; {self.note}" if self.note else ""))
        d = self.first_difference
        where = f"sample {d['sample']} (t = {d['time_s']:.6f} s)"
        if "channel" in d:
            return (f"first difference at {where}, channel {d['channel']}: recorded "
                    f"{d['recorded']!r}, rerun {d['rerun']!r} ({self.compared} samples "
                    f"identical before it)")
        return f"first difference at {where}: {d['reason']} ({self.compared} samples identical)"


def _configuration(bag: Path) -> tuple[dict[str, Any], list[Any]]:
    """(the configuration event's keys, the rig's events in bag order)."""
    events = read_status_records(bag, EVENTS)
    configs = [e for e in events if e.name == EVENT_NAMES["configuration"]]
    if not configs:
        raise BagError(f"{bag}: no rig configuration on {EVENTS} (the bag was recorded without "
                       "the simulator's events, or by an older simulator); it cannot be rerun")
    if len(configs) > 1:
        raise BagError(f"{bag}: {len(configs)} rig configurations: the bag holds more than one "
                       "run")
    return configs[0].keys, events


def _rig(keys: dict[str, str]) -> Rig:
    try:
        parameters = json.loads(keys["parameters"])
    except (KeyError, ValueError) as exc:
        raise BagError(f"the rig configuration has no readable parameters: {exc}") from exc
    text = keys.get("blade_text") or None
    folder = keys.get("blade_dir") or None
    if folder and not Path(folder).is_dir():
        folder = str(shipped_blade_path("model_II").parent)  # the shipped polar, by name
    try:
        return Rig(rig_config_from_parameters(parameters, blade_text=text, blade_dir=folder))
    except (BladeSimError, ValueError, OSError) as exc:
        raise BagError(f"cannot rebuild the rig from the bag: {exc}") from exc


def _applied_commands(events: list[Any]) -> list[Command]:
    """Every command the rig applied, stamped with the sample it was applied at."""
    out = []
    for e in events:
        if e.name != EVENT_NAMES["command"]:
            continue
        kind, text, applied = e.keys.get("command"), e.keys.get("value", ""), e.keys.get(
            "applied_ns")
        try:
            value: Any = (NoiseLevels(*(float(v) for v in text.split(","))) if kind == NOISE
                          else float(text))
            out.append(Command(str(kind), value, int(applied)))
        except (TypeError, ValueError, BladeSimError) as exc:
            raise BagError(f"a malformed command event {e.keys}: {exc}") from exc
    return out


def rerun_bag(path: str | Path) -> RerunResult:
    """Re-simulate the run recorded in ``path`` and compare (see the module docstring).

    Raises
    ------
    BagError
        The bag cannot be read, or lacks what a rerun needs (the rig configuration).
    """
    bag = Path(path)
    keys, events = _configuration(bag)
    rig = _rig(keys)
    late = {(e.keys.get("joint"), int(e.keys.get("stamp_ns", "-1"))): int(e.keys["applied_ns"])
            for e in events if e.name == EVENT_NAMES["late_segment"] and "applied_ns" in e.keys}
    deferred: list[tuple[int, Segment]] = []
    try:
        for command in _applied_commands(events):
            rig.schedule(command)
        own = keys.get("programme_id", "")
        for _t, msg in iter_messages(bag, EXCITATION_COMMAND):
            if own and programme_of(msg) not in ("", own):
                continue                        # another programme's: the rig ignored it
            items, _horizon = commands_from_trajectory(msg)
            for item in items:
                if not isinstance(item, Segment) or item.joint not in TRAJECTORY_JOINTS:
                    continue                    # event commands come from the applied log
                applied = late.get((item.joint, item.start_ns))
                if applied is None:
                    rig.schedule(item)
                else:
                    deferred.append((applied, item))
    except BladeSimError as exc:
        raise BagError(f"{bag}: a recorded command cannot be applied: {exc}") from exc
    deferred.sort(key=lambda d: d[0])
    channels = keys.get("channels", "").split("|")
    if channels != rig.channels:
        raise BagError(f"{bag}: the rebuilt rig measures {rig.channels}, the recording "
                       f"{channels}")
    return _compare(rig, iter_measurements(bag), deferred)


def _compare(rig: Rig, recorded: Any, deferred: list[tuple[int, Segment]]) -> RerunResult:
    """Advance the rig alongside the recorded samples and compare each bit for bit."""
    compared = 0
    first_time = last_time = None
    chunk_t: np.ndarray = np.zeros(0)
    chunk_v: np.ndarray = np.zeros((0, len(rig.channels)))
    position = 0
    index = 0
    for stamp, names, row in recorded:
        if names != rig.channels:
            return RerunResult(compared, first_time, last_time,
                               {"sample": index, "time_s": stamp,
                                "reason": f"the recorded channels changed to {names}"})
        while position >= chunk_t.size:                  # the rerun's next samples
            while deferred and deferred[0][0] <= rig.stamp_ns:
                rig.schedule(deferred.pop(0)[1])          # a late segment, where it arrived
            step = 1000 if not deferred else min(1000, rig.samples_before(deferred[0][0] + 1))
            out = rig.advance(step)
            if len(out) == 0:
                return RerunResult(compared, first_time, last_time,
                                   {"sample": index, "time_s": stamp,
                                    "reason": "the rerun ended (the rig finished) before the "
                                              "recording"})
            chunk_t, chunk_v, position = out.times, out.values, 0
        while position < chunk_t.size and chunk_t[position] < stamp:
            position += 1                                 # before the recording began
        if position >= chunk_t.size:
            continue
        t, values = chunk_t[position], chunk_v[position]
        if t != stamp:
            return RerunResult(compared, first_time, last_time,
                               {"sample": index, "time_s": stamp,
                                "reason": f"the recording has a sample at {stamp!r} s, the "
                                          f"rerun at {t!r} s"})
        row = np.asarray(row, dtype=float)
        differ = np.flatnonzero(row.view(np.uint64) != values.view(np.uint64))
        if differ.size:
            c = int(differ[0])
            return RerunResult(compared, first_time, last_time,
                               {"sample": index, "time_s": stamp, "channel": rig.channels[c],
                                "recorded": float(row[c]), "rerun": float(values[c])})
        first_time = stamp if first_time is None else first_time
        last_time = stamp
        compared += 1
        position += 1
        index += 1
    note = ""
    if rig.finished and position >= chunk_t.size:
        note = "the rerun ends where the recording does"
    return RerunResult(compared, first_time, last_time, None, note)

