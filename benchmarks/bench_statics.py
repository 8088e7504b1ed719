"""Freeplay statics: the branch-wise solve against plain Newton across the kink, in-process.

Model II, φ_a = 1.5° (half-width), stall on, type 1, θ₀ = 5° and 10°, 9-20 m/s (a freeplay
sweep's speeds). Baseline: damped Newton on the non-smooth residual
(``blade_sim.statics._newton``, what ``solve_static`` did before), which cycles across the
dead-band edge until its 60 iterations run out.

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_statics.py
"""

from __future__ import annotations

import math
import os
import platform
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from blade_sim import BladeSystem, OperatingPoint, load_blade
from blade_sim.statics import ConvergenceError, _newton, solve_static

from machine import cpu_name

SPEEDS = (9.0, 10.5, 12.0, 15.0, 20.0)


def main() -> None:
    print(f"{cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    model = load_blade("model_II", {"root.freeplay_half_width": math.radians(1.5)})
    for theta0 in (5.0, 10.0):
        systems = [BladeSystem(model, OperatingPoint(airspeed=u, setting_angle=math.radians(theta0)))
                   for u in SPEEDS]
        start = time.perf_counter()
        failed = 0
        for system in systems:
            try:
                _newton(system, None, 1e-11, 60, None)
            except ConvergenceError:
                failed += 1
        before = time.perf_counter() - start
        start = time.perf_counter()
        pitches = [math.degrees(solve_static(system).root_pitch) for system in systems]
        after = time.perf_counter() - start
        print(f"theta0 = {theta0:g} deg, {len(SPEEDS)} speeds: plain Newton {before:.3f} s "
              f"({failed} not converged; baseline), branch-wise {after:.3f} s "
              f"({before / after:.1f}x faster, all converged); root pitch "
              + ", ".join(f"{p:.3f}" for p in pitches) + " deg")


if __name__ == "__main__":
    main()
