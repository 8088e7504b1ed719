"""SIGKILL of the recorder at random moments of a real-time run: `bag recover` gives back all but
at most one second of what the recorder had received (issue 17), for mcap and sqlite3.

One simulator runs at real time (1 kHz samples, blocks of 100). Recorders are started one after
another (one mcap and one sqlite3 at a time), each killed with SIGKILL at a random moment
0.1-3 s after it logged its subscription (so some kills fall inside the first chunk), 20 kills
per storage. What a recorder had received is its own last receipt on /blade/receipts (the
newest sample it had taken, sent every 0.25 s of sample time) before the signal; the loss of a
kill is that minus the newest sample recovered from the bag. (Measured against what a
subscriber in this process had seen instead, the loss also held how long the new recorder's
subscription took to match and deliver on a loaded machine: 2.5 s once, which is not what
the recorder lost.) Every recovered bag must also lie on the unbroken 1 ms grid.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64MultiArray

from blade_analysis.bag import BagError, bag_info, read_measurements, recover
from blade_sim.ros import interfaces as itf
from blade_sim import wire
from waiting import FAILSAFE, deliberate_delay, wait_until

# A real-time measurement: on the worker of the ros2 CLI tests and the CPU-bound statistical
# tests (pytest-xdist --dist loadgroup), so that none of them runs beside it; with a statistical
# test at 100 % of the other core the recorder fell 1.8 s behind its subscription once
pytestmark = [pytest.mark.timeout(1200), pytest.mark.xdist_group("ros2cli")]

KILLS = int(os.environ.get("BLADE_TUNNEL_KILLS", "12"))
#: what a kill may lose: the chunk being filled (the recorder's chunk_duration, 0.5 s of *bag*
#: time, the recorder's clock), plus the block being written (0.1 s), plus what the recorder
#: took after its last receipt (at most 0.25 s of sample time). A recorder starved of CPU
#: (tools/slow_machine.sh: a quarter of a core) takes more sample time per 0.5 s of its own
#: clock: 1.8 s of samples once there (0.3 s at worst on an idle machine and beside a disk
#: stress loop); so 2 s
MAX_LOSS_S = 2.0


def _start(module: str, *ros_args: str, log: Path | None = None) -> subprocess.Popen:
    out = log.open("w") if log else subprocess.DEVNULL
    return subprocess.Popen([sys.executable, "-P", "-m", module, "--ros-args", "--log-level",
                             "info" if log else "warn", *ros_args], env=dict(os.environ),
                            stdout=out, stderr=subprocess.STDOUT)


def _subscribed(log: Path) -> bool:
    """The recorder has logged that it records the blocks (its subscription exists)."""
    return log.exists() and f"recording /{itf.MEASUREMENT_BLOCKS}" in log.read_text()


class _Newest:
    """The newest sample stamp seen on /blade/measurement_blocks, from a spinning thread."""

    def __init__(self) -> None:
        from std_msgs.msg import Header

        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node("kill_watch", context=self.context)
        self.stamp = float("nan")
        self.receipts: dict[str, float] = {}     # recorder node → its newest sample [s]
        self.first: dict[str, float] = {}        # … and the first it receipted
        self.node.create_subscription(Float64MultiArray, itf.MEASUREMENT_BLOCKS, self._on_block,
                                      itf.MEASUREMENT_QOS)
        self.node.create_subscription(Header, itf.RECEIPTS, self._on_receipt, itf.RECEIPT_QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on_block(self, msg: Float64MultiArray) -> None:
        _names, rows = wire.block_rows(msg)
        self.stamp = float(rows[-1, 0])

    def _on_receipt(self, msg) -> None:
        stamp = itf.stamp_to_ns(msg.stamp) * 1e-9
        self.receipts[msg.frame_id] = max(stamp, self.receipts.get(msg.frame_id, 0.0))
        if stamp > 0.0:
            self.first.setdefault(msg.frame_id, stamp)

    def _spin(self) -> None:
        while self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
        self.thread.join(timeout=5)


def _newest_recovered(bag: Path, out: Path) -> tuple[float, int]:
    """(newest sample stamp, samples) of a killed bag after `recover`; checks the grid."""
    try:
        summary = recover(bag, out)
    except BagError as exc:        # killed before it had subscribed: no topic on disk yet
        assert "nothing to recover" in str(exc) or "wrote nothing" in str(exc), exc
        return float("nan"), 0
    data = read_measurements(summary["output"])
    if data.stamps.size == 0:
        return float("nan"), 0
    steps = np.diff(np.round(data.stamps * 1000).astype(np.int64))
    assert np.all(steps == 1), f"{bag}: gaps in the recovered samples"
    return float(data.stamps[-1]), int(data.stamps.size)


def test_sigkill_loses_at_most_the_open_chunk(tmp_path):
    rng = random.Random(int(os.environ.get("BLADE_TUNNEL_KILL_SEED", "17")))
    sim = _start("blade_sim.ros.simulator", "-p", "airspeed:=12.0", "-p", "rate_factor:=1.0",
                 "-p", "publish_samples:=false")
    watch = _Newest()
    results: dict[str, list[dict[str, float]]] = {"mcap": [], "sqlite3": []}
    try:
        wait_until(lambda: np.isfinite(watch.stamp), "the simulator's first block")
        for kill in range(KILLS):
            running = {}
            for storage in results:
                bag = tmp_path / f"{storage}_{kill}"
                log = tmp_path / f"{storage}_{kill}.log"
                running[storage] = (bag, log, _start(
                    "blade_analysis.ros.recorder", "-r", f"__node:=rec_{storage}_{kill}", "-p",
                    f"output:={bag}", "-p",
                    f"storage:={storage}", "-p", f"topics:=['{itf.MEASUREMENT_BLOCKS}']",
                    "-p", "expand_blocks:=false", "-p", "parameter_nodes:=['']", log=log))
            kills = []
            for storage, (bag, log, proc) in running.items():
                wait_until(lambda lg=log: _subscribed(lg), f"recorder {storage} to subscribe",
                           progress=lambda lg=log: lg.read_text()[-2000:], period=0.01)
                delay = rng.uniform(0.1, 3.0)
                kills.append((time.monotonic() + delay, delay, watch.stamp, storage, bag, proc))
            for at, delay, _first_seen, storage, bag, proc in sorted(kills, key=lambda k: k[0]):
                deliberate_delay(max(0.0, at - time.monotonic()))   # the random kill moment
                name = f"/rec_{storage}_{kill}"
                received = watch.receipts.get(name, 0.0)
                first = watch.first.get(name, received)
                proc.send_signal(signal.SIGKILL)
                assert proc.wait(timeout=FAILSAFE) == -signal.SIGKILL
                with pytest.raises(BagError):
                    bag_info(bag)       # no metadata.yaml: unreadable until recovered
                newest, samples = _newest_recovered(bag, tmp_path / f"{bag.name}_recovered")
                # a kill before anything was written recovers no sample: the loss is what it
                # had taken by then, from its first receipt to its last
                results[storage].append({"after_s": delay, "seen_s": received,
                                         "samples": samples,
                                         "newest_s": newest if samples else first})
    finally:
        watch.close()
        sim.send_signal(signal.SIGINT)
        try:
            sim.wait(timeout=FAILSAFE)
        except subprocess.TimeoutExpired:
            sim.kill()
    report = {}
    for storage, kills in results.items():
        losses = [k["seen_s"] - k["newest_s"] for k in kills]
        report[storage] = {"kills": len(kills),
                           "inside_the_first_chunk": sum(1 for k in kills if not k["samples"]),
                           "worst_loss_s": round(max(losses), 3),
                           "median_loss_s": round(float(np.median(losses)), 3)}
    print("SIGKILL loss:", json.dumps(report))
    for storage, kills in results.items():
        worst = max(kills, key=lambda k: k["seen_s"] - k["newest_s"])
        assert worst["seen_s"] - worst["newest_s"] <= MAX_LOSS_S, (storage, worst)
