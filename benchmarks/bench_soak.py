"""Soak: simulator + analyzer + recorder at 1 kHz in real time (default 10 minutes).

Reports samples published vs recorded (and gaps in the bag's grid), the analyzer's missing
count, the exactness of the stamp grid, the process RSS at start and end, and the latency from
simulator to a probe subscriber over the whole run (as bench_latency.py: arrival minus the wall
time the sample was due), at the given tick rate (default 200 Hz, what real-time campaigns use).

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_soak.py [minutes [tick_rate]]
"""

from __future__ import annotations

import os
import platform
import resource
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", "92")

import numpy as np
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from blade_analysis.bag import read_measurements
from blade_analysis.ros.analyzer import AnalyzerNode
from blade_analysis.ros.recorder import RecorderNode
from blade_sim.ros import interfaces as itf
from blade_sim.ros.harness import RosHarness
from blade_sim.ros.simulator import SimulatorNode


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main() -> None:
    minutes = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    tick_rate = float(sys.argv[2]) if len(sys.argv) > 2 else 200.0
    bag = Path(tempfile.mkdtemp(prefix="blade_soak_")) / "bag"
    h = RosHarness()
    # arrival (monotonic) and stamp of every sample, preallocated so that the probe's own data
    # does not show in the RSS figures
    arrivals = np.full((int(minutes * 60_000) + 10_000, 2), np.nan)
    count = [0]

    def arrived(msg: JointState) -> None:
        if count[0] < arrivals.shape[0]:
            arrivals[count[0]] = time.monotonic(), itf.stamp_to_seconds(msg.header.stamp)
            count[0] += 1

    # pacing origins (wall, simulated) over the run: the simulator re-bases its origin when a
    # tick hits its duty cap (it does not try to catch up), and a sample is due by the origin in
    # effect when it was integrated
    origins: list[tuple[float, float]] = []

    def note_origin() -> None:
        origin = (sim._wall_start, sim._sim_start)
        if not origins or origins[-1] != origin:
            origins.append(origin)

    try:
        probe = h.probe()
        probe.create_subscription(JointState, itf.MEASUREMENTS, arrived, itf.MEASUREMENT_QOS)
        recorder = h.add(RecorderNode, use_sim_time=True, output=str(bag),
                         topics=[itf.MEASUREMENTS], discovery_period=0.1)
        analyzer = h.add(AnalyzerNode, use_sim_time=True)
        sim = h.add(SimulatorNode, airspeed=14.0, rate_factor=1.0, wait_for_subscribers=3,
                    tick_rate=tick_rate, noise_angle=1e-5, noise_seed=1)
        h.spin_until(lambda: sim.samples_published > 0, 30.0)
        rss0, wall0 = rss_mb(), time.monotonic()

        def finished() -> bool:
            note_origin()
            return sim.rig.time >= minutes * 60.0

        h.spin_until(finished, minutes * 60.0 + 120.0)
        wall = time.monotonic() - wall0
        sim.set_parameters([Parameter("rate_factor", value=1e-6)])
        h.spin_for(1.0)
        rss1 = rss_mb()
        published = sim.samples_published
        recorder.destroy_node()
        h.executor.remove_node(recorder)
        h.nodes.remove(recorder)
        data = read_measurements(bag)
        grid = np.round(data.stamps * 1000).astype(int)
        diffs = np.diff(grid)
        print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
              f"{platform.python_version()}")
        print(f"simulated {sim.rig.time:.1f} s in {wall:.1f} s wall "
              f"(real-time factor {sim.rig.time / wall:.4f})")
        print(f"published {published}, recorded {data.stamps.size}, bag grid gaps "
              f"{int(np.sum(diffs != 1))}, duplicates {int(np.sum(diffs == 0))}, "
              f"analyzer missing {analyzer.stream.rolling.gaps}")
        print(f"RSS start {rss0:.1f} MB, end {rss1:.1f} MB")
        got = arrivals[:count[0]]
        walls, sims = np.array(origins).T
        which = np.searchsorted(sims, got[:, 1], side="left") - 1   # origin_sim < stamp
        paced = which >= 0
        due = walls[which[paced]] + (got[paced, 1] - sims[which[paced]])
        latency = (got[paced, 0] - due) * 1e3
        print(f"tick rate {tick_rate:g} Hz; probe received {count[0]}; pacing origin re-based "
              f"{len(origins) - 1} times; latency simulator -> probe over {latency.size} "
              f"samples: p50 {np.percentile(latency, 50):.2f} ms, p99 "
              f"{np.percentile(latency, 99):.2f} ms, max {latency.max():.2f} ms")
        worst = np.argsort(latency)[-5:][::-1]
        print("  worst latencies: " + ", ".join(
            f"{latency[i]:.1f} ms at t = {got[paced][i, 1]:.3f} s" for i in worst))
        print("  re-based at t = " + ", ".join(f"{s:.2f}" for s in sims[1:20]) +
              (" ..." if sims.size > 20 else "") + " s")
    finally:
        h.close()


if __name__ == "__main__":
    main()
