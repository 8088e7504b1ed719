"""When the machine falls behind: never silently wrong, never hung, never a traceback.

* a node process stopped outright (SIGSTOP) in the middle of a campaign: the runner's watchdog
  sees no simulated time gained for its stall limit, stops the run, reports the point "cut"
  and exits non-zero;
* a real-time run whose analyzer and recorder are stopped for longer than their subscription
  queues hold: the recorder's bag is still complete (completed from the measurement blocks)
  and the analyzer says how many samples its record misses instead of identifying it;
* a node started on a cold kernel cache says at once that it compiles, and a SIGINT meanwhile
  ends it with status 0 and one line, no traceback.

Each process runs the installed package (``python -P``), as a user's would.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from procs import descendants
from waiting import FAILSAFE, deliberate_delay, wait_until

pytestmark = pytest.mark.timeout(900)

STALLED = """\
campaign: Stalled on purpose
blade: model_II
aerodynamics: {stall: false}
rate_factor: 2.0
tunnel: {ramp_rate: 20.0}
theory: none
points:
  - airspeed: 14
    dwell: 4.0
    excitation: {type: pluck, amplitude_deg: 1.0, start: 0.3}
  - airspeed: 16
    dwell: 30.0
    excitation: {type: pluck, amplitude_deg: 1.0, start: 0.3}
"""


class _RigWatch:
    """The rig's simulated time (/clock) and each consumer's newest receipt
    (/blade/receipts), from a spinning thread: what a test waits on while it holds a reader
    stopped (events, not wall seconds)."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Header

        from blade_sim.ros import interfaces as itf

        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(os.environ["ROS_DOMAIN_ID"]),
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node("rig_watch", context=self.context)
        self.sim_time = 0.0
        self.receipts: dict[str, float] = {}
        self.node.create_subscription(Clock, itf.CLOCK, self._on_clock, itf.CLOCK_QOS)
        self.node.create_subscription(Header, itf.RECEIPTS, self._on_receipt, itf.RECEIPT_QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stamp_to_ns = itf.stamp_to_ns
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on_clock(self, msg) -> None:
        self.sim_time = max(self.sim_time, self._stamp_to_ns(msg.clock) * 1e-9)

    def _on_receipt(self, msg) -> None:
        stamp = self._stamp_to_ns(msg.stamp) * 1e-9
        self.receipts[msg.frame_id] = max(stamp, self.receipts.get(msg.frame_id, 0.0))

    def receipt(self, node: str) -> float:
        """The newest sample [s] the consumer whose name contains ``node`` has receipted."""
        return max((t for name, t in self.receipts.items() if node in name), default=0.0)

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001  (the context was shut down under it)
                return

    def close(self) -> None:
        import rclpy

        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=FAILSAFE)
        self.node.destroy_node()


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _reader(proc: subprocess.Popen, lines: list[str]) -> threading.Thread:
    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)

    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    return thread


def test_a_stalled_simulator_stops_the_campaign_cut_reported_and_exit_1(tmp_path):
    path = tmp_path / "stalled.yaml"
    path.write_text(STALLED)
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-P", "-m", "blade_tunnel.cli", "run", str(path),
                             "--output", str(out), "--no-plots", "--processes",
                             "--stall-limit", "20"], env=dict(os.environ),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    reader = _reader(proc, lines)
    try:
        wait_until(lambda: any("analysed U = 14 m/s" in line for line in lines)
               or proc.poll() is not None,
               "the first point's analysis (the second point is under way)",
               progress=lambda: "".join(lines[-5:]))
        simulator = next((p for p in descendants(proc.pid)
                          if "blade_sim.ros.simulator" in _cmdline(p)), None)
        assert simulator is not None, "".join(lines)
        os.kill(simulator, signal.SIGSTOP)            # the rig stands still, for good
        code = proc.wait(timeout=FAILSAFE)
    finally:
        if proc.poll() is None:
            proc.kill()
    reader.join(timeout=10)
    output = "".join(lines)
    assert code == 1, output
    assert "no simulated time gained for 20 s of wall time" in output, output
    assert "stopped before its programme ended" in output and "Traceback" not in output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run"]["stopped_by"] == "watchdog" and summary["run"]["stopped_early"]
    statuses = [p["status"] for p in summary["points"]]
    assert statuses[0] == "completed", statuses
    assert statuses[1].startswith("cut at ") and statuses[1].endswith("of its 30 s dwell"), \
        statuses
    assert "**Stopped early** (watchdog)" in (out / "report.md").read_text()


LONG = """\
campaign: Flow control
blade: model_II
aerodynamics: {stall: false}
rate_factor: 0
tunnel: {ramp_rate: 20.0}
theory: none
points:
  - airspeeds: [14, 16, 18]
    dwell: 60.0
    excitation: {type: pluck, amplitude_deg: 1.0, start: 0.3}
"""


def test_an_unpaced_campaign_waits_for_a_stopped_analyzer_and_loses_nothing(tmp_path):
    """Unpaced, the rig outruns any consumer; its analyzer process stopped as the run begins,
    until the rig has reached its lead (50 s of samples ahead of the analyzer, half its block
    subscription): the rig waits (flow control on
    /blade/receipts) instead of overflowing it, and the 180 s run is whole: every sample
    recorded, live = offline, exit 0."""
    from blade_analysis.bag import read_statuses
    from blade_sim.interface import EVENTS

    path = tmp_path / "long.yaml"
    path.write_text(LONG)
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-P", "-m", "blade_tunnel.cli", "run", str(path),
                             "--output", str(out), "--no-plots", "--processes"],
                            env=dict(os.environ), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    reader = _reader(proc, lines)
    watch = _RigWatch()
    try:
        wait_until(lambda: any("point 1/3: U" in line for line in lines) or proc.poll() is not None,
                   "the first point to start", progress=lambda: "".join(lines[-5:]))
        analyzer = next((p for p in descendants(proc.pid)
                         if "blade_analysis.ros.analyzer" in _cmdline(p)), None)
        assert analyzer is not None, "".join(lines)
        # the rig runs (every subscription matched: a reader stopped before its match would
        # hold the rig at t = 0 for good) and the analyzer has taken samples
        wait_until(lambda: watch.receipt("analyzer") > 0.5 or proc.poll() is not None,
                   "the analyzer's first receipts", progress=lambda: "".join(lines[-5:]))
        os.kill(analyzer, signal.SIGSTOP)
        try:
            # the rig at its bound (the stopped analyzer's newest receipt + 50 s, less the one
            # sample it may not reach): from there it can only wait, which it counts at its
            # next tick, milliseconds before a resumed analyzer can move the bound
            wait_until(lambda: watch.sim_time - watch.receipt("analyzer") >= 50.0 - 0.002
                       or proc.poll() is not None,
                       "the rig to reach its lead of 50 s over the stopped analyzer",
                       progress=lambda: f"t = {watch.sim_time:.3f} s, analyzer at "
                                        f"{watch.receipt('analyzer'):.3f} s")
            assert proc.poll() is None, "".join(lines)      # the run waits, it does not end
        finally:
            if proc.poll() is None:
                os.kill(analyzer, signal.SIGCONT)
        code = proc.wait(timeout=FAILSAFE)
    finally:
        watch.close()
        if proc.poll() is None:
            proc.kill()
    reader.join(timeout=10)
    output = "".join(lines)
    assert code == 0, output
    summary = json.loads((out / "summary.json").read_text())
    run = summary["run"]
    assert run["samples_recorded"] == run["samples_published"] > 180_000 and run["grid_gaps"] == 0
    assert summary["live_vs_offline"]["points_identical"], summary["live_vs_offline"]
    assert [p["status"] for p in summary["points"]] == ["completed"] * 3
    finished = [k for _m, k in read_statuses(out / "bag", EVENTS)
                if _m.startswith("run finished") or "consumer_waits" in k]
    assert finished and int(finished[-1]["consumer_waits"]) > 0, finished   # it did wait


def test_a_real_time_run_whose_readers_stall_is_recorded_whole_and_reported_incomplete(
        tmp_path):
    """Analyzer (per-sample input) and recorder (the per-sample topic) stopped for 12 s of a
    real-time run, once their subscriptions have matched: more than a per-sample subscription
    holds (5000 samples). The bag still holds every sample (from the blocks); the analyzer's
    point, if it misses samples, says how many and is not identified."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock

    from blade_analysis.bag import read_measurements
    from blade_sim.ros import interfaces as itf

    programme = tmp_path / "programme.yaml"
    programme.write_text("points:\n  - {airspeed: 15.0, dwell: 20.0, excitation: "
                         "{type: pluck, amplitude: 0.0175, start: 0.5}}\n")
    bag = tmp_path / "bag"

    def start(module: str, *args: str) -> subprocess.Popen:
        return subprocess.Popen([sys.executable, "-P", "-m", module, "--ros-args", *args],
                                env=dict(os.environ), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)

    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ["ROS_DOMAIN_ID"]),
               signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    probe = Node("stall_probe", context=context)
    points: list = []
    events: list = []
    probe.create_subscription(DiagnosticArray, itf.POINTS, points.append, itf.RESULT_QOS)
    probe.create_subscription(DiagnosticArray, itf.EVENTS, events.append, itf.EVENT_QOS)
    sim_time = [0.0]
    probe.create_subscription(Clock, itf.CLOCK, lambda m: sim_time.__setitem__(
        0, max(sim_time[0], itf.stamp_to_ns(m.clock) * 1e-9)), itf.CLOCK_QOS)
    executor.add_node(probe)

    def spin_until(predicate, what: str) -> None:
        def step() -> bool:
            executor.spin_once(timeout_sec=0.05)
            return bool(predicate())
        wait_until(step, what, period=0.0)

    def heard(name: str) -> bool:
        return any(s.name == itf.EVENT_NAMES[name] for m in events for s in m.status)

    recorder = start("blade_analysis.ros.recorder", "-p", f"output:={bag}", "-p",
                     "topics:=['/blade/measurements']", "-p", "discovery_period:=0.1")
    analyzer = start("blade_analysis.ros.analyzer", "-p", "input:=samples", "-p",
                     "min_dwell:=1.0")
    simulator = start("blade_sim.ros.simulator", "-p", "airspeed:=15.0", "-p",
                      "rate_factor:=1.0", "-p", "wait_for_subscribers:=2", "-p",
                      "wait_for_horizon:=true", "-p", "airspeed_ramp_rate:=15.0")
    excitation = start("blade_excitation.ros.excitation", "-p", f"programme_file:={programme}",
                       "-p", "start_time:=0.0", "-p", "stop_at_end:=true", "-p",
                       "wait_for_subscribers:=1")
    procs = [recorder, analyzer, simulator, excitation]
    try:
        spin_until(lambda: heard("configuration"), "the rig's first sample")
        # both readers' subscriptions matched, the recorder's to the blocks too (a reader
        # stopped before its match gets nothing of what was published meanwhile)
        spin_until(lambda: sim_time[0] >= 1.0
                   and probe.count_subscribers(itf.MEASUREMENT_BLOCKS) >= 1,
                   "the rig at 1 s with the recorder on its blocks")
        for p in (analyzer, recorder):
            os.kill(p.pid, signal.SIGSTOP)
        try:
            # 12 s of wall time: more than a per-sample subscription holds (5000 samples at
            # 1 kHz, and the publisher's history); not "until the rig has run 12 s": the rig's
            # reliable writers hold it back while the readers are stopped, and a rig made to
            # run that far past them loses blocks too (the bag then has holes: a limit found
            # here, see the closing note of issue 26)
            deliberate_delay(12.0)
        finally:
            for p in (analyzer, recorder):
                os.kill(p.pid, signal.SIGCONT)
        spin_until(lambda: heard("finished"), "the rig to finish")
        spin_until(lambda: points, "the analyzer's point")
    finally:
        for p in (excitation, simulator, analyzer, recorder):
            if p.poll() is None:
                p.send_signal(signal.SIGCONT)
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=FAILSAFE)
                except subprocess.TimeoutExpired:
                    p.kill()
        executor.shutdown(timeout_sec=2.0)
        probe.destroy_node()
        rclpy.try_shutdown(context=context)
    assert [p.returncode for p in procs] == [0, 0, 0, 0], [p.stdout.read() for p in procs]
    data = read_measurements(bag)
    grid = np.round(data.stamps * 1000).astype(int)
    assert grid[0] == 1 and np.all(np.diff(grid) == 1), "the bag has holes"
    keys = {kv.key: kv.value for kv in points[-1].status[0].values}
    # what the analyzer misses depends on how far Fast-DDS's reliable writers let the rig run
    # past its stopped readers (0 to several thousand samples here): whatever it is, a point
    # that misses samples says how many and is not identified, and one that misses none is
    missing = int(keys.get("missing_samples", "0"))
    print("samples the analyzer missed:", missing)
    assert (missing > 0) == (keys["motion"] == "incomplete"), keys
    if missing:
        assert keys["modes"] == "0", keys           # an incomplete record is never identified


def test_a_node_on_a_cold_kernel_cache_says_it_compiles_and_stops_cleanly_on_sigint(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cold_cache")}
    proc = subprocess.Popen([sys.executable, "-P", "-m", "blade_sim.ros.simulator"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    reader = _reader(proc, lines)
    try:
        wait_until(lambda: any("compiling the single-trajectory kernel" in line
                               for line in lines) or proc.poll() is not None,
                   "the compilation notice", progress=lambda: "".join(lines))
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=FAILSAFE)
    finally:
        if proc.poll() is None:
            proc.kill()
    reader.join(timeout=10)
    output = "".join(lines)
    assert code == 0, output
    assert "SIGINT while loading the simulation kernels; stopped" in output, output
    assert "Traceback" not in output and "context is invalid" not in output, output
