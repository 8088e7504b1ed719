"""Node-suite throughput in one process, per-sample messages against blocks of samples.

simulator + excitation (4.3 Hz cam sine) + analyzer (+ a counting subscriber), one
SingleThreadedExecutor, 1 kHz sampling, WALL_SECONDS of wall time per row:

* ``samples``: one sensor_msgs/JointState per sample on /blade/measurements (the tools' topic);
* ``blocks``: std_msgs/Float64MultiArray blocks of a fixed ``block_samples`` on
  /blade/measurement_blocks (``publish_samples:=false``, analyzer ``input:=blocks``), plus the
  recorder writing an mcap bag of the blocks: 20 samples per block (the simulator's default)
  and 100 (a fast campaign's).

For each rate factor: achieved simulated seconds per wall second and lost samples (the probe's
stamp grid; the analyzer's own count). The baseline is rate factor 1 of the same stream in the
same run.

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_nodes.py
"""

from __future__ import annotations

import os
import platform
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", "91")

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from blade_analysis.ros.analyzer import AnalyzerNode
from blade_analysis.ros.recorder import RecorderNode
from blade_excitation.ros.excitation import ExcitationNode
from blade_sim.ros import interfaces as itf
from blade_sim import wire
from blade_sim.ros.harness import RosHarness
from blade_sim.ros.simulator import SimulatorNode

WALL_SECONDS = 6.0


def run(rate: float, stream: str, block_samples: int = 20) -> tuple[float, int, int, int]:
    h = RosHarness()
    stamps: list[int] = []
    try:
        blocks = stream == "blocks"
        probe = h.probe()
        if blocks:
            folder = tempfile.mkdtemp()
            h.add(RecorderNode, use_sim_time=True, output=str(Path(folder) / "bag"),
                  topics=[itf.MEASUREMENT_BLOCKS], discovery_period=0.1)
            probe.create_subscription(
                Float64MultiArray, itf.MEASUREMENT_BLOCKS,
                lambda m: stamps.extend(int(round(r[0] * 1e9))
                                        for r in wire.block_rows(m)[1].tolist()),
                itf.BLOCK_QOS)
        else:
            probe.create_subscription(
                JointState, itf.MEASUREMENTS,
                lambda m: stamps.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
                itf.MEASUREMENT_QOS)
        analyzer = h.add(AnalyzerNode, use_sim_time=True, input=stream, point_analysis=False)
        sim = h.add(SimulatorNode, airspeed=15.0, rate_factor=rate, initial_root_pitch=0.0175,
                    publish_samples=not blocks, wait_for_subscribers=3 if blocks else 2,
                    block_samples=block_samples, tick_rate=50.0)   # a fast campaign's ticks
        h.add(ExcitationNode, use_sim_time=True, type="sine", amplitude=0.005, frequency=4.3)
        h.spin_until(lambda: sim.rig.time > 0.2, 10.0)  # discovery and start-up
        t_sim0, wall0 = sim.rig.time, time.monotonic()
        h.spin_for(WALL_SECONDS)
        rtf = (sim.rig.time - t_sim0) / (time.monotonic() - wall0)
        h.pause(sim)
        h.spin_for(1.0)  # let the queues drain before counting
        published = sim.samples_published
        grid = sorted(set(stamps))
        if blocks:   # the block in progress at the pause is not published yet
            published = sim.block_samples_published
        lost = (grid[-1] - grid[0]) // 1_000_000 + 1 - len(grid) if grid else published
        return rtf, published, lost, analyzer.stream.rolling.gaps
    finally:
        h.close()


def main() -> None:
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}")
    print(f"{'stream':>10} {'rate factor':>11} {'achieved RTF':>12} {'published':>10} "
          f"{'lost (probe)':>12} {'missing (analyzer)':>18} {'vs real time':>12}")
    for stream, size, rates in (("samples", 1, (1.0, 3.0, 5.0)),
                                ("blocks", 20, (1.0, 5.0, 10.0, 20.0, 0.0)),
                                ("blocks", 100, (1.0, 20.0, 0.0))):
        baseline = None
        for rate in rates:
            rtf, published, lost, gaps = run(rate, stream, size)
            baseline = baseline or rtf
            label = "unpaced" if rate == 0 else f"{rate:g}"
            name = stream if stream == "samples" else f"blocks/{size}"
            print(f"{name:>10} {label:>11} {rtf:12.2f} {published:10d} {lost:12d} {gaps:18d} "
                  f"{rtf / baseline:11.2f}x", flush=True)


if __name__ == "__main__":
    sys.exit(main())
