"""`ros2 topic hz /blade/measurements` against the pace the rig kept, with the upstream ROS 2
command line (what the README's "ROS 2 nodes" section claims for it; no test asserts a rate).

A scratch venv (tests/e2e/ros2cli.py: a normal install of this project and the ros2 wheels from
``../shared/ros2cli-jazzy``) runs ``ros2 run blade_sim simulator`` at real time; ``ros2 topic hz
--window 2000`` listens for ``SECONDS`` of wall time, ``TRIES`` times. For each try: the rig's
pace over the window (from ``/clock``), the tool's best and median 2000-message average, and
their ratio to the true rate (1000 Hz × pace). The baseline is the true rate of the same run.

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_ros2_cli.py
"""

from __future__ import annotations

import os
import platform
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", "92")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "e2e"))

from machine import cpu_name
from ros2cli import ROS2CLI, Ros2, make_ros2_venv

SECONDS = 8.0
TRIES = 3


def sim_time(ros2: Ros2) -> float:
    text = ros2.run("topic", "echo", "--once", "/clock", check=True).stdout
    return int(re.search(r"sec: (\d+)", text).group(1)) + \
        int(re.search(r"nanosec: (\d+)", text).group(1)) * 1e-9


def main() -> None:
    if not ROS2CLI.is_dir():
        print(f"bench_ros2_cli: {ROS2CLI} is absent (no ../shared): nothing to measure")
        return
    print(f"bench_ros2_cli on {cpu_name()} ({os.cpu_count()} CPUs, {platform.machine()})")
    ros2 = make_ros2_venv(Path(tempfile.mkdtemp(prefix="bench_ros2_")))
    sim = ros2.start("run", "blade_sim", "simulator", "--ros-args", "-p", "airspeed:=12.0")
    try:
        while "/simulator" not in ros2.run("node", "list").stdout:
            time.sleep(0.3)
        print(f"{'try':>3} {'pace':>6} {'true Hz':>8} {'best Hz':>8} {'median Hz':>9} "
              f"{'best/true':>9} {'median/true':>11}")
        for k in range(TRIES):
            clock0, wall0 = sim_time(ros2), time.monotonic()
            hz = ros2.start("topic", "hz", "/blade/measurements", "--window", "2000")
            time.sleep(SECONDS)
            Ros2.stop(hz)
            pace = (sim_time(ros2) - clock0) / (time.monotonic() - wall0)
            rates = [float(r) for r in re.findall(r"average rate: ([0-9.]+)", hz.stdout.read())]
            true = 1000.0 * pace
            if not rates:
                print(f"{k + 1:>3} {pace:6.3f} {true:8.1f}  (no rate printed)")
                continue
            best = min(rates, key=lambda r: abs(r - true))
            median = statistics.median(rates)
            print(f"{k + 1:>3} {pace:6.3f} {true:8.1f} {best:8.1f} {median:9.1f} "
                  f"{best / true:9.3f} {median / true:11.3f}")
    finally:
        Ros2.stop(sim)
        ros2.run("daemon", "stop", timeout=30)


if __name__ == "__main__":
    main()
