"""Node-suite throughput: simulator + excitation + analyzer (+ a counting subscriber) in one
process, JointState per sample at 1 kHz. For each rate factor: achieved simulated seconds per
wall second and lost samples (the probe counts gaps in the stamp grid; the analyzer reports its
own). The baseline is rate factor 1 (real time) in the same run.

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_nodes.py
"""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", "91")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "integration"))

from ros_harness import RosHarness  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from blade_analysis.ros.analyzer import AnalyzerNode  # noqa: E402
from blade_excitation.ros.excitation import ExcitationNode  # noqa: E402
from blade_sim.ros import interfaces as itf  # noqa: E402
from blade_sim.ros.simulator import SimulatorNode  # noqa: E402

WALL_SECONDS = 6.0


def run(rate: float) -> tuple[float, int, int, int, int]:
    h = RosHarness()
    try:
        sim = h.add(SimulatorNode, airspeed=15.0, rate_factor=rate, initial_root_pitch=0.0175)
        h.add(ExcitationNode, use_sim_time=True, type="sine", amplitude=0.005, frequency=4.3)
        analyzer = h.add(AnalyzerNode, use_sim_time=True)
        probe = h.probe()
        stamps: list[int] = []
        probe.create_subscription(
            JointState, itf.MEASUREMENTS,
            lambda m: stamps.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
            itf.MEASUREMENT_QOS)
        h.spin_for(1.0)  # discovery and start-up
        t_sim0, wall0 = sim.integrator.time, time.monotonic()
        n0 = len(stamps)
        h.spin_for(WALL_SECONDS)
        sim.set_parameters([__import__("rclpy").parameter.Parameter("rate_factor", value=1e-3)])
        rtf = (sim.integrator.time - t_sim0) / (time.monotonic() - wall0)
        h.spin_for(0.5)  # let the queues drain before counting
        received = len(stamps) - n0
        published = sim.samples_published
        grid = sorted(set(stamps))
        lost = (grid[-1] - grid[0]) // 1_000_000 + 1 - len(grid) if grid else published
        return rtf, published, received, lost, analyzer.analyzer.gaps
    finally:
        h.close()


def main() -> None:
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}")
    baseline = None
    print(f"{'rate factor':>11} {'achieved RTF':>12} {'published':>10} {'lost (probe)':>12} "
          f"{'missing (analyzer)':>18} {'vs real time':>12}")
    for rate in (1.0, 2.0, 3.0, 5.0, 0.0):
        rtf, published, _received, lost, gaps = run(rate)
        baseline = baseline or rtf
        label = "unpaced" if rate == 0 else f"{rate:g}"
        print(f"{label:>11} {rtf:12.2f} {published:10d} {lost:12d} {gaps:18d} "
              f"{rtf / baseline:11.2f}x")


if __name__ == "__main__":
    main()
