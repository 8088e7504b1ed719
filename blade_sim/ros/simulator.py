"""The ``simulator`` node: the rig (blade, root, tunnel, instruments) as a ROS 2 node.

It owns time. A wall-clock timer ticks at ``tick_rate``; each tick integrates the core model on
the exact sample grid up to the paced target time (``rate_factor`` × wall time; 0 = unpaced) and
publishes every new sample, stamped with its simulated time, plus ``/clock``. Interface:
msg_docs/nodes/simulator.md and the topic pages.

Run: ``ros2 run blade_sim simulator --ros-args -p airspeed:=15.0`` (or the ``blade-simulator``
console script).
"""

from __future__ import annotations

import array
import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from .. import BladeSystem, DivergenceLimits, Excitation, Integrator, OperatingPoint, load_blade
from ..commands import CommandBuffer
from ..errors import BladeSimError
from ..tunnel import MAX_AIRSPEED, Tunnel, check_airspeed
from . import interfaces as itf

__all__ = ["SimulatorNode", "main"]

#: Most samples published in one tick (kept below the measurement QoS depth).
MAX_SAMPLES_PER_TICK = 100
#: The same when only blocks are published (one message per tick, whatever its size).
MAX_BLOCK_SAMPLES_PER_TICK = 2000
#: Fraction of a tick period the simulator may spend integrating and publishing. The rest is
#: left to the subscribers: in one process (one executor, one GIL) a simulator that is always
#: behind would otherwise run on every executor iteration and starve them (their histories
#: overflow and samples are lost); when the cap binds, the simulator falls behind the pace
#: instead (the achieved real-time factor drops, nothing is lost).
TICK_DUTY = 0.5
#: Wall seconds between "subscribers matched" and the first sample (wait_for_subscribers).
MATCH_SETTLE_TIME = 0.5


def _float(name: str, default: float, description: str, low: float, high: float, *,
           read_only: bool = False) -> tuple[str, float, ParameterDescriptor]:
    return name, float(default), ParameterDescriptor(
        description=description, read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=float(low), to_value=float(high),
                                                 step=0.0)])


class SimulatorNode(Node):
    """Simulated Tang-Dowell rig publishing measurements on an exact sample grid."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("simulator", **kwargs)
        desc = ParameterDescriptor
        self.declare_parameter("blade_file", "model_II", desc(
            description="blade YAML file or shipped model name", read_only=True))
        self.declare_parameter("root_condition", "", desc(
            description="clamped or spring; empty keeps the blade file's", read_only=True))
        for name, default, d in (
                _float("airspeed", 0.0, "tunnel airspeed setpoint [m/s] (live)", 0.0, MAX_AIRSPEED),
                _float("airspeed_ramp_rate", 2.0, "tunnel ramp rate [m/s^2] (live)", 0.01, 50.0),
                _float("setting_angle", 0.0, "root setting theta_0 [rad] (live)", -0.5, 0.5),
                _float("freeplay_half_width", -1.0,
                       "freeplay half-width [rad]; -1 keeps the blade file's", -1.0, 0.5,
                       read_only=True),
                _float("sample_rate", 1000.0, "output sample rate [Hz]", 10.0, 20000.0,
                       read_only=True),
                _float("tick_rate", 50.0, "publishing ticks per wall second [Hz]: 50 for "
                       "throughput, 200 for latency (p99 21 -> 6 ms at 1x)", 1.0, 1000.0,
                       read_only=True),
                _float("rate_factor", 1.0,
                       "simulated seconds per wall second; 0 = unpaced (as fast as possible)",
                       0.0, 1000.0),
                _float("initial_root_pitch", 0.0, "pluck phi_r(0) at start [rad]", -0.3, 0.3,
                       read_only=True),
                _float("start_delay", 0.0, "wall seconds to wait before the first sample (lets "
                       "recorders and analyzers subscribe first)", 0.0, 60.0, read_only=True),
                _float("noise_angle", 0.0, "sensor noise std of angle channels [rad] (live)",
                       0.0, 0.1),
                _float("noise_deflection", 0.0, "sensor noise std of deflections [m] (live)",
                       0.0, 0.1),
                _float("noise_strain", 0.0, "sensor noise std of strains [-] (live)", 0.0, 0.01),
                _float("limit_twist", 0.7, "safety limit on the absolute tip or root twist [rad]",
                       0.01, 1.5, read_only=True),
                _float("limit_tip_deflection", 0.25, "safety limit on the tip deflection [m]",
                       0.001, 1.0, read_only=True)):
            self.declare_parameter(name, default, d)
        self.declare_parameter("publish_samples", True, desc(
            description="publish one sensor_msgs/JointState per sample on /blade/measurements",
            read_only=True))
        self.declare_parameter("publish_blocks", True, desc(
            description="publish each tick's samples as one Float64MultiArray on "
                        "/blade/measurement_blocks (for high rates)", read_only=True))
        self.declare_parameter("geometric_nonlinearity", True, desc(
            description="type 1 (true) or type 0 (false)", read_only=True))
        self.declare_parameter("stall", True, desc(
            description="ONERA stall equations on (Case B) or attached flow only", read_only=True))
        for name, text in (("modes", "N per direction; 0 keeps the blade file's"),
                           ("strips", "NN aerodynamic strips; 0 keeps the blade file's")):
            self.declare_parameter(name, 0, desc(description=text, read_only=True, integer_range=[
                IntegerRange(from_value=0, to_value=64, step=1)]))
        self.declare_parameter("noise_seed", 0, desc(description="sensor noise seed",
                                                     read_only=True))
        self.declare_parameter("wait_for_subscribers", 0, desc(
            description="do not start until this many subscribers have matched "
                        "/blade/measurements and /blade/measurement_blocks (e.g. 1 for a "
                        "recorder)", read_only=True,
            integer_range=[IntegerRange(from_value=0, to_value=100, step=1)]))
        self._excitation_latched = False
        self._started = False
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        p = self._param
        overrides = {}
        if p("root_condition"):
            overrides["root.condition"] = p("root_condition")
        if p("freeplay_half_width") >= 0.0:
            overrides["root.freeplay_half_width"] = p("freeplay_half_width")
        if p("modes"):
            overrides["discretisation.modes"] = p("modes")
        if p("strips"):
            overrides["discretisation.strips"] = p("strips")
        self.model = load_blade(p("blade_file"), overrides)
        self.cam = CommandBuffer("cam_pitch")
        self.table = CommandBuffer("table_lateral")
        has_spring = self.model.root.condition == "spring"
        self.system = BladeSystem(
            self.model,
            OperatingPoint(airspeed=0.0, setting_angle=p("setting_angle"),
                           geometric_nonlinearity=p("geometric_nonlinearity"), stall=p("stall")),
            Excitation(pitch=self.cam if has_spring else None, lateral=self.table))
        self.sample_rate = p("sample_rate")
        # the tunnel starts at its initial setpoint and ramps only on later changes
        self.tunnel = Tunnel(p("airspeed"), p("airspeed"), p("airspeed_ramp_rate"))
        self.limits = DivergenceLimits(p("limit_tip_deflection"), p("limit_twist"))
        initial = (self.system.pluck_state(p("initial_root_pitch"))
                   if has_spring and p("initial_root_pitch") else None)
        self.integrator = Integrator(self.system, sample_rate=self.sample_rate,
                                     initial_state=initial, limits=self.limits)
        self._prime_kernel()
        self._plucks: list[tuple[float, float]] = []
        self._rng = np.random.default_rng(int(p("noise_seed")))
        self.channels = [*self.system.output_channels, "cam_pitch", "table_acceleration", "airspeed"]
        self._noise_class = np.array([self._channel_class(c) for c in self.channels])
        self.divergences = 0
        self.samples_published = 0
        self._excitation_latched = False

        self.pub_measurements = self.create_publisher(JointState, itf.MEASUREMENTS,
                                                      itf.MEASUREMENT_QOS)
        self.pub_blocks = self.create_publisher(Float64MultiArray, itf.MEASUREMENT_BLOCKS,
                                                itf.BLOCK_QOS)
        self._publish_samples = bool(p("publish_samples"))
        self._publish_blocks = bool(p("publish_blocks"))
        self.pub_clock = self.create_publisher(Clock, itf.CLOCK, itf.CLOCK_QOS)
        self.pub_airspeed = self.create_publisher(Float64, itf.AIRSPEED, itf.STATUS_QOS)
        self.pub_events = self.create_publisher(DiagnosticArray, itf.EVENTS, itf.STATUS_QOS)
        self.create_subscription(Float64, itf.AIRSPEED_SETPOINT, self._on_setpoint, itf.COMMAND_QOS)
        self.create_subscription(JointTrajectory, itf.EXCITATION_COMMAND, self._on_command,
                                 itf.COMMAND_QOS)
        self._wall_start = time.monotonic() + p("start_delay")
        self._sim_start = self.integrator.time
        self._publish_clock(self.integrator.time)
        self._tick_period = 1.0 / p("tick_rate")
        self._cost_per_sample = 2e-5   # wall s per sample, learned (exponential average)
        self.timer = self.create_timer(self._tick_period, self._tick)
        self.get_logger().info(
            f"{self.model.name}: N={self.model.discretisation.modes}, "
            f"NN={self.model.discretisation.strips}, {self.sample_rate:g} Hz, rate factor "
            f"{p('rate_factor'):g}, {len(self.channels)} channels on {itf.MEASUREMENTS}")

    # ------------------------------------------------------------------ parameters
    def _param(self, name: str):  # noqa: ANN202
        return self.get_parameter(name).value

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        for prm in params:
            if prm.name == "airspeed":
                try:
                    check_airspeed(prm.value)
                except BladeSimError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
            if prm.name == "use_sim_time" and prm.value:
                return SetParametersResult(
                    successful=False, reason="the simulator owns time (it publishes /clock); "
                    "run it with use_sim_time false")
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        for prm in params:
            if prm.name == "airspeed":
                if prm.value > 0.0 and self._excitation_latched:
                    self._excitation_latched = False
                    self.get_logger().info("safety latch released by a new airspeed setpoint")
                self.tunnel.set(prm.value)
                self.get_logger().info(f"airspeed setpoint {prm.value:g} m/s")
            elif prm.name == "airspeed_ramp_rate":
                self.tunnel.ramp_rate = prm.value
            elif prm.name == "setting_angle":
                self.system.setting_angle = prm.value
            elif prm.name == "rate_factor":
                self._wall_start, self._sim_start = time.monotonic(), self.integrator.time

    # ------------------------------------------------------------------ inputs
    def _on_setpoint(self, msg: Float64) -> None:
        if msg.data == self.tunnel.setpoint:
            return
        try:
            self.tunnel.set(msg.data)
        except BladeSimError as exc:
            self.get_logger().error(f"rejected airspeed setpoint: {exc}")
            return
        # keep the parameter in step with the setpoint (as `ros2 param get` shows it)
        self.set_parameters([Parameter("airspeed", value=float(msg.data))])

    def _on_command(self, msg: JointTrajectory) -> None:
        if self._excitation_latched:
            self.get_logger().warn("excitation command ignored: safety stop latched until a new "
                                   "airspeed setpoint", throttle_duration_sec=5.0)
            return
        unknown = [j for j in msg.joint_names if j not in itf.COMMAND_JOINTS]
        if unknown:
            self.get_logger().error(f"rejected command: unknown joint names {unknown}; "
                                    f"expected a subset of {list(itf.COMMAND_JOINTS)}")
            return
        t0 = itf.stamp_to_seconds(msg.header.stamp)
        times = np.array([t0 + p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                          for p in msg.points])
        try:
            for j, joint in enumerate(msg.joint_names):
                pos = [p.positions[j] for p in msg.points]
                if joint == itf.PLUCK_JOINT:
                    if not np.all(np.isfinite(pos)):
                        raise BladeSimError("root_pluck: a position is NaN or infinite")
                    self._plucks.extend(zip(times.tolist(), pos))
                    continue
                vel = [p.velocities[j] if len(p.velocities) > j else 0.0 for p in msg.points]
                acc = [p.accelerations[j] if len(p.accelerations) > j else 0.0 for p in msg.points]
                (self.cam if joint == itf.CAM_JOINT else self.table).add(times, pos, vel, acc)
        except (BladeSimError, IndexError) as exc:
            self.get_logger().error(f"rejected command segment: {exc}")

    def _prime_kernel(self) -> None:
        """Load the compiled kernel now, on a throw-away integrator, not in the first tick.

        The first call of a numba kernel in a process loads it from the on-disk cache (~0.2 s);
        in the first tick that delayed the first samples by 0.2 s and, through the learned
        cost per sample, capped the next ~30 ticks (measured in benchmarks/bench_soak.py)."""
        try:
            Integrator(self.system, sample_rate=self.sample_rate,
                       initial_state=self.integrator.y.copy(),
                       limits=self.limits).advance(1)
        except Exception as exc:  # noqa: BLE001  (a failure here shows again in the first tick)
            self.get_logger().debug(f"kernel priming failed: {exc}")

    # ------------------------------------------------------------------ the tick
    def _tick(self) -> None:
        if time.monotonic() < self._wall_start:
            return
        if not self._started:
            wanted = self._param("wait_for_subscribers")
            if (self.pub_measurements.get_subscription_count()
                    + self.pub_blocks.get_subscription_count()) < wanted:
                return
            self._started = True
            # The writer sees a reader before that reader has matched the writer, and a volatile
            # reader drops samples from writers it does not know yet: let matching settle.
            settle = MATCH_SETTLE_TIME if wanted else 0.0
            self._wall_start = time.monotonic() + settle  # pacing starts with the first sample
            if wanted:
                self.get_logger().info(f"{wanted} subscriber(s) matched; starting in {settle:g} s")
            return
        rate = self._param("rate_factor")
        now = self.integrator.time
        most = MAX_SAMPLES_PER_TICK if self._publish_samples else MAX_BLOCK_SAMPLES_PER_TICK
        cap = max(1, min(most, int(TICK_DUTY * self._tick_period / self._cost_per_sample)))
        if rate == 0.0:
            samples = cap
        else:
            target = self._sim_start + (time.monotonic() - self._wall_start) * rate
            samples = min(cap, int(math.floor((target - now) * self.sample_rate + 1e-9)))
            if samples <= 0:
                return
            if samples == cap:  # falling behind: do not try to catch up later
                self._wall_start, self._sim_start = time.monotonic(), now + samples / self.sample_rate
        work_start = time.monotonic()
        speed = self.tunnel.advance(samples / self.sample_rate)
        self.system.airspeed = speed
        times, outputs, excitation = self._advance(samples)
        self._publish(times, outputs, excitation, speed)
        cost = (time.monotonic() - work_start) / samples
        self._cost_per_sample = 0.8 * self._cost_per_sample + 0.2 * cost
        self.cam.prune(self.integrator.time - 1.0)
        self.table.prune(self.integrator.time - 1.0)

    def _advance(self, samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Integrate ``samples`` grid points, applying plucks and handling divergence."""
        parts_t, parts_o, parts_e = [], [], []
        remaining = samples
        while remaining > 0:
            chunk = remaining
            due = [p for p in self._plucks if p[0] <= self.integrator.time + 1e-12]
            for pluck in due:
                self._plucks.remove(pluck)
                if self.system.structure.spring is not None:
                    self.integrator.y = self.integrator.y + self.system.pluck_state(pluck[1])
            future = [p[0] for p in self._plucks]
            if future:
                steps = int(math.ceil((min(future) - self.integrator.time) * self.sample_rate - 1e-9))
                chunk = max(1, min(chunk, steps))
            t, out, exc, _ = self.integrator.advance(chunk)
            parts_t.append(t)
            parts_o.append(out)
            parts_e.append(exc)
            remaining -= t.size
            if self.integrator.diverged:
                self._on_divergence()
        return np.concatenate(parts_t), np.vstack(parts_o), np.vstack(parts_e)

    def _on_divergence(self) -> None:
        """Safety interlock: report, stop the excitation, ramp the tunnel down, restart at rest."""
        self.divergences += 1
        reason = self.integrator.message
        t = self.integrator.time
        self.get_logger().error(f"safety stop at t = {t:.3f} s: {reason}")
        self.tunnel.set(0.0)
        self.set_parameters([Parameter("airspeed", value=0.0)])
        for buffer in (self.cam, self.table):  # stop the cam and the table where they are
            buffer.add([t + 1e-9], [buffer(t)[0]])
        self._plucks.clear()
        self._excitation_latched = True
        event = DiagnosticStatus(level=DiagnosticStatus.ERROR, name="blade_sim: safety",
                                 hardware_id="simulator", message=f"divergence: {reason}")
        event.values = [KeyValue(key="time", value=f"{t:.6f}"),
                        KeyValue(key="airspeed", value=f"{self.system.airspeed:.6g}"),
                        KeyValue(key="action", value="excitation stopped, tunnel ramping to 0, "
                                 "blade restarted at rest")]
        array = DiagnosticArray(status=[event])
        itf.seconds_to_stamp(t, array.header.stamp)
        self.pub_events.publish(array)
        self.integrator = Integrator(self.system, sample_rate=self.sample_rate,
                                     start_time=t, limits=self.limits)

    # ------------------------------------------------------------------ outputs
    @staticmethod
    def _channel_class(name: str) -> int:
        if name.startswith("strain"):
            return 2
        if name in ("tip_lag", "tip_flap"):
            return 1
        if name.endswith("twist") or name in ("root_pitch", "cam_pitch"):
            return 0
        return -1

    def _publish(self, times: np.ndarray, outputs: np.ndarray, excitation: np.ndarray,
                 speed: float) -> None:
        if times.size == 0:
            return
        values = np.column_stack([outputs, excitation[:, 0], excitation[:, 2],
                                  np.full(times.size, speed)])
        noise = np.array([self._param("noise_angle"), self._param("noise_deflection"),
                          self._param("noise_strain")])
        if np.any(noise > 0):
            std = np.where(self._noise_class >= 0, noise[np.maximum(self._noise_class, 0)], 0.0)
            values = values + self._rng.normal(size=values.shape) * std
        if self._publish_samples:
            for t, row in zip(times, values):
                msg = JointState()
                itf.seconds_to_stamp(float(t), msg.header.stamp)
                msg.header.frame_id = itf.FRAME_ID
                msg.name = self.channels
                msg.position = row.tolist()
                self.pub_measurements.publish(msg)
        if self._publish_blocks:
            block = Float64MultiArray()
            block.layout.dim = itf.block_layout(self.channels, times.size)
            packed = array.array("d")
            packed.frombytes(np.ascontiguousarray(
                np.column_stack([itf.ns_seconds(times), values]), dtype=np.float64).tobytes())
            block.data = packed
            self.pub_blocks.publish(block)
        self.samples_published += times.size
        self._publish_clock(float(times[-1]))
        self.pub_airspeed.publish(Float64(data=float(speed)))

    def _publish_clock(self, t: float) -> None:
        msg = Clock()
        itf.seconds_to_stamp(t, msg.clock)
        self.pub_clock.publish(msg)


def main(args: list[str] | None = None) -> int:
    """``ros2 run blade_sim simulator`` / ``blade-simulator``."""
    return itf.run_node(SimulatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
