"""``blade-tunnel run CAMPAIGN``: one emulated tunnel entry, end to end.

Starts the rig (simulator), the test director (excitation node with the campaign's programme),
the analyzer and the recorder — in this process by default, or as separate processes that talk
over DDS (``--processes``) — steps through the points, prints progress (point, airspeed,
simulated time, real-time factor, the latest analysis and flutter prediction), and writes the
run folder: ``bag/``, ``report.md``, ``summary.json``, ``*.png`` (see
:mod:`blade_analysis.report`).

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

from blade_sim.rig import Command
from blade_sim.ros import interfaces as itf

from ..campaign import Campaign, CampaignInterrupted

__all__ = ["CampaignInterrupted", "CampaignMonitor", "RunOutcome", "run_campaign"]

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
        self._marks: list[tuple[float, int]] = []
        self._wall0 = time.monotonic()
        self._sim0: float | None = None
        self.create_subscription(DiagnosticArray, itf.PROGRAMME_STATUS, self._on_programme,
                                 itf.PROGRAMME_QOS)
        self.create_subscription(DiagnosticArray, itf.EVENTS, self._on_event, itf.EVENT_QOS)
        self.create_subscription(DiagnosticArray, itf.POINTS, self._on_point, itf.RESULT_QOS)
        self.create_subscription(DiagnosticArray, itf.FLUTTER, self._on_flutter, itf.RESULT_QOS)
        self.create_subscription(Float64, itf.AIRSPEED, self._on_airspeed, itf.STATUS_QOS)
        self.pub_command = self.create_publisher(JointTrajectory, itf.EXCITATION_COMMAND,
                                                 itf.COMMAND_QOS)
        self.create_timer(2.0, self._progress, clock=self._wall_clock())

    def _wall_clock(self) -> Any:
        from rclpy.clock import Clock, ClockType
        return Clock(clock_type=ClockType.STEADY_TIME)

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
                modes = int(keys.get("modes", "0") or 0)
                detail = ""
                if modes:
                    detail = ", modes (Hz/ζ) " + "  ".join(
                        f"{float(keys[f'mode{i}_frequency_hz']):.2f}/"
                        f"{float(keys[f'mode{i}_damping_ratio']):.3f}"
                        for i in range(1, modes + 1))
                elif keys.get("lco_frequency_hz"):
                    detail = f", {float(keys['lco_frequency_hz']):.2f} Hz"
            except (KeyError, ValueError):
                detail = ""
            self.echo(f"[{self._when()}]   analysed U = {keys.get('airspeed_m_s')} m/s: "
                      f"{keys.get('motion')}{detail}")

    def _on_flutter(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            self.flutter = _keys(status)
            zw = self.flutter.get("zw.speed_m_s")
            if zw:
                alarm = f"  ALARM: {self.flutter['alarm']}" if self.flutter.get("alarm") else ""
                try:
                    self.echo(f"[{self._when()}]   flutter prediction (Z-W): {float(zw):.2f} m/s "
                              f"({self.flutter.get('zw.confidence')}){alarm}")
                except ValueError:
                    pass

    def _when(self) -> str:
        return f"t = {self.sim_time:7.2f} s"

    def _progress(self) -> None:
        if self._sim0 is None or self.finished:
            return
        wall = time.monotonic() - self._wall0
        rtf = (self.sim_time - self._sim0) / wall if wall > 0 else 0.0
        point = self.point_at(self.sim_time)
        where = "—" if point is None else f"{point + 1}/{self.total}"
        self.echo(f"[{self._when()}] point {where}  U = {self.airspeed:6.2f} m/s  "
                  f"real-time factor {rtf:4.2f}")


@dataclass
class RunOutcome:
    """What the runner hands to the report."""

    run_dir: Path
    bag: Path
    aborts: dict[int, str] = field(default_factory=dict)
    events: list[dict[str, str]] = field(default_factory=list)
    stopped_early: bool = False
    wall_time: float = 0.0
    simulated_time: float = 0.0
    samples_published: int | None = None
    late_commands: int | None = None
    mode: str = "one process"
    interrupted: dict[str, Any] | None = None   # {"signal": "SIGINT", "point": k} on Ctrl-C
    late_signal: str | None = None   # a signal after the run had finished (not acted on)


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


def _stop_command() -> Any:
    """An immediate ``rig_stop`` (stamp 0: applied at the next sample, reported as late)."""
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    return JointTrajectory(joint_names=[itf.STOP_JOINT],
                           points=[JointTrajectoryPoint(positions=[0.0])])


def _expected_duration(campaign: Campaign) -> float:
    ramps = sum(abs(b.airspeed - a.airspeed) for a, b in zip(
        campaign.programme.points[:-1], campaign.programme.points[1:])) / campaign.ramp_rate
    return campaign.programme.duration + ramps + campaign.programme.points[-1].airspeed / \
        campaign.ramp_rate + 2.0


def _interrupted(signum: int, monitor: CampaignMonitor,
                 echo: Callable[[str], None]) -> dict[str, Any]:
    name = signal.Signals(signum).name
    point = monitor.point_at(monitor.sim_time)
    echo(f"[t = {monitor.sim_time:7.2f} s] interrupted ({name}) at point "
         f"{'—' if point is None else point + 1}: stopping the excitation, ramping the tunnel "
         "down, closing the bag")
    return {"signal": name, "point": point, "time": monitor.sim_time}


def _ramp_budget(campaign: Campaign) -> float:
    """Wall seconds to let the tunnel ramp down after an interrupt."""
    top = max((p.airspeed for p in campaign.programme.points), default=0.0)
    pace = campaign.pace if campaign.pace > 0 else 1.0
    return (top / campaign.ramp_rate + 2.0) / min(pace, 1.0) + 15.0


def _wall_budget(campaign: Campaign) -> float:
    pace = campaign.pace if campaign.pace > 0 else 5.0
    return _expected_duration(campaign) / min(pace, 5.0) * 3.0 + 60.0


def run_campaign(campaign: Campaign, run_dir: Path, *, processes: bool = False,
                 echo: Callable[[str], None] = print, horizon: bool = True) -> RunOutcome:
    """Run the campaign's programme through the nodes and record it into ``run_dir/bag``.

    ``horizon=False`` lets the simulator run ahead of the schedule horizon (commands may then
    be late): only for measuring what following the horizon costs (benchmarks/bench_campaign.py).
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    run_dir.mkdir(parents=True, exist_ok=True)
    programme_file = run_dir / "programme.yaml"
    programme_file.write_text(yaml.safe_dump(campaign.programme_dict(), sort_keys=False),
                              encoding="utf-8")
    bag = run_dir / "bag"
    params = {
        "simulator": {**campaign.simulator_parameters(), "wait_for_subscribers": 2,
                      "wait_for_horizon": horizon},
        # the simulator and the recorder must hear every command (the bag can then be rerun)
        "excitation": {"use_sim_time": True, "programme_file": str(programme_file),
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
    (run_dir / "parameters.yaml").write_text(yaml.safe_dump(
        {node: {"ros__parameters": values} for node, values in params.items()},
        sort_keys=False), encoding="utf-8")
    echo(f"campaign: {campaign.name} ({len(campaign.programme.points)} points, "
         f"{campaign.programme.duration:g} s of dwell, "
         f"{'real time' if campaign.mode == 'real_time' else f'fast mode, {campaign.pace:g}x'})")
    echo(f"run folder: {run_dir}")
    state = _SignalState()
    with _recording_signals(state):
        if processes:
            outcome = _run_processes(campaign, run_dir, bag, params, echo, state)
        else:
            outcome = _run_in_process(campaign, run_dir, bag, params, echo, state)
    if outcome.interrupted is None and state.first is not None:
        outcome.late_signal = signal.Signals(state.first).name
    return outcome


def _run_in_process(campaign: Campaign, run_dir: Path, bag: Path, params: dict,
                    echo: Callable[[str], None], state: _SignalState) -> RunOutcome:
    from blade_analysis.ros.analyzer import AnalyzerNode
    from blade_analysis.ros.recorder import RecorderNode
    from blade_sim.ros.harness import RosHarness
    from blade_sim.ros.simulator import SimulatorNode

    from .excitation import ExcitationNode

    start = time.monotonic()
    h = RosHarness()
    outcome = RunOutcome(run_dir, bag)
    from rclpy.logging import LoggingSeverity, set_logger_level
    for name in ("recorder", "simulator", "excitation"):  # the monitor reports progress
        set_logger_level(name, LoggingSeverity.WARN)
    set_logger_level("analyzer", LoggingSeverity.ERROR)   # its alarms: the monitor prints them
    try:
        monitor = h.add(lambda **kw: CampaignMonitor(campaign, echo, **kw), use_sim_time=True)
        analyzer = h.add(AnalyzerNode, **params["analyzer"])
        recorder = h.add(RecorderNode, **params["recorder"])
        sim = h.add(SimulatorNode, **params["simulator"])
        excitation = h.add(ExcitationNode, **params["excitation"])
        budget = _wall_budget(campaign)

        # a signal while the nodes started stops the run at once, as one during it does
        if not h.spin_until(lambda: sim.rig.finished or state.count > 0, budget):
            echo(f"campaign did not finish within {budget:.0f} s of wall time; stopping")
            outcome.stopped_early = True
        if state.count > 0:
            outcome.interrupted = _interrupted(state.first, monitor, echo)
            sim.rig.schedule(Command(itf.STOP_JOINT, 0.0))   # at the next sample
            h.spin_until(lambda: sim.rig.finished or state.count > 1, _ramp_budget(campaign))
            if state.count > 1:
                echo("interrupted again: closing the bag without waiting for the tunnel")
        outcome.simulated_time = sim.rig.time
        outcome.samples_published = sim.samples_published
        outcome.late_commands = sim.rig.late_commands
        outcome.stopped_early = outcome.stopped_early or sim.rig.trips > 0 and \
            campaign.safety.on_abort == "stop"
        # the run is over: everything published must reach the analyzer and the recorder
        # (a first signal now is remembered, a second one cuts these waits short; the bag is
        # closed in any case)
        cut = state.second
        analyzer.close_at(sim.rig.time)
        if not h.spin_until(lambda: cut() or analyzer.received >= sim.samples_published
                            and analyzer.wait_for_points(0.0), 120.0):
            echo("the analyzer did not finish its last point within 120 s")
        h.spin_until(lambda: cut() or recorder.count(itf.MEASUREMENT_BLOCKS)
                     >= sim.blocks_published
                     and recorder.count(itf.POINTS) >= analyzer.points_published
                     and recorder.count(itf.FLUTTER) >= analyzer.points_published, 30.0)
        if cut():
            echo("interrupted again: closing the bag now")
        h.remove(recorder)
        outcome.aborts = dict(monitor.aborts)
        outcome.events = list(monitor.events)
    finally:
        h.close()
    outcome.wall_time = time.monotonic() - start
    return outcome


def _run_processes(campaign: Campaign, run_dir: Path, bag: Path, params: dict,
                   echo: Callable[[str], None], state: _SignalState) -> RunOutcome:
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
        monitor = h.add(lambda **kw: CampaignMonitor(campaign, echo, **kw), use_sim_time=True)
        for name, module in modules.items():
            log = open(logs / f"{name}.log", "w", encoding="utf-8")  # noqa: SIM115
            # -P: the installed package, not a checkout in the current directory; the node
            # exits with this process (no orphans if the runner is killed)
            # their own session: a Ctrl-C in the terminal reaches this runner only, which then
            # stops the nodes in order (the recorder last, its bag closed)
            procs[name] = subprocess.Popen(
                [sys.executable, "-P", "-m", module, "--ros-args", "--params-file",
                 str(params_file)], stdout=log, stderr=subprocess.STDOUT,
                env={**os.environ, itf.EXIT_WITH_PARENT: "1"}, start_new_session=True)
        budget = _wall_budget(campaign) + 30.0

        def done() -> bool:
            return monitor.finished or any(p.poll() is not None for p in procs.values())

        # a signal while the nodes started stops the run at once, as one during it does
        if not h.spin_until(lambda: done() or state.count > 0, budget):
            outcome.stopped_early = True
        if state.count > 0:
            outcome.interrupted = _interrupted(state.first, monitor, echo)
            monitor.pub_command.publish(_stop_command())
            h.spin_until(lambda: done() or state.count > 1, _ramp_budget(campaign))
            if state.count > 1:
                echo("interrupted again: stopping the nodes without waiting for the tunnel")
        dead = [n for n, p in procs.items() if p.poll() is not None]
        if dead:
            echo(f"node process(es) {dead} exited early; see {logs}")
            outcome.stopped_early = True
        if monitor.aborts and campaign.safety.on_abort == "stop":
            outcome.stopped_early = True
        # the analyzer closes its last point at the rig's finished event: wait for it to go
        # quiet, then for the recorder to write it
        # (a first signal now is remembered, a second one cuts the wait short)
        cut = state.second
        quiet_since = time.monotonic()
        seen = len(monitor.points)
        while time.monotonic() - quiet_since < 3.0 and not cut():
            h.spin_until(cut, 0.2)
            if len(monitor.points) != seen:
                seen, quiet_since = len(monitor.points), time.monotonic()
        if cut():
            echo("interrupted again: stopping the nodes now")
        try:
            outcome.simulated_time = float(monitor.final.get("time", "nan"))
            outcome.samples_published = int(monitor.final.get("samples", ""))
        except ValueError:
            outcome.simulated_time = monitor.sim_time
        outcome.late_commands = monitor.late_commands if monitor.finished else None
        for name in ("excitation", "simulator", "analyzer", "recorder"):
            proc = procs[name]
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=30.0)     # the recorder writes metadata.yaml meanwhile
                except subprocess.TimeoutExpired:
                    echo(f"{name} did not stop within 30 s; killed")
                    proc.kill()
        outcome.aborts = dict(monitor.aborts)
        outcome.events = list(monitor.events)
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
        h.close()
    outcome.wall_time = time.monotonic() - start
    return outcome
