"""The ``excitation`` node: pitch-cam and shake-table command source and the test programme.

A thin adapter around :class:`blade_excitation.schedule.CommandSchedule`: on sim time
(``use_sim_time`` defaults to true) it sends the rig, ahead of time, every command of the
programme (or of the waveform its parameters describe) stamped with the simulated time at which
it acts: tunnel setpoints, θ₀, plucks, the cam and table trajectories as segments, and at the
end a stop. All of it goes on ``/excitation/command`` (``trajectory_msgs/JointTrajectory``),
followed by the schedule horizon: every command stamped before it has been sent. The rig in
fast mode waits for the horizon, so it never runs ahead of its commands. Each point's start is
announced on ``/excitation/programme`` with its exact time. Interface:
msg_docs/nodes/excitation.md.

Run: ``ros2 run blade_excitation excitation --ros-args -p type:=sine -p amplitude:=0.0175
-p frequency:=4.3``.
"""

from __future__ import annotations

import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory

from blade_sim.rig import MAX_STAMP_NS, Command, Segment
from blade_sim.ros import interfaces as itf

from ..programme import (ExcitationSpec, ProgrammeError, TestProgramme, load_programme,
                         parse_excitation)
from blade_sim.wire import (ProgrammeMark, command_message, horizon_message,
                            programme_horizon_message, programme_mark_message, segment_message)

from ..schedule import CommandSchedule, ScheduledPoint

__all__ = ["ExcitationNode", "main"]

_SPEC_FLOATS = ("amplitude", "frequency", "f_start", "f_stop", "duration", "cycles",
                "step_duration", "start", "stop", "ramp")   # the order of _SPEC_FIELDS
#: Wall seconds between two top-ups of the schedule.
TICK_PERIOD = 0.02
#: A programme that starts "now" (``start_time`` -1) starts this long after the first reading
#: of the rig's clock [s of sim time], so that its first commands reach a rig running in real
#: time before their stamps (not late).
START_MARGIN = 0.25


#: The waveform fields: (name, default, description, low, high); times are from the node's
#: start (or the waveform's, or the programme point's).
_SPEC_FIELDS = (
    ("amplitude", 0.0, "waveform amplitude: cam pitch [rad] (rig limit 5 deg) or table "
     "displacement [m] (10 mm); a pluck's root-pitch disturbance [rad], may be negative",
     -0.3, 0.3),
    ("frequency", 0.0, "sine and burst frequency [Hz] (below Nyquist)", 0.0, 10000.0),
    ("f_start", 0.0, "sweep start frequency [Hz]", 0.0, 10000.0),
    ("f_stop", 0.0, "sweep end frequency [Hz]", 0.0, 10000.0),
    ("duration", 0.0, "sweep duration [s]", 0.0, 1e6),
    ("cycles", 0.0, "burst length in cycles", 0.0, 1e6),
    ("step_duration", 0.0, "stepped sine: time at each frequency [s]", 0.0, 1e6),
    ("start", 0.0, "waveform start (or the pluck's time) after the node's or the point's "
     "start [s]", 0.0, 1e6),
    ("stop", math.inf, "waveform stop after the node's or the point's start [s]; inf = never",
     0.0, math.inf),
    ("ramp", 0.0, "quintic on/off ramp of the waveform [s]", 0.0, 60.0),
)


class ExcitationNode(Node):
    """Sends the programme's stamped commands ahead of time, then the schedule horizon."""

    @staticmethod
    def declare_node_parameters(node: Node) -> None:
        """Every parameter of the node, with its description and range (also for --help)."""
        d = ParameterDescriptor

        def ranged(low: float, high: float) -> list[FloatingPointRange]:
            return [FloatingPointRange(from_value=low, to_value=high, step=0.0)]

        node.declare_parameter("type", "none", d(description="waveform: none | sine | "
                                                 "stepped_sine | linear_sweep | log_sweep | "
                                                 "burst | pluck"))
        node.declare_parameter("channel", "cam_pitch", d(
            description="what the waveform drives: cam_pitch (the pitch cam) | table_lateral "
                        "(the shake table)"))
        for name, default, text, low, high in _SPEC_FIELDS:
            node.declare_parameter(name, default, d(description=text,
                                                    floating_point_range=ranged(low, high)))
        node.declare_parameter("frequencies", [0.0], d(
            description="stepped sine frequencies [Hz], one after another"))
        node.declare_parameter("programme_file", "", d(
            description="test programme YAML (points of airspeed, dwell, excitation); empty: "
                        "the waveform of the parameters", read_only=True))
        node.declare_parameter("programme_id", "", d(
            description="the identity every command carries (header.frame_id "
                        "blade_root;programme=<id>), so that a rig bound to it (the simulator's "
                        "programme_id) ignores any other programme; empty: the programme "
                        "file's name and a hash of its text (of the waveform for none)",
            read_only=True))
        node.declare_parameter("stop_at_end", False, d(
            description="end the programme with rig_stop (the rig ramps the tunnel down and "
                        "ends the run) instead of a setpoint of 0", read_only=True))
        for name, default, text, low, high in (
                ("start_time", -1.0, "sim time at which the programme (or waveform) starts [s]; "
                 f"-1 = now: {START_MARGIN:g} s after the first reading of the rig's clock",
                 -1.0, 1e6),
                ("segment_period", 0.1, "sim seconds covered by one trajectory segment", 0.005,
                 10.0),
                ("lead_time", 2.0, "how far ahead of its clock the schedule is sent [s]", 0.01,
                 60.0),
                ("point_spacing", 0.002, "time between trajectory points [s]", 1e-4, 0.1),
                ("max_clock_jump", 30.0, "a clock that leaps further than this between two "
                 "ticks (or goes back) once the programme runs is ignored, with a warning: a "
                 "second /clock source must not end the programme [s]", 0.1, 1e6),
                ("sample_rate", 1000.0, "simulator sample rate, for the Nyquist check [Hz]",
                 10.0, 20000.0)):
            node.declare_parameter(name, default, d(
                description=text, read_only=name in ("start_time", "segment_period",
                                                     "point_spacing"),
                floating_point_range=ranged(low, high)))
        node.declare_parameter("wait_for_subscribers", 0, d(
            description="send nothing until this many subscribers have matched "
                        "excitation/command (e.g. 2: the simulator and a recorder)",
            read_only=True, integer_range=[IntegerRange(from_value=0, to_value=100, step=1)]))

    def __init__(self, **kwargs: object) -> None:
        super().__init__("excitation", **kwargs)
        self.declare_node_parameters(self)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self.pub_command = self.create_publisher(JointTrajectory, itf.EXCITATION_COMMAND,
                                                 itf.COMMAND_QOS)
        self.pub_status = self.create_publisher(DiagnosticArray, itf.PROGRAMME_STATUS,
                                                itf.PROGRAMME_QOS)
        self.programme: TestProgramme | None = None
        path = self.get_parameter("programme_file").value
        if path:
            self.programme = load_programme(path, nyquist=0.5 * self._p("sample_rate"))
            self.get_logger().info(f"programme {path}: {len(self.programme.points)} points, "
                                   f"{self.programme.duration:g} s")
        self.spec = self._spec_from_parameters()
        self.programme_id = str(self._p("programme_id")) or _default_programme_id(path, self.spec)
        self.get_logger().info(
            f"{'programme ' + path if path else 'waveform ' + self.spec.type}: stamped commands "
            f"on {self.pub_command.topic_name}, {self._p('lead_time'):g} s ahead of the clock "
            f"(programme {self.programme_id})")
        self.schedule: CommandSchedule | None = None
        self.sent_until_ns = 0          # the horizon published so far
        self.finished = False           # the whole programme has been sent
        self._ready_at = False
        self._clock_ns: int | None = None   # the last plausible clock reading
        self.clock_readings = 0               # clock readings a tick has judged
        self.clock_readings_ignored = 0
        self._clock_heard = not self._p("use_sim_time")   # (sim time: not before /clock)
        if not self._clock_heard:
            from rosgraph_msgs.msg import Clock as ClockMessage

            self.create_subscription(ClockMessage, itf.CLOCK, self._on_clock, itf.CLOCK_QOS)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = self.create_timer(TICK_PERIOD, self._tick, clock=self._steady)

    def _p(self, name: str):
        return self.get_parameter(name).value

    def _on_clock(self, _msg: object) -> None:
        self._clock_heard = True

    # ------------------------------------------------------------------ parameters
    def _spec_from_parameters(self, changes: dict[str, object] | None = None) -> ExcitationSpec:
        values: dict[str, object] = {"type": self._p("type"), "channel": self._p("channel")}
        for name in _SPEC_FLOATS:
            values[name] = self._p(name)
        values["frequencies"] = list(self._p("frequencies"))
        values.update(changes or {})
        kind = values["type"]
        relevant = {"sine": {"amplitude", "frequency", "start", "stop", "ramp"},
                    "burst": {"amplitude", "frequency", "cycles", "start"},
                    "linear_sweep": {"amplitude", "f_start", "f_stop", "duration", "start", "ramp"},
                    "log_sweep": {"amplitude", "f_start", "f_stop", "duration", "start", "ramp"},
                    "stepped_sine": {"amplitude", "frequencies", "step_duration", "start", "ramp"},
                    "pluck": {"amplitude", "start"}, "none": set()}.get(str(kind), set())
        spec = {k: v for k, v in values.items() if k in relevant or k in ("type", "channel")}
        return parse_excitation(spec, "parameters", nyquist=0.5 * self._p("sample_rate"))

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in (*_SPEC_FLOATS, "type", "channel",
                                                                 "frequencies")}
        if changes:
            if "frequencies" in changes:
                changes["frequencies"] = list(changes["frequencies"])
            try:
                self._spec_from_parameters(changes)
            except (ProgrammeError, ValueError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        if any(p.name in (*_SPEC_FLOATS, "type", "channel", "frequencies") for p in params):
            self.spec = self._spec_from_parameters()
            if self.programme is None and self.schedule is not None:
                # a live change: the new waveform from now on (rounded up to a trajectory
                # point), replacing what was sent ahead for the old one
                spacing = self.schedule.spacing_ns
                origin = -(-self._now_ns() // spacing) * spacing
                self.schedule = self._make_schedule(origin)
                self.sent_until_ns = origin
                self.get_logger().info(f"excitation {self.spec.type} from t = {origin * 1e-9:.3f} s")

    # ------------------------------------------------------------------ schedule
    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _make_schedule(self, origin_ns: int) -> CommandSchedule:
        spacing = itf.seconds_to_ns(self._p("point_spacing"))
        segment = max(spacing, itf.seconds_to_ns(self._p("segment_period")))
        if self.programme is not None:
            return CommandSchedule.from_programme(self.programme, origin_ns, spacing_ns=spacing,
                                                  segment_ns=segment,
                                                  stop_at_end=self._p("stop_at_end"))
        used = self.schedule.channels if self.schedule is not None else ()
        return CommandSchedule([ScheduledPoint(origin_ns, None, self.spec)], origin_ns,
                               spacing_ns=spacing, segment_ns=segment, channels=used)

    def _ready(self) -> bool:
        """Subscribers matched (no settling needed: the command topic is transient local, so a
        reader whose side of the match completes a moment later still gets every command)."""
        if not self._ready_at:
            if self.pub_command.get_subscription_count() < self._p("wait_for_subscribers"):
                return False
            self._ready_at = True
        return True

    def _tick(self) -> None:
        if self.finished or not self._ready():
            return
        now = self._now_ns()
        if not self._plausible(now):
            return
        if self.schedule is None:
            start = self._p("start_time")
            if start < 0 and not self._clock_heard:
                return                  # "now" is the rig's time: wait until it is known
            if start < 0:
                spacing = itf.seconds_to_ns(self._p("point_spacing"))
                soon = now + itf.seconds_to_ns(START_MARGIN)
                origin = -(-soon // spacing) * spacing
            else:
                origin = itf.seconds_to_ns(start)
            self.schedule = self._make_schedule(origin)
            self.sent_until_ns = origin
            if self.programme is not None:
                self.get_logger().info(f"programme starts at t = {origin * 1e-9:.3f} s")
        target = self.schedule.horizon_after(now + itf.seconds_to_ns(self._p("lead_time")))
        complete = self.schedule.complete_ns
        if target <= self.sent_until_ns and (complete is None or target < complete):
            return
        self._send(self.sent_until_ns, target)
        if complete is not None and target >= complete:
            self.finished = True
            target = MAX_STAMP_NS       # everything has been sent: the rig may run freely
            self.get_logger().info("programme sent to its end")
        self.sent_until_ns = target
        self._publish_horizon(target)
        self._publish_programme_horizon(target)

    def _plausible(self, now_ns: int) -> bool:
        """Whether a clock reading continues the clock this programme runs on: not backwards,
        not a leap beyond ``max_clock_jump`` (nor past what the horizon lets a waiting rig
        reach). Another node publishing /clock (a replay, a second simulator) would otherwise
        send the programme to its end at once."""
        self.clock_readings += 1
        last = self._clock_ns
        if last is None or self.schedule is None:
            self._clock_ns = now_ns
            return True
        leap = now_ns - last
        if 0 <= leap <= itf.seconds_to_ns(self._p("max_clock_jump")):
            self._clock_ns = now_ns
            return True
        self.clock_readings_ignored += 1
        self.get_logger().warning(
            f"ignored a clock reading of t = {now_ns * 1e-9:.3f} s after t = {last * 1e-9:.3f} s "
            "(a second /clock source? the programme follows the first)",
            throttle_duration_sec=5.0)
        return False

    def _send(self, start_ns: int, end_ns: int) -> None:
        """Every item stamped in [start_ns, end_ns), in stamp order, then the programme marks."""
        assert self.schedule is not None
        items: list[tuple[Any, int, object]] = []   # (stamp, order, item): all stamped
        items += [(c.stamp_ns, 1, c) for c in self.schedule.commands(start_ns, end_ns)]
        items += [(s.start_ns, 0, s) for s in self.schedule.segments(start_ns, end_ns)]
        for _stamp, _order, item in sorted(items, key=lambda i: (i[0], i[1])):
            if isinstance(item, Segment):
                self._publish_segment(item)
            else:
                self._publish_command(item)
        for mark in self.schedule.marks(start_ns, end_ns):
            self._publish_mark(mark)

    # ------------------------------------------------------------------ messages
    def _publish_segment(self, segment: Segment) -> None:
        self.pub_command.publish(segment_message(segment, self.programme_id))

    def _publish_command(self, command: Command) -> None:
        self.pub_command.publish(command_message(command, self.programme_id))

    def _publish_horizon(self, horizon_ns: int) -> None:
        self.pub_command.publish(horizon_message(horizon_ns, self.programme_id))

    def _publish_programme_horizon(self, horizon_ns: int) -> None:
        """After the marks up to ``horizon_ns``, on the same topic (so after them in order)."""
        self.pub_status.publish(programme_horizon_message(horizon_ns))

    def _publish_mark(self, mark: ProgrammeMark) -> None:
        self.pub_status.publish(programme_mark_message(mark))


def _default_programme_id(path: str, spec: object) -> str:
    """``<file stem>-<8 hex of its text's SHA-256>``, or ``<waveform>-<8 hex of its spec>``."""
    import hashlib
    from pathlib import Path

    if path:
        text = Path(path).read_bytes()
        return f"{Path(path).stem}-{hashlib.sha256(text).hexdigest()[:8]}"
    kind = getattr(spec, "type", "waveform")
    return f"{kind}-{hashlib.sha256(repr(spec).encode()).hexdigest()[:8]}"


def main(args: list[str] | None = None) -> int:
    """``ros2 run blade_excitation excitation`` / ``blade-excitation``."""
    return itf.run_node(ExcitationNode, args, sim_time=True, package="blade_excitation",
                        executable="excitation")


if __name__ == "__main__":
    raise SystemExit(main())
