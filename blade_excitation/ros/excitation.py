"""The ``excitation`` node: pitch-cam and shake-table command source and the test programme.

On sim time (``use_sim_time`` defaults to true) it publishes, every ``segment_period``, a
``trajectory_msgs/JointTrajectory`` segment that covers [now, now + ``lead_time``] with points
(position, velocity, acceleration) every ``point_spacing``; the simulator interpolates them, so
DDS jitter cannot distort the excitation. A pluck is a one-point message on joint ``root_pluck``.
With ``programme_file`` it steps through a test programme (blade_excitation.programme), setting
``/tunnel/airspeed_setpoint`` at each point. Interface: msg_docs/nodes/excitation.md.

Run: ``ros2 run blade_excitation excitation --ros-args -p type:=sine -p amplitude:=0.0175
-p frequency:=4.3``.
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from blade_sim.ros import interfaces as itf

from ..programme import (ExcitationSpec, ProgrammeError, TestProgramme, load_programme,
                         parse_excitation)

__all__ = ["ExcitationNode", "main"]

_SPEC_FLOATS = ("amplitude", "frequency", "f_start", "f_stop", "duration", "cycles",
                "step_duration", "start", "stop", "ramp")


class ExcitationNode(Node):
    """Publishes excitation segments ahead of time and runs the test programme."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("excitation", **kwargs)
        d = ParameterDescriptor
        self.declare_parameter("type", "none", d(description="none | sine | stepped_sine | "
                                                 "linear_sweep | log_sweep | burst | pluck"))
        self.declare_parameter("channel", "cam_pitch", d(description="cam_pitch | table_lateral"))
        for name in _SPEC_FLOATS:
            default = math.inf if name == "stop" else 0.0
            self.declare_parameter(name, default, d(
                description=f"excitation {name} (SI: rad or m, Hz, s; times from the node's "
                            "start or the programme point's start)"))
        self.declare_parameter("frequencies", [0.0], d(description="stepped sine frequencies [Hz]"))
        self.declare_parameter("programme_file", "", d(description="test programme YAML",
                                                       read_only=True))
        for name, default, text, low, high in (
                ("segment_period", 0.1, "seconds of sim time between segments", 0.005, 10.0),
                ("lead_time", 0.6, "each segment covers [now, now + lead_time] [s]", 0.01, 30.0),
                ("point_spacing", 0.002, "time between trajectory points [s]", 1e-4, 0.1),
                ("sample_rate", 1000.0, "simulator sample rate, for the Nyquist check [Hz]",
                 10.0, 20000.0)):
            self.declare_parameter(name, default, d(description=text, floating_point_range=[
                FloatingPointRange(from_value=low, to_value=high, step=0.0)]))
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self.pub_command = self.create_publisher(JointTrajectory, itf.EXCITATION_COMMAND,
                                                 itf.COMMAND_QOS)
        self.pub_setpoint = self.create_publisher(Float64, itf.AIRSPEED_SETPOINT, itf.COMMAND_QOS)
        self.pub_status = self.create_publisher(DiagnosticArray, itf.PROGRAMME_STATUS,
                                                itf.STATUS_QOS)
        self.programme: TestProgramme | None = None
        path = self.get_parameter("programme_file").value
        if path:
            self.programme = load_programme(path, nyquist=0.5 * self._p("sample_rate"))
            self.get_logger().info(f"programme {path}: {len(self.programme.points)} points, "
                                   f"{self.programme.duration:g} s")
        self.spec = self._spec_from_parameters()
        self._origin: float | None = None
        self._current_point = -1
        self._plucks_sent: set[tuple[int, float]] = set()
        self.finished = False
        self.timer = self.create_timer(self._p("segment_period"), self._tick)

    def _p(self, name: str):  # noqa: ANN202
        return self.get_parameter(name).value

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
            self._origin = self._now()
            self._plucks_sent.clear()
            self.get_logger().info(f"excitation {self.spec.type} from t = {self._origin:.3f} s")

    # ------------------------------------------------------------------ publishing
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _active(self, now: float) -> tuple[ExcitationSpec, float, int]:
        """(spec, origin, point index) in force at ``now``."""
        if self.programme is None:
            return self.spec, self._origin or 0.0, -1
        starts = self.programme.starts(self._origin or 0.0)
        index = max(0, int(np.searchsorted(starts, now, side="right")) - 1)
        return self.programme.points[index].excitation, starts[index], index

    def _tick(self) -> None:
        now = self._now()
        if self._origin is None:
            self._origin = now
        spec, origin, index = self._active(now)
        if self.programme is not None:
            end = self._origin + self.programme.duration
            if now >= end:
                if not self.finished:
                    self.finished = True
                    self.pub_setpoint.publish(Float64(data=0.0))
                    self._status(len(self.programme.points), "programme finished", now)
                    self.get_logger().info("programme finished; tunnel setpoint 0")
                return
            if index != self._current_point:
                self._current_point = index
                point = self.programme.points[index]
                self.pub_setpoint.publish(Float64(data=point.airspeed))
                self._status(index, f"point {index + 1}/{len(self.programme.points)}: "
                                    f"U = {point.airspeed:g} m/s, {spec.type}", now)
        horizon = now + self._p("lead_time")
        if spec.pluck is not None:
            t_pluck = origin + spec.start
            key = (index, t_pluck)
            if key not in self._plucks_sent and t_pluck <= horizon:
                self._plucks_sent.add(key)
                self._publish_points(itf.PLUCK_JOINT, np.array([max(t_pluck, now)]),
                                     np.array([spec.pluck]), None, None)
            return
        wave = spec.waveform(origin)
        if wave is None:
            return
        spacing = self._p("point_spacing")
        start = math.floor(now / spacing) * spacing
        times = start + spacing * np.arange(int(math.ceil((horizon - start) / spacing)) + 1)
        if self.programme is not None:  # a point's excitation ends with its dwell
            end = origin + self.programme.points[index].dwell
            x, dx, ddx = wave.evaluate(np.minimum(times, end))
            after = times > end
            dx, ddx = np.where(after, 0.0, dx), np.where(after, 0.0, ddx)
        else:
            x, dx, ddx = wave.evaluate(times)
        self._publish_points(spec.channel, times, x, dx, ddx)

    def _publish_points(self, joint: str, times: np.ndarray, x: np.ndarray,
                        dx: np.ndarray | None, ddx: np.ndarray | None) -> None:
        msg = JointTrajectory()
        itf.seconds_to_stamp(float(times[0]), msg.header.stamp)
        msg.header.frame_id = itf.FRAME_ID
        msg.joint_names = [joint]
        for i, t in enumerate(times):
            point = JointTrajectoryPoint(positions=[float(x[i])])
            if dx is not None:
                point.velocities = [float(dx[i])]
                point.accelerations = [float(ddx[i])]
            offset = int(round((t - times[0]) * 1e9))
            point.time_from_start = Duration(sec=offset // 1_000_000_000,
                                             nanosec=offset % 1_000_000_000)
            msg.points.append(point)
        self.pub_command.publish(msg)

    def _status(self, index: int, text: str, now: float) -> None:
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name="blade_excitation: programme",
                                  hardware_id="excitation", message=text)
        status.values = [KeyValue(key="point", value=str(index)),
                         KeyValue(key="time", value=f"{now:.6f}")]
        array = DiagnosticArray(status=[status])
        itf.seconds_to_stamp(now, array.header.stamp)
        self.pub_status.publish(array)


def main(args: list[str] | None = None) -> int:
    """``ros2 run blade_excitation excitation`` / ``blade-excitation``."""
    return itf.run_node(ExcitationNode, args, sim_time=True)


if __name__ == "__main__":
    raise SystemExit(main())
