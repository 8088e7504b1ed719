"""Real-time mode: latency from the simulator to a subscriber, and lost samples, at 1 kHz.

simulator (rate factor 1) + analyzer + a probe subscriber, one process. For each sample the probe
records arrival (monotonic wall clock) minus the wall time at which the sample was due
(the simulator's pacing origin + simulated time): the publication delay of the tick plus the
transport and executor delay. Reported per tick rate: p50, p99 and max, and lost samples.
The baseline is the default tick rate (50 Hz) in the same run.

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_latency.py [SECONDS]
"""

from __future__ import annotations

import os
import platform
import sys
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", "92")

import numpy as np
from sensor_msgs.msg import JointState

from blade_analysis.ros.analyzer import AnalyzerNode
from blade_sim.ros import interfaces as itf
from blade_sim.ros.harness import RosHarness
from blade_sim.ros.simulator import SimulatorNode


def run(tick_rate: float, seconds: float) -> tuple[np.ndarray, int, int]:
    h = RosHarness()
    arrivals: list[tuple[float, float]] = []
    try:
        probe = h.probe()
        probe.create_subscription(
            JointState, itf.MEASUREMENTS,
            lambda m: arrivals.append((time.monotonic(), itf.stamp_to_seconds(m.header.stamp))),
            itf.MEASUREMENT_QOS)
        analyzer = h.add(AnalyzerNode, use_sim_time=True, point_analysis=False)
        sim = h.add(SimulatorNode, airspeed=15.0, rate_factor=1.0, tick_rate=tick_rate,
                    initial_root_pitch=0.0175, wait_for_subscribers=2)
        h.spin_until(lambda: sim.rig.time >= seconds, seconds + 30.0)
        h.spin_for(0.5)
        origin_wall, origin_sim = sim._wall_start, sim._sim_start
        data = np.array(arrivals)
        due = origin_wall + (data[:, 1] - origin_sim)
        latency = data[:, 0] - due
        grid = np.round(data[:, 1] * 1000).astype(int)
        lost = int(grid[-1] - grid[0] + 1 - np.unique(grid).size)
        return latency[data[:, 1] > origin_sim], lost, analyzer.stream.rolling.gaps
    finally:
        h.close()


def main() -> None:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}; {seconds:g} s at 1 kHz, real time")
    print(f"{'tick rate':>9} {'p50 ms':>7} {'p99 ms':>7} {'max ms':>7} {'lost':>5} "
          f"{'missing (analyzer)':>18} {'p99 vs 50 Hz':>12}")
    base = None
    for tick in (50.0, 200.0, 500.0):
        lat, lost, gaps = run(tick, seconds)
        p50, p99, top = (float(np.percentile(lat, q)) * 1e3 for q in (50, 99, 100))
        base = base or p99
        print(f"{tick:9g} {p50:7.2f} {p99:7.2f} {top:7.2f} {lost:5d} {gaps:18d} "
              f"{p99 / base:11.2f}x", flush=True)


if __name__ == "__main__":
    main()
