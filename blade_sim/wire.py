"""The wire formats of the rig's messages: each encoder beside its decoder, in the lowest package
every user of the message shares (round trips: tests/unit/blade_sim/test_rig_wire.py).

* ``/excitation/command`` (``trajectory_msgs/JointTrajectory``, msg_docs/topics/
  excitation_command.md): :func:`command_message`, :func:`segment_message`,
  :func:`horizon_message` ↔ :func:`commands_from_trajectory`. Written by the excitation node,
  read by the simulator and by ``blade-tunnel bag rerun``.
* ``/excitation/programme`` (``diagnostic_msgs/DiagnosticArray``, excitation_programme.md):
  :func:`programme_mark_message`, :func:`programme_horizon_message` ↔
  :func:`decode_programme_status`. Written by the excitation node, read by the analyzer, the
  offline analysis and the campaign monitor.
* ``/blade/measurement_blocks`` (``std_msgs/Float64MultiArray``, blade_measurement_blocks.md):
  :func:`block_message` ↔ :func:`block_rows` (and :func:`check_samples`, what a reader checks).
  Written by the simulator, read by the analyzer, the recorder and the bag reader.

Decoders take any message with the standard fields: an rclpy message live, a rosbags one from a
bag. Encoders build the standard rclpy message types (message definitions, imported where they
are used; not rclpy). Pure otherwise: units SI, stamps integer nanoseconds.
"""

from __future__ import annotations

import array
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import SimulationError
from .interface import (BLOCK_TIME, COMMAND_JOINTS, EVENT_JOINTS, FRAME_ID, HORIZON_JOINT,
                        MAX_SAMPLE_TIME, PROGRAMME_STATUS_NAME, ns_to_seconds, seconds_to_ns,
                        stamps_to_seconds)
from .rig import MAX_POINTS, MAX_STAMP_NS, Command, Segment, validate_command

__all__ = ["ProgrammeHorizon", "ProgrammeMark", "block_layout", "block_message", "block_rows",
           "check_samples", "command_message", "commands_from_trajectory",
           "decode_programme_keys", "decode_programme_status", "horizon_message", "programme_horizon_message",
           "programme_mark_message", "programme_of", "segment_message", "PROGRAMME_TAG"]


def _time_ns(t: Any) -> int:
    """builtin_interfaces Time or Duration (any object with sec, nanosec) → ns."""
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def _fill_stamp(ns: int, msg_time: Any) -> None:
    msg_time.sec, msg_time.nanosec = divmod(int(ns), 1_000_000_000)


# ------------------------------------------------- /excitation/command: JointTrajectory
#: ``header.frame_id`` of a command that belongs to a programme: ``blade_root;programme=<id>``.
PROGRAMME_TAG = ";programme="


def _trajectory(joint: str, stamp_ns: int, programme: str = "") -> Any:
    from trajectory_msgs.msg import JointTrajectory

    msg = JointTrajectory()
    _fill_stamp(stamp_ns, msg.header.stamp)
    msg.header.frame_id = FRAME_ID + (PROGRAMME_TAG + programme if programme else "")
    msg.joint_names = [joint]
    return msg


def _point(offset_ns: int, position: float, velocity: float | None = None,
           acceleration: float | None = None) -> Any:
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectoryPoint

    point = JointTrajectoryPoint(positions=[float(position)])
    if velocity is not None:
        point.velocities = [float(velocity)]
        point.accelerations = [float(acceleration or 0.0)]
    point.time_from_start = Duration(sec=offset_ns // 1_000_000_000,
                                     nanosec=offset_ns % 1_000_000_000)
    return point


def segment_message(segment: Segment, programme: str = "") -> Any:
    """A cam or table trajectory segment as a ``JointTrajectory`` (header stamp = its first
    point; each point's time from it), of ``programme`` (:func:`programme_of`)."""
    msg = _trajectory(segment.joint, segment.start_ns, programme)
    start = segment.start_ns
    msg.points = [_point(int(t) - start, x, v, a) for t, x, v, a in zip(
        segment.times_ns.tolist(), segment.position.tolist(), segment.velocity.tolist(),
        segment.acceleration.tolist())]
    return msg


def command_message(command: Command, programme: str = "") -> Any:
    """A stamped event command (setpoint, θ₀, pluck, stop): one point at its stamp."""
    if command.stamp_ns is None:
        raise SimulationError(f"{command.kind}: a command on the wire needs a stamp")
    msg = _trajectory(command.kind, int(command.stamp_ns), programme)
    msg.points = [_point(0, float(command.value))]
    return msg


def horizon_message(horizon_ns: int, programme: str = "") -> Any:
    """The schedule horizon: every command stamped before ``horizon_ns`` has been sent."""
    msg = _trajectory(HORIZON_JOINT, horizon_ns, programme)
    msg.points = [_point(0, 0.0)]
    return msg


def programme_of(msg: Any) -> str:
    """The programme a ``/excitation/command`` message belongs to ("" for none: an operator's
    command by hand). A rig bound to a programme (the simulator's ``programme_id``) obeys its
    own and the operator's, and ignores another programme's."""
    frame = str(msg.header.frame_id)
    _, tag, programme = frame.partition(PROGRAMME_TAG)
    return programme if tag else ""


def commands_from_trajectory(msg: Any) -> tuple[list[Command | Segment], int | None]:
    """The rig commands of one ``trajectory_msgs/JointTrajectory`` on ``/excitation/command``
    (an rclpy message live, a rosbags message from a bag), and the schedule horizon it carries
    [ns] (None if it carries none). Format: msg_docs/topics/excitation_command.md.

    Raises
    ------
    SimulationError
        An unknown joint, a point without a position for every joint, mismatched velocity or
        acceleration lengths, a stamp out of range, a non-finite value, times not increasing,
        or a command out of the rig's range: the message is refused whole (nothing of it is
        to be used).
    """
    joints = list(msg.joint_names)
    unknown = [j for j in joints if j not in COMMAND_JOINTS]
    if unknown:
        raise SimulationError(f"unknown joint names {unknown}; expected a subset of "
                              f"{list(COMMAND_JOINTS)}")
    if len(msg.points) > MAX_POINTS:
        raise SimulationError(f"{len(msg.points)} points in one message; at most {MAX_POINTS}")
    base = _time_ns(msg.header.stamp)
    times = np.array([base + _time_ns(p.time_from_start) for p in msg.points], dtype=np.int64)
    if times.size and (times.min() < 0 or times.max() > MAX_STAMP_NS):
        raise SimulationError(f"point times must be within 0..{MAX_STAMP_NS} ns")
    for p in msg.points:
        if len(p.positions) != len(joints):
            raise SimulationError(f"a point has {len(p.positions)} positions for "
                                  f"{len(joints)} joints")
        for name in ("velocities", "accelerations"):
            if len(getattr(p, name)) not in (0, len(joints)):
                raise SimulationError(f"a point has {len(getattr(p, name))} {name} for "
                                      f"{len(joints)} joints")
    out: list[Command | Segment] = []
    horizon: int | None = None
    for j, joint in enumerate(joints):
        if joint == HORIZON_JOINT:
            horizon = int(times.max()) if times.size else None
            continue
        pos = np.array([p.positions[j] for p in msg.points], dtype=float)
        if joint in EVENT_JOINTS:
            for x, t in zip(pos, times):
                command = Command(joint, float(x), int(t))
                validate_command(command)
                out.append(command)
            continue
        vel = np.array([p.velocities[j] if len(p.velocities) else 0.0 for p in msg.points])
        acc = np.array([p.accelerations[j] if len(p.accelerations) else 0.0 for p in msg.points])
        for label, values in (("position", pos), ("velocity", vel), ("acceleration", acc)):
            if not np.all(np.isfinite(values)):
                raise SimulationError(f"{joint}: a {label} is NaN or infinite")
        if np.any(np.diff(times) <= 0):
            raise SimulationError(f"{joint}: point times must be strictly increasing")
        out.append(Segment(joint, times, pos, vel, acc))
    return out, horizon


# ---------------------------------------------- /excitation/programme: DiagnosticArray
@dataclass(frozen=True)
class ProgrammeMark:
    """Point ``index`` of the programme starts at ``stamp_ns`` (index = number of points: the
    programme has finished; None: a mark that names no point). ``text`` is the status
    message ("point 2/5: U = 12 m/s …")."""

    stamp_ns: int
    index: int | None
    text: str = ""

    @property
    def time(self) -> float:
        """The start [s], as every reader of the stamp gets it."""
        return ns_to_seconds(self.stamp_ns)


@dataclass(frozen=True)
class ProgrammeHorizon:
    """Every programme mark stamped before ``horizon_ns`` has been sent."""

    horizon_ns: int


def _programme_array(stamp_ns: int, message: str, keys: Sequence[tuple[str, str]]) -> Any:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    status = DiagnosticStatus(level=DiagnosticStatus.OK, name=PROGRAMME_STATUS_NAME,
                              hardware_id="excitation", message=message)
    status.values = [KeyValue(key=k, value=v) for k, v in keys]
    msg = DiagnosticArray(status=[status])
    _fill_stamp(stamp_ns, msg.header.stamp)
    return msg


def programme_mark_message(mark: ProgrammeMark) -> Any:
    """A point start (keys ``point``, ``time`` [s] and ``stamp_ns``), stamped at the start."""
    return _programme_array(mark.stamp_ns, mark.text, [
        ("point", "" if mark.index is None else str(mark.index)),
        ("time", repr(mark.time)), ("stamp_ns", str(mark.stamp_ns))])


def programme_horizon_message(horizon_ns: int) -> Any:
    """The programme horizon (key ``horizon_ns``), on the same topic after the marks below it:
    an analyzer that follows the programme holds samples until they are below it."""
    return _programme_array(min(horizon_ns, seconds_to_ns(MAX_SAMPLE_TIME)), "horizon",
                            [("horizon_ns", str(horizon_ns))])


def decode_programme_status(status: Any) -> ProgrammeMark | ProgrammeHorizon:
    """One ``DiagnosticStatus`` of ``/excitation/programme`` (rclpy or rosbags).

    Raises
    ------
    SimulationError
        No ``time`` key (and no ``horizon_ns``), a time that is not finite within 0 … 1e6 s, a
        point that is not a non-negative integer, a horizon that is not an integer.
    """
    return decode_programme_keys({kv.key: kv.value for kv in status.values}, str(status.message))


def decode_programme_keys(keys: Mapping[str, str], message: str = ""
                          ) -> ProgrammeMark | ProgrammeHorizon:
    """:func:`decode_programme_status` of a status's key/value pairs and message."""
    try:
        if "horizon_ns" in keys:
            return ProgrammeHorizon(int(keys["horizon_ns"]))
        time = float(keys["time"])
        index = int(keys["point"]) if keys.get("point") not in (None, "") else None
    except KeyError as exc:
        raise SimulationError(f"no {exc.args[0]!r} key") from None
    except ValueError as exc:
        raise SimulationError(str(exc)) from None
    if not (math.isfinite(time) and 0.0 <= time <= MAX_SAMPLE_TIME):
        raise SimulationError(f"time {keys['time']!r} is not a time within "
                              f"0..{MAX_SAMPLE_TIME:g} s")
    if index is not None and index < 0:
        raise SimulationError(f"point {index} is negative")
    stamp = keys.get("stamp_ns", "")
    stamp_ns = int(stamp) if stamp.isdigit() and ns_to_seconds(int(stamp)) == time \
        else seconds_to_ns(time)
    return ProgrammeMark(stamp_ns, index, message)


# ------------------------------------------ /blade/measurement_blocks: Float64MultiArray
def block_layout(channels: Sequence[str], samples: int) -> list:
    """The MultiArrayLayout dims of a measurement block: [samples, 1 + channels], row-major."""
    from std_msgs.msg import MultiArrayDimension

    width = 1 + len(channels)
    return [MultiArrayDimension(label="samples", size=samples, stride=samples * width),
            MultiArrayDimension(label="|".join([BLOCK_TIME, *channels]), size=width,
                                stride=width)]


def block_message(channels: Sequence[str], stamps_ns: np.ndarray, values: np.ndarray) -> Any:
    """Samples [K] at integer-ns stamps with ``values`` [K, channels] as one block: column 0
    the stamp [s] (as :func:`~blade_sim.interface.ns_to_seconds` gives it), then the channels."""
    from std_msgs.msg import Float64MultiArray

    block = Float64MultiArray()
    block.layout.dim = block_layout(channels, int(np.asarray(stamps_ns).size))
    packed = array.array("d")
    packed.frombytes(np.ascontiguousarray(
        np.column_stack([stamps_to_seconds(stamps_ns), values]), dtype=np.float64).tobytes())
    block.data = packed
    return block


def block_rows(msg: Any) -> tuple[list[str], np.ndarray]:
    """(channel names, values[samples, 1 + channels]) of a measurement block
    (``std_msgs/Float64MultiArray``, an rclpy message live or a rosbags one offline); column 0
    is the stamp. Format: msg_docs/topics/blade_measurement_blocks.md.

    Raises
    ------
    ValueError
        A malformed block.
    """
    dims = msg.layout.dim
    if len(dims) != 2:
        raise ValueError(f"a measurement block needs 2 dims, got {len(dims)}")
    names = dims[1].label.split("|")
    if not names or names[0] != BLOCK_TIME or len(names) != dims[1].size:
        raise ValueError(f"bad block columns {dims[1].label!r}")
    data = np.asarray(msg.data, dtype=float)
    if data.size != dims[0].size * dims[1].size:
        raise ValueError(f"block holds {data.size} values, layout says "
                         f"{dims[0].size} x {dims[1].size}")
    return names[1:], data.reshape(dims[0].size, dims[1].size)


def check_samples(names: list[str], rows: np.ndarray) -> None:
    """Raise ValueError unless ``rows`` [K, 1 + channels] (column 0 the stamp [s]) are valid
    measurements: unique non-empty channel names, stamps finite within 0 … 1e6 s and strictly
    increasing, values finite. What a node receives is checked at the edge with this."""
    if not names or len(set(names)) != len(names) or not all(names):
        raise ValueError("channel names must be unique and non-empty")
    if rows.ndim != 2 or rows.shape[1] != 1 + len(names):
        raise ValueError(f"{rows.shape} values for {len(names)} channels")
    stamps = rows[:, 0]
    if not np.all(np.isfinite(stamps)) or np.any(stamps < 0) or np.any(stamps > MAX_SAMPLE_TIME):
        raise ValueError(f"a stamp is not a time within 0..{MAX_SAMPLE_TIME:g} s")
    if np.any(np.diff(stamps) <= 0):
        raise ValueError("stamps must increase")
    if not np.all(np.isfinite(rows[:, 1:])):
        raise ValueError("a value is NaN or infinite")
