"""Map throughput: `blade_tunnel.maps.run_map` on a local Dask cluster of 1 and of 2 workers, and
serially in this process (the baseline), on the same map.

The map: model II, freeplay half-width 0.75°, θ₀ = 0, stall on, type 1; airspeed 8-13 m/s ×
φ_r(0) 0.5-4° (16 × 8 = 128 trajectories of 8 s), batches of 16; and the same ranges at
32 × 16 = 512 trajectories, where the cluster's start (a few seconds) is a smaller part. Wall
time from the call to the assembled table, the cluster's start and stop included.

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_map.py
"""

from __future__ import annotations

import os
import platform
import tempfile
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from blade_tunnel.maps import map_from_dict, read_results, run_map

from machine import cpu_name

MAP = {"map": "bench", "blade": "model_II", "overrides": {"root.freeplay_half_width": 0.01309},
       "axes": {"airspeed": {"start": 8.0, "stop": 13.0, "num": 16},
                "initial_root_pitch_deg": {"start": 0.5, "stop": 4.0, "num": 8}},
       "duration": 8.0, "settle": 4.0, "channel": "root_pitch", "batch_size": 16}


def timed(workers: int, size: dict) -> tuple[float, object]:
    spec = map_from_dict({**MAP, "axes": {
        "airspeed": {**MAP["axes"]["airspeed"], "num": size["airspeed"]},
        "initial_root_pitch_deg": {**MAP["axes"]["initial_root_pitch_deg"],
                                   "num": size["initial_root_pitch_deg"]}}})
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        run_map(spec, folder, workers=workers, plots=False)
        wall = time.perf_counter() - start
        return wall, read_results(folder)


def main() -> None:
    print(f"{cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    small = {"airspeed": 16, "initial_root_pitch_deg": 8}
    timed(0, small)                                  # compile / load the kernels once
    for size in (small, {"airspeed": 32, "initial_root_pitch_deg": 16}):
        count = size["airspeed"] * size["initial_root_pitch_deg"]
        trajectory_seconds = count * MAP["duration"]
        print(f"\n{count} trajectories of {MAP['duration']:g} s:")
        serial, table = timed(0, size)
        print(f"  serial (baseline): {serial:.2f} s, {trajectory_seconds / serial:.0f} "
              "trajectory-s/s")
        walls = {}
        for workers in (1, 2):
            wall, other = timed(workers, size)
            walls[workers] = wall
            print(f"  local cluster, {workers} worker(s): {wall:.2f} s, "
                  f"{trajectory_seconds / wall:.0f} trajectory-s/s, {serial / wall:.2f}x serial; "
                  f"table {'identical' if other.equals(table) else 'DIFFERENT'}")
        print(f"  2 workers against 1: {walls[1] / walls[2]:.2f}x")


if __name__ == "__main__":
    main()
