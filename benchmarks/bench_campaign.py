"""What the schedule horizon costs a fast campaign: the same campaign with the simulator
following the horizon (the default: deterministic) and running ahead of it (the baseline),
alternately in this process.

For each pace: the campaign's wall time (the nodes' run, from start to the rig's finished
event, without the theory and the report), the simulated seconds per wall second, the late
commands, and the ratio horizon / baseline (goal: ≤ 1.10). Without the horizon a fast run can
pass commands it has not received yet; the count of late commands shows it.

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_campaign.py \
          [CAMPAIGN] [REPEATS]
"""

from __future__ import annotations

import dataclasses
import os
import statistics
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", "92")

from blade_tunnel.campaign import load_campaign
from blade_tunnel.ros.campaign import run_campaign

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import cpu_name


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "01_model_II_flutter_search"
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    base = load_campaign(name)
    print(f"{cpu_name()}, {os.cpu_count()} cores; campaign {base.name}, {repeats} repeats "
          "(medians)")
    print(f"{'pace':>8} {'horizon':>8} {'wall s':>8} {'sim s':>8} {'sim/wall':>9} "
          f"{'late':>5} {'ratio':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        for pace in (20.0, 0.0):
            campaign = dataclasses.replace(base, mode="fast", rate_factor=pace)
            rows: dict[bool, list] = {True: [], False: []}
            for k in range(repeats):
                for horizon in (False, True):
                    out = run_campaign(campaign, Path(tmp) / f"{pace}-{k}-{horizon}",
                                       echo=lambda _line: None, horizon=horizon)
                    rows[horizon].append((out.wall_time, out.simulated_time, out.late_commands))
            medians = {}
            for horizon in (False, True):
                wall = statistics.median(r[0] for r in rows[horizon])
                sim = statistics.median(r[1] for r in rows[horizon])
                late = max(r[2] or 0 for r in rows[horizon])
                medians[horizon] = wall
                ratio = f"{wall / medians[False]:6.3f}" if horizon else "1.000"
                label = "unpaced" if pace == 0 else f"{pace:g}x"
                print(f"{label:>8} {'on' if horizon else 'off':>8} {wall:8.2f} {sim:8.2f} "
                      f"{sim / wall:9.2f} {late:5d} {ratio:>6}")


if __name__ == "__main__":
    main()
