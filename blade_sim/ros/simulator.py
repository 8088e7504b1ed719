"""The ``simulator`` node: the rig (blade, root, tunnel, instruments) as a ROS 2 node.

A thin adapter around :class:`blade_sim.rig.Rig`, which holds all of the physics (integrator,
tunnel, instruments, noise, safety interlock, the schedule of stamped commands). This node only
declares the parameters, converts messages to rig commands and samples to messages, and paces
the rig: a wall-clock timer ticks at ``tick_rate``; each tick advances the rig on its exact
sample grid up to the paced target time (``rate_factor`` × wall time; 0 = unpaced) and
publishes every new sample stamped with its simulated time, plus ``/clock``.

In fast and unpaced modes with ``wait_for_horizon`` it never integrates past the schedule
horizon of its command source (it waits instead), so no command is ever late and a run is the
same experiment at any pace. In real time (``rate_factor`` ≤ 1) it keeps pace, and a command
that arrives after its stamp is applied at the next sample and reported as late on
``/blade/events``. Interface: msg_docs/nodes/simulator.md and the topic pages.

Run: ``ros2 run blade_sim simulator --ros-args -p airspeed:=15.0`` (or the ``blade-simulator``
console script).
"""

from __future__ import annotations

import json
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
from std_msgs.msg import Float64, Float64MultiArray, Header
from trajectory_msgs.msg import JointTrajectory

from ..errors import BladeSimError, shorten
from ..params import shipped_blade_path
from ..rig import (NOISE, RAMP_RATE, Command, NoiseLevels, Rig, RigEvent,
                   rig_config_from_parameters)
from .. import wire
from ..tunnel import MAX_AIRSPEED, check_airspeed
from . import interfaces as itf

__all__ = ["SimulatorNode", "main"]

#: Most samples published in one tick (kept below the measurement QoS depth).
MAX_SAMPLES_PER_TICK = 100
#: The same when only blocks are published.
MAX_BLOCK_SAMPLES_PER_TICK = 2000
#: Samples integrated per step of a tick (a tick takes steps until its target or its wall
#: budget, TICK_DUTY, is reached).
CHUNK_SAMPLES = 100
#: Fraction of a tick period the simulator may spend integrating and publishing. The rest is
#: left to the subscribers: in one process (one executor, one GIL) a simulator that is always
#: behind would otherwise run on every executor iteration and starve them (their histories
#: overflow and samples are lost); when the budget binds, the simulator falls behind the pace
#: and catches up in the next ticks (nothing is lost; the lag is reported). 0.5 lost 2 blocks
#: of 1 600 unpaced once the recorder also expanded the blocks; 0.45 was lossless
#: (bench_nodes.py).
TICK_DUTY = 0.45
#: Wall seconds between "subscribers matched" and the first sample (wait_for_subscribers).
MATCH_SETTLE_TIME = 0.5
_LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN,
           "error": DiagnosticStatus.ERROR}
#: Parameters that reach the rig as commands when changed live.
_LIVE = ("airspeed", "airspeed_ramp_rate", "setting_angle", "noise_angle", "noise_deflection",
         "noise_strain")


def _float(name: str, default: float, description: str, low: float, high: float, *,
           read_only: bool = False) -> tuple[str, float, ParameterDescriptor]:
    return name, float(default), ParameterDescriptor(
        description=description, read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=float(low), to_value=float(high),
                                                 step=0.0)])


def _int(name: str, default: int, description: str, low: int, high: int
         ) -> tuple[str, int, ParameterDescriptor]:
    return name, int(default), ParameterDescriptor(
        description=description, read_only=True,
        integer_range=[IntegerRange(from_value=low, to_value=high, step=1)])


class SimulatorNode(Node):
    """Simulated Tang-Dowell rig publishing measurements on an exact sample grid."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("simulator", **kwargs)
        self.declare_node_parameters(self)
        if self.get_parameter("use_sim_time").value:
            raise ValueError("use_sim_time must be false: the simulator owns time (it "
                             "publishes /clock)")
        self._syncing = False
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        p = self._param
        self.parameters = {name: self._param(name) for name in self._rig_parameters}
        self.rig = Rig(rig_config_from_parameters(self.parameters))
        self._prime_kernel()
        self.model = self.rig.config.model
        self.sample_rate = self.rig.fs
        self.channels = list(self.rig.channels)
        self.samples_published = 0          # on /blade/measurements, else in blocks
        self.blocks_published = 0
        self.block_samples_published = 0    # rows of the published blocks
        self.horizon_ns: int | None = None
        self.horizon_waits = 0
        self.rejected_messages = 0          # command messages refused (malformed, out of range)
        self.foreign_commands = 0           # command messages of another programme, ignored
        self.ticks = 0                      # timer ticks so far (started or not)
        self._block_samples = int(p("block_samples"))
        self._pending: list[tuple[np.ndarray, np.ndarray]] = []
        self._pending_count = 0

        self._publish_samples = bool(p("publish_samples"))
        self._publish_blocks = bool(p("publish_blocks"))
        # a stream is advertised only when it is published: a recorder that sees the blocks
        # topic can rely on blocks coming (it completes the per-sample topic from them)
        self.pub_measurements = self.create_publisher(
            JointState, itf.MEASUREMENTS, itf.MEASUREMENT_QOS) if self._publish_samples else None
        self.pub_blocks = self.create_publisher(
            Float64MultiArray, itf.MEASUREMENT_BLOCKS, itf.BLOCK_QOS) \
            if self._publish_blocks else None
        self.pub_clock = self.create_publisher(Clock, itf.CLOCK, itf.CLOCK_QOS)
        self.pub_airspeed = self.create_publisher(Float64, itf.AIRSPEED, itf.STATUS_QOS)
        self.pub_events = self.create_publisher(DiagnosticArray, itf.EVENTS, itf.EVENT_QOS)
        self.create_subscription(Float64, itf.AIRSPEED_SETPOINT, self._on_setpoint,
                                 itf.SETPOINT_QOS)
        self.create_subscription(JointTrajectory, itf.EXCITATION_COMMAND, self._on_command,
                                 itf.COMMAND_QOS)
        self.create_subscription(Header, itf.RECEIPTS, self._on_receipt, itf.RECEIPT_QOS)
        self._receipts: dict[str, int] = {}     # consumer → its newest sample taken [ns]
        self.consumer_waits = 0                 # ticks held back by a slow consumer
        # how far ahead of the slowest consumer the rig may run: half of what the smallest
        # subscription history it feeds holds (per-sample depth 5000, blocks 1000 blocks)
        depths = ([itf.MEASUREMENT_QOS.depth] if self._publish_samples else []) + \
            ([itf.BLOCK_QOS.depth * int(p("block_samples"))] if self._publish_blocks else [])
        self._max_ahead_ns = int(0.5 * min(depths, default=1000) / self.rig.fs * 1e9)
        self._started = False
        self._matched_at: float | None = None
        self._wall_start = time.monotonic() + p("start_delay")
        self._sim_start = self.rig.time
        self._publish_clock(self.rig.stamp_ns)
        self._tick_period = 1.0 / p("tick_rate")
        self._cost_per_sample = 2e-5        # wall s per sample, learned (exponential average)
        self.lag = 0.0                      # simulated s behind the paced target, now
        self.worst_lag = 0.0                # and at worst (not counting horizon waits)
        self._first_sample_wall: float | None = None
        self._first_sample_time = self.rig.time
        self._finished_wall: float | None = None
        self.timer = self.create_timer(self._tick_period, self._tick)
        self.get_logger().info(
            f"{self.model.name}: N={self.model.discretisation.modes}, "
            f"NN={self.model.discretisation.strips}, {self.sample_rate:g} Hz, rate factor "
            f"{p('rate_factor'):g}, {len(self.channels)} channels on "
            f"{self.resolve_topic_name(itf.MEASUREMENTS if self._publish_samples else itf.MEASUREMENT_BLOCKS)}")

    @staticmethod
    def prepare() -> None:
        """Before the node starts (``run_node``, ahead of ``rclpy.init``): load the compiled
        rig kernels from numba's cache, or compile them, saying so (blade_sim.warmup)."""
        from ..warmup import load

        load("single")

    # ------------------------------------------------------------------ parameters
    @staticmethod
    def declare_node_parameters(node: Node) -> None:
        """Every parameter of the node, with its description and range (also for --help)."""
        desc = ParameterDescriptor
        node.declare_parameter("blade_file", "model_II", desc(
            description="blade YAML file or shipped model name", read_only=True))
        node.declare_parameter("root_condition", "", desc(
            description="clamped or spring; empty keeps the blade file's", read_only=True))
        for name, default, d in (
                _float("airspeed", 0.0, "tunnel airspeed setpoint [m/s] (live); the tunnel is at "
                       "this speed at the first sample", 0.0, MAX_AIRSPEED),
                _float("airspeed_ramp_rate", 2.0, "tunnel ramp rate [m/s^2] (live)", 0.01, 50.0),
                _float("setting_angle", 0.0, "root setting theta_0 [rad] (live)", -0.5, 0.5),
                _float("freeplay_half_width", -1.0,
                       "freeplay half-width [rad]; -1 keeps the blade file's", -1.0, 0.5,
                       read_only=True),
                _float("sample_rate", 1000.0, "output sample rate [Hz]", 10.0, 20000.0,
                       read_only=True),
                _float("tick_rate", 200.0, "publishing ticks per wall second [Hz]: 200 (5 "
                       "samples per burst at 1 kHz: `ros2 topic hz` reads 1000 Hz, p99 latency "
                       "6 ms), 50 for throughput in fast runs", 1.0, 1000.0, read_only=True),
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
                _float("turbulence_intensity", 0.0, "tunnel turbulence sigma/U of the "
                       "longitudinal and vertical Dryden gusts; 0 = off", 0.0, 0.2,
                       read_only=True),
                _float("turbulence_length_scale", 0.2, "longitudinal integral scale L_u of the "
                       "turbulence [m] (vertical: L_u/2)", 0.001, 100.0, read_only=True),
                _float("limit_twist", 0.7, "safety limit on the absolute tip or root twist [rad]",
                       0.01, 1.5, read_only=True),
                _float("limit_tip_deflection", 0.25, "safety limit on the tip deflection [m]",
                       0.001, 1.0, read_only=True)):
            node.declare_parameter(name, default, d)
        node.declare_parameter("publish_samples", True, desc(
            description="publish one sensor_msgs/JointState per sample on /blade/measurements",
            read_only=True))
        node.declare_parameter("publish_blocks", True, desc(
            description="publish the samples in blocks of block_samples, one Float64MultiArray "
                        "each, on /blade/measurement_blocks (for high rates)", read_only=True))
        node.declare_parameter("geometric_nonlinearity", True, desc(
            description="type 1 (true) or type 0 (false)", read_only=True))
        node.declare_parameter("stall", True, desc(
            description="ONERA stall equations on (Case B) or attached flow only", read_only=True))
        node.declare_parameter("on_trip", "continue", desc(
            description="after a safety trip: continue (latched until a new airspeed setpoint) "
                        "or stop (the run ends once the tunnel is at rest)", read_only=True))
        node.declare_parameter("programme_id", "", desc(
            description="obey only this programme's commands (and an operator's, which carry "
                        "none): another programme's on excitation/command are ignored and "
                        "counted (foreign_commands); empty = obey every command source",
            read_only=True))
        node.declare_parameter("wait_for_horizon", False, desc(
            description="follow the command source's schedule horizon: start at its first "
                        "horizon and, in fast and unpaced modes, never integrate past the latest "
                        "(no command is then late; a run is the same at any pace)",
            read_only=True))
        for name, default, d in (
                _int("modes", 0, "N per direction; 0 keeps the blade file's", 0, 64),
                _int("strips", 0, "NN aerodynamic strips; 0 keeps the blade file's", 0, 64),
                _int("noise_seed", 0, "sensor noise seed (the noise of sample k depends only on "
                     "the seed and k)", 0, 2**31 - 1),
                _int("turbulence_seed", 0, "seed of the turbulence's white-noise stream",
                     0, 2**31 - 1),
                _int("block_samples", 100, "samples per measurement block; blocks hold the "
                     "samples k·n+1 … (k+1)·n, whatever the pace (100: lossless to ~24x; "
                     "5 for 5 ms latency in real time)", 1, MAX_BLOCK_SAMPLES_PER_TICK),
                _int("wait_for_subscribers", 0, "do not start until this many subscribers have "
                     "matched /blade/measurements and /blade/measurement_blocks (e.g. 1 for a "
                     "recorder)", 0, 100),
                _int("wait_for_consumers", 0, "flow control in fast and unpaced modes: never "
                     "run further ahead of the slowest of this many consumers (their receipts "
                     "on blade/receipts) than their subscriptions hold, so a consumer that "
                     "falls behind slows the rig instead of losing samples; 0 = off", 0, 100)):
            node.declare_parameter(name, default, d)

    #: The parameters that make the rig (rig_config_from_parameters) and its first sample.
    _rig_parameters = ("blade_file", "root_condition", "freeplay_half_width", "modes", "strips",
                       "sample_rate", "setting_angle", "geometric_nonlinearity", "stall",
                       "airspeed", "airspeed_ramp_rate", "noise_angle", "noise_deflection",
                       "noise_strain", "noise_seed", "limit_twist", "limit_tip_deflection",
                       "initial_root_pitch", "on_trip", "turbulence_intensity",
                       "turbulence_length_scale", "turbulence_seed")

    def _param(self, name: str):
        return self.get_parameter(name).value

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        for prm in params:
            if prm.name == "airspeed":
                try:
                    check_airspeed(prm.value)
                except BladeSimError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
            if prm.name == "on_trip" and prm.value not in ("continue", "stop"):
                return SetParametersResult(successful=False,
                                           reason="on_trip must be continue or stop")
            if prm.name == "use_sim_time" and prm.value:
                return SetParametersResult(
                    successful=False, reason="the simulator owns time (it publishes /clock); "
                    "run it with use_sim_time false")
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        if self._syncing or not hasattr(self, "rig"):
            return
        for prm in params:
            if prm.name == "airspeed":
                self._schedule(Command(itf.AIRSPEED_JOINT, float(prm.value)))
            elif prm.name == "airspeed_ramp_rate":
                self._schedule(Command(RAMP_RATE, float(prm.value)))
            elif prm.name == "setting_angle":
                self._schedule(Command(itf.SETTING_ANGLE_JOINT, float(prm.value)))
            elif prm.name.startswith("noise_") and prm.name != "noise_seed":
                self._schedule(Command(NOISE, NoiseLevels(
                    self._param("noise_angle"), self._param("noise_deflection"),
                    self._param("noise_strain"))))
            elif prm.name == "rate_factor":      # a new pace starts from here
                self._wall_start, self._sim_start = time.monotonic(), self.rig.time
                self.lag = 0.0

    # ------------------------------------------------------------------ inputs
    def _schedule(self, command: object) -> bool:
        try:
            self.rig.schedule(command)
        except BladeSimError as exc:
            self.rejected_messages += 1
            self.get_logger().error(shorten(f"rejected command: {exc}"))
            return False
        return True

    def _on_setpoint(self, msg: Float64) -> None:
        """An unstamped setpoint: applied at the next sample (an operator's command)."""
        self._schedule(Command(itf.AIRSPEED_JOINT, msg.data))

    def _on_receipt(self, msg: Header) -> None:
        """A consumer's newest sample taken (flow control, ``wait_for_consumers``)."""
        if msg.frame_id:
            stamp = itf.stamp_to_ns(msg.stamp)
            self._receipts[msg.frame_id] = max(stamp, self._receipts.get(msg.frame_id, 0))

    def _consumer_bound(self) -> int | None:
        """The newest stamp the rig may reach [ns] for its slowest consumer (None: no flow
        control): ``max_ahead`` beyond the slowest of the ``wait_for_consumers`` consumers
        heard (beyond 0 while fewer have been heard)."""
        wanted = self._param("wait_for_consumers")
        if not wanted or not self.fast:
            return None
        heard = sorted(self._receipts.values())
        slowest = heard[0] if len(heard) >= wanted else 0
        return slowest + self._max_ahead_ns

    def _on_command(self, msg: JointTrajectory) -> None:
        own = self._param("programme_id")
        if own and wire.programme_of(msg) not in ("", own):
            self.foreign_commands += 1
            self.get_logger().warning(
                f"ignored a command of programme {wire.programme_of(msg)!r} (this rig follows "
                f"{own!r}; {self.foreign_commands} so far): another command source on "
                f"{self.resolve_topic_name(itf.EXCITATION_COMMAND)}?", throttle_duration_sec=5.0)
            return
        try:
            commands, horizon = wire.commands_from_trajectory(msg)
        except BladeSimError as exc:
            self.rejected_messages += 1
            self.get_logger().error(shorten(f"rejected command message: {exc}"))
            return
        for command in commands:
            if not self._schedule(command):
                return
        if horizon is not None and (self.horizon_ns is None or horizon > self.horizon_ns):
            self.horizon_ns = horizon

    def _prime_kernel(self) -> None:
        """Load the compiled kernel now, on a throw-away rig, not in the first tick.

        The first call of a numba kernel in a process loads it from the on-disk cache (~0.2 s,
        or compiles it: ``prepare``); in the first tick that delayed the first samples by 0.2 s
        (measured in benchmarks/bench_soak.py)."""
        try:
            Rig(self.rig.config).advance(1)
        except Exception as exc:  # noqa: BLE001  (a failure here shows again in the first tick)
            self.get_logger().debug(f"kernel priming failed: {exc}")

    # ------------------------------------------------------------------ the tick
    @property
    def fast(self) -> bool:
        """Fast or unpaced (rate factor 0 or > 1): the horizon is followed."""
        rate = self._param("rate_factor")
        return rate == 0.0 or rate > 1.0

    def _ready(self) -> bool:
        """Start conditions: the start delay, the subscribers (and the settling of their
        match), the first horizon; the settling and the wait for the horizon overlap."""
        now = time.monotonic()
        if now < self._wall_start:
            return False
        wanted = self._param("wait_for_subscribers")
        if self._matched_at is None:
            if sum(pub.get_subscription_count() for pub in (self.pub_measurements,
                                                            self.pub_blocks)
                   if pub is not None) < wanted:
                return False
            # The writer sees a reader before that reader has matched the writer, and a
            # volatile reader drops samples from writers it does not know yet: let it settle.
            self._matched_at = now + (MATCH_SETTLE_TIME if wanted else 0.0)
            if wanted:
                self.get_logger().info(f"{wanted} subscriber(s) matched")
        if now < self._matched_at:
            return False
        if self._param("wait_for_horizon") and self.horizon_ns is None:
            return False
        self._started = True
        self._wall_start = now   # pacing starts with the first sample
        self._first_sample_wall, self._first_sample_time = now, self.rig.time
        self._publish_configuration()
        return True

    def _tick(self) -> None:
        """Advance the rig to the paced target (``rate_factor`` × wall time since the start),
        in chunks, within :data:`TICK_DUTY` of the tick period; what is not done now is done
        in the next ticks. In real time a rig that fell behind (a slow machine, a stalled
        process) catches up to the target instead of starting its pace afresh; either way it
        reports how far behind it was (:attr:`worst_lag`, the ``finished`` event)."""
        self.ticks += 1
        if self.rig.finished:
            return
        if not self._started and not self._ready():
            return
        rate = self._param("rate_factor")
        tick_start = time.monotonic()
        budget_end = tick_start + TICK_DUTY * self._tick_period
        horizon = self.horizon_ns if self._param("wait_for_horizon") and self.fast else None
        done = 0
        # what is due at this tick's start (the target is not chased within a tick: each step
        # publishes /clock, and a stream of tiny steps would flood every node's clock)
        due = MAX_BLOCK_SAMPLES_PER_TICK
        if rate != 0.0:
            target = self._sim_start + (tick_start - self._wall_start) * rate
            due = int(math.floor((target - self.rig.time) * self.sample_rate + 1e-9))
        while not self.rig.finished and done < min(due, MAX_BLOCK_SAMPLES_PER_TICK):
            # as many samples as fit in what is left of the budget (at the cost learned so
            # far), at least one per tick
            left = budget_end - time.monotonic()
            fits = int(left / self._cost_per_sample)
            if fits <= 0 and done:
                break
            chunk = max(1, min(CHUNK_SAMPLES, fits, due - done))
            if horizon is not None and self.rig.samples_before(horizon) < chunk:
                self.horizon_waits += 1
                chunk = self.rig.samples_before(horizon)
                if chunk <= 0:
                    break
            bound = self._consumer_bound()
            if bound is not None and self.rig.samples_before(bound) < chunk:
                self.consumer_waits += 1
                chunk = self.rig.samples_before(bound)
                if chunk <= 0:
                    break
            work_start = time.monotonic()
            out = self.rig.advance(chunk, horizon_ns=horizon)
            self._publish(out.stamps_ns, out.values)
            self._publish_events(self.rig.pop_events())
            done += len(out)
            if len(out):
                cost = (time.monotonic() - work_start) / len(out)
                self._cost_per_sample = 0.8 * self._cost_per_sample + 0.2 * cost
            if len(out) < chunk or time.monotonic() >= budget_end \
                    or (self._publish_samples and done >= MAX_SAMPLES_PER_TICK):
                break
        self._measure_pace(rate, horizon, behind=rate != 0.0 and done < due)

    def _measure_pace(self, rate: float, horizon: int | None, behind: bool = False) -> None:
        """The lag behind the paced target [s of simulated time] (not while the schedule
        horizon holds the rig back: that is waiting for commands, not falling behind).

        In real time (``rate_factor`` ≤ 1) the rig follows the wall clock, as a tunnel does:
        a lag is caught up in the next ticks. In fast mode the rate is a ceiling: a rig that
        cannot hold it goes on from where it is (a burst to catch up would overflow per-sample
        subscribers that are behind too); the achieved pace says how fast it went."""
        if rate == 0.0 or not self._started:
            return
        now = time.monotonic()
        target = self._sim_start + (now - self._wall_start) * rate
        held = horizon is not None and self.rig.samples_before(horizon) == 0
        lag = 0.0 if held or self.rig.finished else max(0.0, target - self.rig.time)
        self.lag = lag
        self.worst_lag = max(self.worst_lag, lag)
        if rate > 1.0 and behind and not held:   # (the tick could not do what was due)
            self._wall_start, self._sim_start = now, self.rig.time

    def pace(self) -> dict[str, float]:
        """The pace asked for and held so far: ``requested`` (rate_factor; 0 = unpaced),
        ``achieved`` (simulated seconds per wall second since the first sample), ``worst_lag_s``
        and ``lag_s`` (simulated seconds behind the paced target, worst and now)."""
        wall = (self._finished_wall or time.monotonic()) - self._first_sample_wall \
            if self._first_sample_wall is not None else 0.0
        simulated = self.rig.time - self._first_sample_time
        return {"requested": float(self._param("rate_factor")),
                "achieved": simulated / wall if wall > 0 else 0.0,
                "worst_lag_s": self.worst_lag, "lag_s": self.lag}

    # ------------------------------------------------------------------ outputs
    def _publish(self, stamps_ns: np.ndarray, values: np.ndarray) -> None:
        if stamps_ns.size:
            if self.pub_measurements is not None:      # publish_samples
                for stamp, row in zip(stamps_ns.tolist(), values.tolist()):
                    msg = JointState()
                    itf.ns_to_stamp(stamp, msg.header.stamp)
                    msg.header.frame_id = itf.FRAME_ID
                    msg.name = self.channels
                    msg.position = row
                    self.pub_measurements.publish(msg)
                self.samples_published += stamps_ns.size
            if self._publish_blocks:
                self._pending.append((stamps_ns, values))
                self._pending_count += stamps_ns.size
                self._publish_blocks_due()
            self._publish_clock(int(stamps_ns[-1]))
        if self.rig.finished and self._pending_count:
            self._publish_blocks_due(flush=True)
        if stamps_ns.size:
            self.pub_airspeed.publish(Float64(data=float(values[-1, -1])))

    def _publish_blocks_due(self, *, flush: bool = False) -> None:
        """Every complete block of ``block_samples`` (aligned on the sample index), and the
        last partial one when the run has finished."""
        stamps = np.concatenate([s for s, _ in self._pending])
        values = np.concatenate([v for _, v in self._pending])
        n = self._block_samples
        # sample indices of the pending rows: the last pending row is the rig's current sample
        last_index = self.rig.index
        indices = np.arange(last_index - stamps.size + 1, last_index + 1)
        ends = np.flatnonzero(indices % n == 0)
        start = 0
        for end in ends:
            self._publish_block(stamps[start:end + 1], values[start:end + 1])
            start = end + 1
        if flush and start < stamps.size:
            self._publish_block(stamps[start:], values[start:])
            start = stamps.size
        self._pending = [(stamps[start:], values[start:])] if start < stamps.size else []
        self._pending_count = stamps.size - start

    def _publish_block(self, stamps_ns: np.ndarray, values: np.ndarray) -> None:
        assert self.pub_blocks is not None                # publish_blocks
        self.pub_blocks.publish(wire.block_message(self.channels, stamps_ns, values))
        self.blocks_published += 1
        self.block_samples_published += stamps_ns.size
        if not self._publish_samples:
            self.samples_published += stamps_ns.size

    def _publish_events(self, events: list[RigEvent]) -> None:
        for event in events:
            status = DiagnosticStatus(level=_LEVELS[event.level], name=itf.EVENT_NAMES[event.kind],
                                      hardware_id="simulator", message=event.message)
            values = dict(event.values)
            if event.kind == "finished":          # the pace the run was asked for and held
                self._finished_wall = time.monotonic()
                values.update({f"pace_{k}": f"{v:.6g}" for k, v in self.pace().items()})
                values["consumer_waits"] = str(self.consumer_waits)
                values["foreign_commands"] = str(self.foreign_commands)
            status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
            array_msg = DiagnosticArray(status=[status])
            itf.ns_to_stamp(event.stamp_ns, array_msg.header.stamp)
            array_msg.header.frame_id = itf.FRAME_ID
            self.pub_events.publish(array_msg)
            if event.level == "error":
                self.get_logger().error(f"{event.message} (t = {event.stamp_ns * 1e-9:.4f} s)")
            elif event.level == "warn":
                self.get_logger().warning(event.message, throttle_duration_sec=2.0)
            if event.kind == "command" and event.values.get("command") == itf.AIRSPEED_JOINT:
                self._sync_airspeed_parameter(float(event.values["value"]))
            elif event.kind == "command" and event.values.get("command") == itf.STOP_JOINT:
                self._sync_airspeed_parameter(0.0)     # the stop ramps the tunnel to rest

    def _sync_airspeed_parameter(self, value: float) -> None:
        """Keep ``airspeed`` (as ``ros2 param get`` shows it) at the setpoint in force."""
        self._syncing = True
        try:
            self.set_parameters([Parameter("airspeed", value=value)])
        finally:
            self._syncing = False

    def _publish_configuration(self) -> None:
        """The rig's parameters at its first sample, and the blade file's text: with the
        commands, all that ``blade-tunnel bag rerun`` needs to re-simulate the run."""
        blade = str(self.parameters["blade_file"])
        try:
            from pathlib import Path

            path = Path(blade) if Path(blade).exists() else shipped_blade_path(blade)
            blade_text, blade_dir = path.read_text(encoding="utf-8"), str(path.resolve().parent)
        except (OSError, ValueError):
            blade_text, blade_dir = "", ""
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name=itf.EVENT_NAMES["configuration"],
                                  hardware_id="simulator",
                                  message=f"{self.model.name} at {self.sample_rate:g} Hz")
        status.values = [KeyValue(key="parameters", value=json.dumps(self.parameters,
                                                                     sort_keys=True)),
                         KeyValue(key="blade_text", value=blade_text),
                         KeyValue(key="blade_dir", value=blade_dir),
                         KeyValue(key="channels", value="|".join(self.channels)),
                         KeyValue(key="block_samples", value=str(self._block_samples)),
                         KeyValue(key="programme_id", value=str(self._param("programme_id")))]
        msg = DiagnosticArray(status=[status])
        itf.ns_to_stamp(self.rig.stamp_ns, msg.header.stamp)
        msg.header.frame_id = itf.FRAME_ID
        self.pub_events.publish(msg)

    def _publish_clock(self, stamp_ns: int) -> None:
        msg = Clock()
        itf.ns_to_stamp(stamp_ns, msg.clock)
        self.pub_clock.publish(msg)


def main(args: list[str] | None = None) -> int:
    """``ros2 run blade_sim simulator`` / ``blade-simulator``."""
    return itf.run_node(SimulatorNode, args, package="blade_sim", executable="simulator")


if __name__ == "__main__":
    raise SystemExit(main())
