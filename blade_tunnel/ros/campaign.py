"""``blade-tunnel run CAMPAIGN``: one emulated tunnel entry, end to end.

Starts the rig (simulator), the test director (excitation node with the campaign's programme),
the analyzer and the recorder — in this process by default, or as separate processes that talk
over DDS (``--processes``) — steps through the points, prints progress (point, airspeed,
simulated time, real-time factor, the latest analysis and flutter prediction), and writes the
run folder: ``bag/``, ``report.md``, ``summary.json``, ``*.png`` (see
:mod:`blade_tunnel.report`).

The run is one deterministic experiment: the excitation node sends the whole programme as
stamped commands ahead of time (ending with ``rig_stop``), the simulator in fast mode never
integrates past the schedule horizon, and the run ends at the rig's own "finished" event. The
same campaign file and seed give the same measurement data, bit for bit, at any pace and in one
process or several (tests/e2e/test_determinism.py).

The safety interlock is the rig's: a twist or tip-deflection limit (the campaign's ``safety``)
or a divergence stops the excitation and ramps the tunnel down; this runner marks the point
"aborted", and the rig either goes on with the next point (its setpoint releases the latch) or
ends the run once the tunnel is at rest (``on_abort: stop``).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory

from blade_analysis.wire import decode_flutter_status, decode_point_status
from blade_sim.rig import Command
from blade_sim.ros import interfaces as itf

from blade_tunnel.campaign import Campaign, CampaignInterrupted
from blade_tunnel.errors import BladeTunnelError
from blade_tunnel.ros import guard

__all__ = ["CampaignInterrupted", "CampaignMonitor", "ForeignNodeError", "RunOutcome",
           "check_namespace", "run_campaign"]

#: Wall seconds between two looks at the ROS graph for foreign nodes during a run.
GRAPH_CHECK_PERIOD = 1.0
#: Wall seconds the runner listens to the ROS graph before it starts: DDS discovery of the
#: participants already there (measured on a 2-core VM: most at once, some only at their next
#: announcement, up to 2.3 s; Fast DDS announces every 3 s). One found later, during the run,
#: stops it.
DISCOVERY_TIME = 4.0


class ForeignNodeError(BladeTunnelError):
    """Another node on the campaign's rig topics: the run does not start (exit 2)."""


def _domain() -> int:
    try:
        return int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    except ValueError:
        return 0


def check_namespace(namespace: str) -> str:
    """A campaign's ROS namespace, absolute (``rig1`` → ``/rig1``; "" or "/" = the root)."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    namespace = namespace.strip()
    if namespace in ("", "/"):
        return ""
    if not namespace.startswith("/"):
        namespace = "/" + namespace
    namespace = namespace.rstrip("/")
    try:
        validate_namespace(namespace)
    except InvalidNamespaceException as exc:
        why = " ".join(str(exc).split())
        raise BladeTunnelError(f"--namespace {namespace!r} is not a ROS namespace: {why}") \
            from None
    return namespace


class _GraphCheck:
    """Before anything starts: a probe node listens to the ROS graph while the runner gets
    ready, for at least :data:`DISCOVERY_TIME` in all; :meth:`refuse` then raises
    :class:`ForeignNodeError` if another node publishes on the rig's topics or would be counted
    as one of its subscribers, and lists the harmless watchers."""

    def __init__(self, namespace: str, listen: float) -> None:
        from blade_sim.ros.harness import RosHarness

        self.namespace, self.listen = namespace, listen
        self._h = RosHarness()
        self._probe = self._h.probe("campaign", sim_time=False, namespace=namespace or None)
        self._since = time.monotonic()

    def refuse(self, echo: Callable[[str], None]) -> None:
        try:
            deadline = self._since + self.listen
            self._h.spin_until(lambda: time.monotonic() >= deadline, self.listen + 1.0)
            domain = _domain()
            found = guard.intruders(self._probe, self.namespace, {os.getpid()})
            if found:
                raise ForeignNodeError(f"{found[0].line(domain)}: use --namespace or another "
                                       "ROS_DOMAIN_ID (nothing was started or recorded)")
            for endpoint in guard.watchers(self._probe, self.namespace, {os.getpid()}):
                echo(f"note: {endpoint.line(domain)} (it only listens)")
        finally:
            self.close()

    def close(self) -> None:
        self._h.close()

RECORDED_TOPICS = [itf.PROGRAMME_STATUS, itf.EVENTS, itf.POINTS, itf.FLUTTER, itf.METRICS,
                   itf.AIRSPEED, itf.AIRSPEED_SETPOINT, itf.EXCITATION_COMMAND]


def _keys(status: Any) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


class CampaignMonitor(Node):
    """Follows the run: progress lines, the rig's events, the analysis results."""

    def __init__(self, campaign: Campaign, echo: Callable[[str], None], **kwargs: Any) -> None:
        super().__init__("campaign", **kwargs)
        self.campaign = campaign
        self.echo = echo
        self.total = len(campaign.programme.points)
        self.starts = campaign.programme.starts(0.0)
        self.current: int | None = None
        self.finished = False           # the rig's run has finished
        self.final: dict[str, str] = {}
        self.aborts: dict[int, str] = {}
        self.events: list[dict[str, str]] = []
        self.late_commands = 0
        self.points: list[dict[str, str]] = []
        self.flutter: dict[str, str] = {}
        self.airspeed = 0.0
        self.sim_time = 0.0
        self.analysis_end: dict[str, str] | None = None   # the analyzer's "stream end" keys
        self.recorder_counts: dict[str, str] = {}         # the recorder's recorder/status keys
        self.pace_source: Callable[[], dict[str, float]] | None = None   # in one process
        self.own_pids: set[int] = {os.getpid()}   # and the node processes (--processes)
        self.intruder: str | None = None          # a foreign node that would corrupt the run
        self.watchers: list[str] = []             # foreign subscribers that do not
        self._marks: list[tuple[float, int]] = []
        self._wall0 = time.monotonic()
        self._sim0: float | None = None
        self.create_subscription(DiagnosticArray, itf.PROGRAMME_STATUS, self._on_programme,
                                 itf.PROGRAMME_QOS)
        self.create_subscription(DiagnosticArray, itf.EVENTS, self._on_event, itf.EVENT_QOS)
        self.create_subscription(DiagnosticArray, itf.POINTS, self._on_point, itf.RESULT_QOS)
        self.create_subscription(DiagnosticArray, itf.FLUTTER, self._on_flutter, itf.RESULT_QOS)
        self.create_subscription(Float64, itf.AIRSPEED, self._on_airspeed, itf.STATUS_QOS)
        self.create_subscription(DiagnosticArray, itf.METRICS, self._on_metrics, itf.STATUS_QOS)
        self.create_subscription(DiagnosticArray, itf.RECORDER_STATUS, self._on_recorder,
                                 itf.STATUS_QOS)
        self.pub_command = self.create_publisher(JointTrajectory, itf.EXCITATION_COMMAND,
                                                 itf.COMMAND_QOS)
        self.create_timer(2.0, self._progress, clock=self._wall_clock())
        self.create_timer(GRAPH_CHECK_PERIOD, self._check_graph, clock=self._wall_clock())

    def _wall_clock(self) -> Any:
        from rclpy.clock import Clock, ClockType
        return Clock(clock_type=ClockType.STEADY_TIME)

    def _check_graph(self) -> None:
        """Another node publishing on the rig's topics (or counted as one of its subscribers)
        stops the run (:mod:`blade_tunnel.ros.guard`); a mere watcher is listed."""
        if self.intruder is not None or self.finished:
            return
        namespace, domain = self.get_namespace(), _domain()
        found = guard.intruders(self, namespace, self.own_pids)
        if found:
            self.intruder = found[0].line(domain)
            return
        for endpoint in guard.watchers(self, namespace, self.own_pids):
            line = endpoint.line(domain)
            if line not in self.watchers:
                self.watchers.append(line)

    def point_at(self, t: float) -> int | None:
        """The programme point in progress at sim time ``t``."""
        index = None
        for i, start in enumerate(self.starts):
            if start <= t + 1e-9:
                index = i
        return index

    # ------------------------------------------------------------------ callbacks
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_airspeed(self, msg: Float64) -> None:
        self.airspeed = float(msg.data)
        t = self._now()
        if self._sim0 is None and t > 0:
            self._sim0, self._wall0 = t, time.monotonic()
        self.sim_time = t
        self._announce()

    def _on_programme(self, msg: DiagnosticArray) -> None:
        """Point starts arrive ahead of time (the schedule is sent ahead): each is printed
        when the rig reaches it (a point the run never reaches is not)."""
        for status in msg.status:
            keys = _keys(status)
            try:
                index, when = int(keys.get("point", "-1")), float(keys.get("time", "nan"))
            except ValueError:
                continue
            if 0 <= index < self.total and math.isfinite(when):
                self._marks.append((when, index))
        self._marks.sort()
        self._announce()

    def _announce(self) -> None:
        while self._marks and self._marks[0][0] <= self.sim_time + 1e-9:
            when, index = self._marks.pop(0)
            point = self.campaign.programme.points[index]
            angle = point.setting_angle
            extra = f", θ₀ = {math.degrees(angle):g}°" if angle is not None else ""
            self.echo(f"[t = {when:7.2f} s] point {index + 1}/{self.total}: "
                      f"U = {point.airspeed:g} m/s, {point.dwell:g} s, "
                      f"{point.excitation.type}{extra}")

    def _on_event(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            keys = _keys(status)
            keys["message"] = status.message
            if status.name == itf.EVENT_NAMES["finished"]:
                self.finished = True
                self.final = keys
                try:
                    self.late_commands = int(keys.get("late_commands", "0"))
                except ValueError:
                    pass
                self.echo(f"[{self._when()}] {status.message}")
                continue
            if status.name != itf.EVENT_NAMES["safety"]:
                continue
            try:
                when = float(keys.get("time", "nan"))
            except ValueError:
                when = math.nan
            point = self.point_at(when) if math.isfinite(when) else self.current
            keys["point"] = "" if point is None else str(point)
            self.events.append(keys)
            if point is not None and point not in self.aborts:
                self.aborts[point] = status.message
            what = "the run ends when the tunnel is at rest" \
                if self.campaign.safety.on_abort == "stop" else "going on with the next point"
            self.echo(f"[t = {when:7.2f} s] SAFETY ABORT at point "
                      f"{'?' if point is None else point + 1}: {status.message}; {what}")

    def _on_point(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            keys = _keys(status)
            self.points.append(keys)
            try:
                point = decode_point_status(status)
            except ValueError:
                detail = ""
            else:
                detail = (", modes (Hz/ζ) " + "  ".join(f"{f:.2f}/{zeta:.3f}"
                                                        for f, zeta in point.modes)
                          if point.modes else f", {point.lco_frequency:.2f} Hz"
                          if point.lco_frequency is not None else "")
            self.echo(f"[{self._when()}]   analysed U = {keys.get('airspeed_m_s')} m/s: "
                      f"{keys.get('motion')}{detail}")

    def _on_flutter(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            self.flutter = _keys(status)
            try:
                report = decode_flutter_status(status)
            except ValueError:
                continue
            zw = report.zimmerman_weissenburger
            if zw is not None:
                alarm = f"  ALARM: {report.alarm}" if report.alarm else ""
                self.echo(f"[{self._when()}]   flutter prediction (Z-W): {zw:.2f} m/s "
                          f"({report.confidences.get('zw')}){alarm}")

    def _on_metrics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == itf.STREAM_END_NAME:
                self.analysis_end = _keys(status)

    def _on_recorder(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            self.recorder_counts = _keys(status)

    def analysis_complete(self) -> bool:
        """The analyzer has analysed and published every point of the finished run."""
        return self.analysis_end is not None and self.analysis_end.get("pending") == "0"

    def expected_records(self, block_samples: int) -> dict[str, int]:
        """What the recorder must have written once the run has finished: every measurement
        block (the rig's samples in blocks of ``block_samples``), every point and prediction."""
        try:
            samples = int(self.final.get("samples", "0"))
            points = int((self.analysis_end or {}).get("points_published", len(self.points)))
        except ValueError:
            samples, points = 0, len(self.points)
        return {self.resolve_topic_name(itf.MEASUREMENT_BLOCKS): -(-samples // block_samples),
                self.resolve_topic_name(itf.POINTS): points,
                self.resolve_topic_name(itf.FLUTTER): points}

    def recorder_has(self, expected: dict[str, int]) -> bool:
        try:
            return all(int(self.recorder_counts.get(f"count.{topic}", "0")) >= n
                       for topic, n in expected.items())
        except ValueError:
            return False

    def final_pace(self) -> dict[str, float]:
        """The simulator's pace at the end of the run (the pace_* keys of its finished
        event): requested, achieved, worst_lag_s."""
        out = {}
        for key, value in self.final.items():
            if key.startswith("pace_"):
                try:
                    out[key[len("pace_"):]] = float(value)
                except ValueError:
                    pass
        return out

    def _when(self) -> str:
        return f"t = {self.sim_time:7.2f} s"

    def _progress(self) -> None:
        if self._sim0 is None or self.finished:
            return
        wall = time.monotonic() - self._wall0
        rtf = (self.sim_time - self._sim0) / wall if wall > 0 else 0.0
        point = self.point_at(self.sim_time)
        where = "—" if point is None else f"{point + 1}/{self.total}"
        asked = self.campaign.pace
        pace = f"real-time factor {rtf:4.2f}" + (f" (asked {asked:g})" if asked > 0 else "")
        if self.pace_source is not None:
            lag = self.pace_source().get("lag_s", 0.0)
            if lag > 0.1:
                pace += f", {lag:.1f} s behind the pace"
        self.echo(f"[{self._when()}] point {where}  U = {self.airspeed:6.2f} m/s  {pace}")


@dataclass
class RunOutcome:
    """What the runner hands to the report."""

    run_dir: Path
    bag: Path
    aborts: dict[int, str] = field(default_factory=dict)
    events: list[dict[str, str]] = field(default_factory=list)
    stopped_early: bool = False
    stop_reason: str | None = None   # why the run stopped before its programme's end
    stopped_by: str | None = None    # "interlock", "watchdog", "node exit", "foreign node",
    #                                  "recorder" (a full disk) or "signal"
    wall_time: float = 0.0
    simulated_time: float = 0.0
    samples_published: int | None = None
    late_commands: int | None = None
    pace: dict[str, float] = field(default_factory=dict)   # the simulator's pace() at the end
    mode: str = "one process"
    interrupted: dict[str, Any] | None = None   # {"signal": "SIGINT", "point": k} on Ctrl-C
    late_signal: str | None = None   # a signal after the run had finished (not acted on)
    watchers: list[str] = field(default_factory=list)   # foreign subscribers (harmless)

    def stop(self, by: str, reason: str) -> None:
        """The run stops before its programme's end (the first reason given is kept)."""
        self.stopped_early = True
        if self.stopped_by is None:
            self.stopped_by, self.stop_reason = by, reason


@dataclass
class _SignalState:
    """SIGINT / SIGTERM during ``run_campaign``, counted by a handler that only records them.

    Nothing is raised asynchronously: an exception thrown from a signal handler lands in
    whatever runs at that moment (a node's callback half done, the executor between taking a
    message and running it) and can leave the nodes or the executor stuck. Each wait of the
    runner instead spins until its condition *or* a new signal holds, then acts in order.
    """

    first: int | None = None     # the first signal of the run
    count: int = 0

    def __call__(self, signum: int, _frame: object) -> None:
        if self.first is None:
            self.first = signum
        self.count += 1

    def second(self) -> bool:
        """Two signals (a user insisting): the runner's last waits are cut short."""
        return self.count >= 2


@contextmanager
def _recording_signals(state: _SignalState) -> Iterator[None]:
    """For the whole run (main thread only): SIGINT and SIGTERM are counted in ``state``."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, state) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)


def _stop_command(programme: str) -> Any:
    """An immediate ``rig_stop`` of the run's programme (stamp 0: applied at the next sample,
    reported as late)."""
    from blade_sim.wire import command_message

    return command_message(Command(itf.STOP_JOINT, 0.0, 0), programme)


def programme_id(campaign: Campaign, programme_text: str) -> str:
    """The identity of a campaign's programme on the wire: its slug and 8 hex digits of the
    programme's SHA-256 (the same campaign file gives the same commands, bit for bit)."""
    import hashlib

    return f"{campaign.slug}-{hashlib.sha256(programme_text.encode()).hexdigest()[:8]}"


def _interrupted(signum: int, monitor: CampaignMonitor,
                 echo: Callable[[str], None]) -> dict[str, Any]:
    name = signal.Signals(signum).name
    point = monitor.point_at(monitor.sim_time)
    echo(f"[t = {monitor.sim_time:7.2f} s] interrupted ({name}) at point "
         f"{'—' if point is None else point + 1}: stopping the excitation, ramping the tunnel "
         "down, closing the bag")
    return {"signal": name, "point": point, "time": monitor.sim_time}


#: Wall seconds without progress (no simulated time gained, no result arrived) after which the
#: runner gives up and stops the run (``--stall-limit``). Progress, not total wall time: a slow
#: or busy machine runs a campaign as long as it must; only a run that stands still is stopped.
STALL_LIMIT = 120.0
#: Wall seconds the analyzer may spend on one point before the runner stops waiting for it
#: (a hung analysis; SSI-cov of a 120 s point takes seconds).
POINT_LIMIT = 1800.0


class _Progress:
    """Whether something moved within the last ``limit`` wall seconds (see :data:`STALL_LIMIT`):
    :meth:`stalled` is given the current value of whatever counts as progress."""

    def __init__(self, limit: float) -> None:
        self.limit = limit
        self._value: object = None
        self._since = time.monotonic()

    def stalled(self, value: object) -> bool:
        if value != self._value:
            self._value, self._since = value, time.monotonic()
            return False
        return time.monotonic() - self._since > self.limit

    @property
    def idle(self) -> float:
        """Wall seconds since the value last changed."""
        return time.monotonic() - self._since


def run_campaign(campaign: Campaign, run_dir: Path, *, processes: bool = False,
                 echo: Callable[[str], None] = print, horizon: bool = True,
                 stall_limit: float = STALL_LIMIT, namespace: str = "",
                 discovery_time: float = DISCOVERY_TIME) -> RunOutcome:
    """Run the campaign's programme through the nodes and record it into ``run_dir/bag``.

    ``horizon=False`` lets the simulator run ahead of the schedule horizon (commands may then
    be late): only for measuring what following the horizon costs (benchmarks/bench_campaign.py).
    ``stall_limit``: wall seconds without progress after which the run is stopped
    (:data:`STALL_LIMIT`; the outcome then says so, and the command exits non-zero).
    ``namespace``: every node of the run, and the rig's clock, in this ROS namespace (several
    campaigns side by side in one domain). Raises :class:`ForeignNodeError` before anything
    starts if another node is on the rig's topics, as found within ``discovery_time`` wall
    seconds (:class:`_GraphCheck`; 0: no look before the start, only during the run).
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from blade_sim.warmup import load

    namespace = check_namespace(namespace)
    graph = _GraphCheck(namespace, discovery_time) if discovery_time > 0 else None
    try:
        load("single")   # the rig's kernels, compiled now if need be (saying so), not in a node
    except BaseException:
        if graph is not None:
            graph.close()
        raise
    if graph is not None:         # (discovery went on meanwhile)
        graph.refuse(echo)
    run_dir.mkdir(parents=True, exist_ok=True)
    programme_file = run_dir / "programme.yaml"
    programme_text = yaml.safe_dump(campaign.programme_dict(), sort_keys=False)
    programme_file.write_text(programme_text, encoding="utf-8")
    # the rig obeys its own programme only (and an operator's commands, which carry none)
    programme = programme_id(campaign, programme_text)
    bag = run_dir / "bag"
    params = {
        # the analyzer and the recorder must take every block: in fast mode the rig never runs
        # further ahead of the slower of them than their subscriptions hold (flow control)
        "simulator": {**campaign.simulator_parameters(), "programme_id": programme,
                      "wait_for_subscribers": 2,
                      "wait_for_horizon": horizon, "wait_for_consumers": 2},
        # the simulator and the recorder must hear every command (the bag can then be rerun)
        "excitation": {"use_sim_time": True, "programme_file": str(programme_file),
                       "programme_id": programme,
                       "sample_rate": campaign.sample_rate, "wait_for_subscribers": 2,
                       "start_time": 0.0, "stop_at_end": True},
        "analyzer": {"use_sim_time": True, **campaign.analyzer_parameters()},
        "recorder": {"use_sim_time": True, "output": str(bag),
                     "topics": [itf.MEASUREMENT_BLOCKS if campaign.stream == "blocks"
                                else itf.MEASUREMENTS, *RECORDED_TOPICS],
                     "discovery_period": 0.1, "blade_file": campaign.blade
                     if campaign.blade.endswith((".yaml", ".yml")) else "",
                     "metadata": json.dumps({"campaign": campaign.name,
                                             "file": str(campaign.path)})},
    }
    # (a node in a namespace reads its section under its fully qualified name)
    (run_dir / "parameters.yaml").write_text(yaml.safe_dump(
        {guard.qualified(namespace, node) if namespace else node: {"ros__parameters": values}
         for node, values in params.items()}, sort_keys=False), encoding="utf-8")
    echo(f"campaign: {campaign.name} ({len(campaign.programme.points)} points, "
         f"{campaign.programme.duration:g} s of dwell, "
         f"{'real time' if campaign.mode == 'real_time' else f'fast mode, {campaign.pace:g}x'})")
    echo(f"run folder: {run_dir}" + (f"   ROS namespace: {namespace}" if namespace else ""))
    state = _SignalState()
    with _recording_signals(state):
        if processes:
            outcome = _run_processes(campaign, run_dir, bag, params, echo, state, stall_limit,
                                     namespace)
        else:
            outcome = _run_in_process(campaign, run_dir, bag, params, echo, state, stall_limit,
                                      namespace)
    if outcome.interrupted is None and state.first is not None:
        outcome.late_signal = signal.Signals(state.first).name
    return outcome


def _suspended(pid: int) -> bool:
    """Whether a process is stopped (SIGSTOP, a debugger): it would never answer a SIGINT."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] in ("T", "t")
    except (OSError, IndexError):
        return False


def _why_it_ended(outcome: RunOutcome, monitor: CampaignMonitor, state: _SignalState,
                  stalled: bool, stall_limit: float,
                  sim_time: float, echo: Callable[[str], None]) -> None:
    """Record on ``outcome`` why a run's waiting ended early: the watchdog (no simulated time
    gained), a foreign node on the rig's topics, or a signal; the same for the in-process and
    the ``--processes`` runner."""
    if monitor.intruder is not None:
        echo(f"[t = {sim_time:7.2f} s] {monitor.intruder}: stopping the run")
        outcome.stop("foreign node", f"{monitor.intruder} (it appeared during the run; use "
                     "--namespace or another ROS_DOMAIN_ID)")
    if stalled:
        why = _stalled_line(monitor, stall_limit, "simulated time gained")
        echo(f"[t = {sim_time:7.2f} s] {why}: stopping the run")
        outcome.stop("watchdog", why)
    if state.count > 0:
        outcome.interrupted = _interrupted(state.first, monitor, echo)
        outcome.stop("signal", f"interrupted ({outcome.interrupted['signal']})")


def _stalled_line(monitor: CampaignMonitor, limit: float, what: str) -> str:
    return (f"no {what} for {limit:.0f} s of wall time (simulator at t = "
            f"{monitor.sim_time:.2f} s)")


def _run_in_process(campaign: Campaign, run_dir: Path, bag: Path, params: dict,
                    echo: Callable[[str], None], state: _SignalState,
                    stall_limit: float, namespace: str = "") -> RunOutcome:
    from blade_analysis.ros.analyzer import AnalyzerNode
    from blade_analysis.ros.recorder import RecorderNode
    from blade_sim.ros.harness import RosHarness
    from blade_sim.ros.simulator import SimulatorNode

    from blade_excitation.ros.excitation import ExcitationNode

    start = time.monotonic()
    h = RosHarness()
    outcome = RunOutcome(run_dir, bag)
    from rclpy.logging import LoggingSeverity, set_logger_level
    for name in ("recorder", "simulator", "excitation"):  # the monitor reports progress
        set_logger_level(name, LoggingSeverity.WARN)
    set_logger_level("analyzer", LoggingSeverity.ERROR)   # its alarms: the monitor prints them
    try:
        ns = namespace or None                   # (each node on the namespace's clock)
        monitor = h.add(lambda **kw: CampaignMonitor(campaign, echo, **kw), namespace=ns,
                        use_sim_time=True)
        analyzer = h.add(AnalyzerNode, namespace=ns, **params["analyzer"])
        recorder = h.add(RecorderNode, namespace=ns, **params["recorder"])
        sim = h.add(SimulatorNode, namespace=ns, **params["simulator"])
        h.add(ExcitationNode, namespace=ns, **params["excitation"])
        monitor.pace_source = sim.pace
        progress = _Progress(stall_limit)

        # a signal while the nodes started stops the run at once, as one during it does
        h.spin_until(lambda: sim.rig.finished or state.count > 0 or monitor.intruder is not None
                     or recorder.failed is not None or progress.stalled(sim.rig.index),
                     math.inf)
        stalled = (not sim.rig.finished and state.count == 0 and monitor.intruder is None
                   and recorder.failed is None)
        if recorder.failed is not None:
            echo(f"[t = {sim.rig.time:7.2f} s] the recorder stopped: {recorder.failed}; "
                 "stopping the run")
            outcome.stop("recorder", recorder.failed)
        _why_it_ended(outcome, monitor, state, stalled, stall_limit, sim.rig.time, echo)
        if not sim.rig.finished:
            sim.rig.schedule(Command(itf.STOP_JOINT, 0.0))   # at the next sample
        if not sim.rig.finished and not stalled:   # (a rig that stands still will not ramp)
            ramp = _Progress(stall_limit)
            h.spin_until(lambda: sim.rig.finished or state.count > 1
                         or ramp.stalled(sim.rig.index), math.inf)
            if state.count > 1:
                echo("interrupted again: closing the bag without waiting for the tunnel")
            elif not sim.rig.finished:
                echo(f"the tunnel did not come to rest ({_stalled_line(monitor, stall_limit, 'simulated time gained')}); closing the bag")
        outcome.simulated_time = sim.rig.time
        outcome.samples_published = sim.samples_published
        outcome.late_commands = sim.rig.late_commands
        outcome.pace = sim.pace()
        if sim.rig.trips > 0 and campaign.safety.on_abort == "stop":
            outcome.stop("interlock", "the safety interlock stopped the run (on_abort: stop)")
        # the run is over: everything published must reach the analyzer and the recorder
        # (a first signal now is remembered, a second one cuts these waits short; the bag is
        # closed in any case). Progress is the analyzer taking samples and points, or working
        # on one; the recorder writing.
        cut = state.second
        analyzer.close_at(sim.rig.time)
        taken = _Progress(stall_limit)
        working = _Progress(POINT_LIMIT)

        def analysed() -> bool:
            return analyzer.received >= sim.samples_published and analyzer.wait_for_points(0.0)

        def analyzer_stuck() -> bool:
            busy = not analyzer.wait_for_points(0.0)
            moved = (analyzer.received, analyzer.points_published)
            return (working.stalled(moved) if busy else taken.stalled(moved))

        h.spin_until(lambda: cut() or analysed() or analyzer_stuck()
                     or recorder.failed is not None, math.inf)
        if not (cut() or analysed()):
            echo(f"the analyzer stopped making progress (it took {analyzer.received} of "
                 f"{sim.samples_published} samples, published {analyzer.points_published} "
                 "points); the report says what is missing")
        written = _Progress(stall_limit)

        def recorded() -> bool:
            return (recorder.count(itf.MEASUREMENT_BLOCKS) >= sim.blocks_published
                    and recorder.count(itf.POINTS) >= analyzer.points_published
                    and recorder.count(itf.FLUTTER) >= analyzer.points_published)

        h.spin_until(lambda: cut() or recorded() or recorder.failed is not None
                     or written.stalled(recorder.received), math.inf)
        if recorder.failed is not None and outcome.stopped_by != "recorder":
            echo(f"the recorder stopped: {recorder.failed}")
            outcome.stop("recorder", recorder.failed)
        if cut():
            echo("interrupted again: closing the bag now")
        h.remove(recorder)
        outcome.aborts = dict(monitor.aborts)
        outcome.events = list(monitor.events)
        outcome.watchers = list(monitor.watchers)
    finally:
        h.close()
    outcome.wall_time = time.monotonic() - start
    return outcome


def _run_processes(campaign: Campaign, run_dir: Path, bag: Path, params: dict,
                   echo: Callable[[str], None], state: _SignalState,
                   stall_limit: float, namespace: str = "") -> RunOutcome:
    """Each node in its own process (``python -m``), talking over DDS on this host."""
    from blade_sim.ros.harness import RosHarness

    params_file = run_dir / "parameters.yaml"
    modules = {"recorder": "blade_analysis.ros.recorder",
               "analyzer": "blade_analysis.ros.analyzer",
               "simulator": "blade_sim.ros.simulator",
               "excitation": "blade_excitation.ros.excitation"}
    logs = run_dir / "logs"
    logs.mkdir(exist_ok=True)
    start = time.monotonic()
    procs: dict[str, subprocess.Popen] = {}
    outcome = RunOutcome(run_dir, bag, mode="separate processes")
    h = RosHarness()
    try:
        monitor = h.add(lambda **kw: CampaignMonitor(campaign, echo, **kw),
                        namespace=namespace or None, use_sim_time=True)
        # (run_node gives a namespaced node the namespace's clock)
        where = ["-r", f"__ns:={namespace}"] if namespace else []
        for name, module in modules.items():
            log = open(logs / f"{name}.log", "w", encoding="utf-8")
            # -P: the installed package, not a checkout in the current directory; the node
            # exits with this process (no orphans if the runner is killed)
            # their own session: a Ctrl-C in the terminal reaches this runner only, which then
            # stops the nodes in order (the recorder last, its bag closed)
            procs[name] = subprocess.Popen(
                [sys.executable, "-P", "-m", module, "--ros-args", "--params-file",
                 str(params_file), *where], stdout=log, stderr=subprocess.STDOUT,
                env={**os.environ, itf.EXIT_WITH_PARENT: str(os.getpid())},
                start_new_session=True)
            monitor.own_pids.add(procs[name].pid)
        progress = _Progress(stall_limit)

        def dead() -> list[str]:
            return [n for n, p in procs.items() if p.poll() is not None]

        def done() -> bool:
            return monitor.finished or bool(dead())

        # progress: simulated time, or before the first sample the nodes coming up (a node
        # process starts in seconds, more on a slow machine; it may be loading its kernels)
        def moved() -> tuple[float, int]:
            # (nodes come and go from the graph for other reasons too: a stopped process's
            # participant is dropped when its lease expires; only the start counts them)
            if monitor.sim_time > 0.0:
                return monitor.sim_time, -1
            return 0.0, len(monitor.get_node_names())

        # a signal while the nodes started stops the run at once, as one during it does
        h.spin_until(lambda: done() or state.count > 0 or monitor.intruder is not None
                     or progress.stalled(moved()), math.inf)
        stalled = not done() and state.count == 0 and monitor.intruder is None
        _why_it_ended(outcome, monitor, state, stalled, stall_limit, monitor.sim_time, echo)
        if not done():
            monitor.pub_command.publish(_stop_command(params["simulator"]["programme_id"]))
        if not done() and not stalled:        # (a rig that stands still will not ramp down)
            ramp = _Progress(stall_limit)
            h.spin_until(lambda: done() or state.count > 1 or ramp.stalled(moved()), math.inf)
            if state.count > 1:
                echo("interrupted again: stopping the nodes without waiting for the tunnel")
        if monitor.recorder_counts.get("error"):
            outcome.stop("recorder", monitor.recorder_counts["error"])
            echo(f"the recorder stopped: {monitor.recorder_counts['error']}")
        if dead():
            echo(f"node process(es) {dead()} exited early; see {logs}")
            outcome.stop("node exit", f"node process(es) {', '.join(dead())} exited early")
        if monitor.aborts and campaign.safety.on_abort == "stop":
            outcome.stop("interlock", "the safety interlock stopped the run (on_abort: stop)")
        # the analyzer closes its last point at the rig's finished event and says when it has
        # analysed everything ("stream end", pending 0); then the recorder must have written
        # what was published (its recorder/status counts). Progress: new results or records.
        # (a first signal now is remembered, a second one cuts the wait short)
        cut = state.second
        # (a rig that never finished never ends the analyzer's stream: nothing to wait for.
        # The analyzer says it has closed the stream within the stall limit; then each point
        # it still has to analyse may take up to POINT_LIMIT)
        closing = _Progress(stall_limit)
        working = _Progress(POINT_LIMIT)

        def analysis_stuck() -> bool:
            moved = (len(monitor.points), monitor.analysis_end)
            return (working.stalled(moved) if monitor.analysis_end is not None
                    else closing.stalled(moved))

        if monitor.finished:
            h.spin_until(lambda: cut() or dead() or monitor.analysis_complete()
                         or analysis_stuck(), math.inf)
        expected = monitor.expected_records(params["simulator"].get("block_samples", 100))
        written = _Progress(stall_limit)
        if monitor.finished:
            h.spin_until(lambda: cut() or procs["recorder"].poll() is not None
                         or monitor.recorder_has(expected)
                         or written.stalled(monitor.recorder_counts.get("received")), math.inf)
        if monitor.finished and not monitor.recorder_has(expected) and not cut():
            echo(f"the recorder did not confirm every record ({monitor.recorder_counts}; "
                 f"expected {expected}); the report says what is missing")
        if cut():
            echo("interrupted again: stopping the nodes now")
        try:
            outcome.simulated_time = float(monitor.final.get("time", "nan"))
            outcome.samples_published = int(monitor.final.get("samples", ""))
        except ValueError:
            outcome.simulated_time = monitor.sim_time
        outcome.late_commands = monitor.late_commands if monitor.finished else None
        outcome.pace = monitor.final_pace()
        for name in ("excitation", "simulator", "analyzer", "recorder"):
            proc = procs[name]
            if proc.poll() is None and _suspended(proc.pid):
                echo(f"{name} (pid {proc.pid}) is stopped (SIGSTOP); killed")
                proc.kill()
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                # no time limit while it stops making progress (the recorder writes
                # metadata.yaml meanwhile); a process that stands still for the stall limit
                # is killed
                try:
                    proc.wait(timeout=stall_limit)
                except subprocess.TimeoutExpired:
                    echo(f"{name} did not stop within {stall_limit:.0f} s; killed")
                    proc.kill()
        outcome.aborts = dict(monitor.aborts)
        outcome.events = list(monitor.events)
        outcome.watchers = list(monitor.watchers)
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
        h.close()
    outcome.wall_time = time.monotonic() - start
    return outcome
