"""Core integration speed: simulated seconds per wall second, against solve_ivp in-process.

Case: model II, ONERA stall on, freeplay φ_a = 1.5°, θ₀ = 10°, U = 12 m/s, pluck 2° (a stalled
freeplay LCO; see tests/unit/blade_sim/test_dynamics.py). Baseline: scipy solve_ivp RK45,
rtol 1e-8, atol 1e-10, on the same right-hand side (no event location), same process.

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_core.py
"""

from __future__ import annotations

import math
import os
import platform
import time

import numpy as np
from scipy.integrate import solve_ivp

from blade_sim import BladeSystem, OperatingPoint, load_blade, simulate

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def main() -> None:
    model = load_blade("model_II", {"root.freeplay_half_width": math.radians(1.5)})

    def system() -> BladeSystem:
        return BladeSystem(model, OperatingPoint(airspeed=12.0, setting_angle=math.radians(10)))

    sys_ = system()
    y0 = sys_.pluck_state(math.radians(2))
    # warm-up
    sys_.rhs(0.0, y0)
    duration = 2.0
    result = simulate(sys_, duration, initial_state=y0)
    ours = result.realtime_factor
    rhs_calls = 4 * result.substeps * (result.time.size - 1)

    base_duration = 0.5
    counter = {"n": 0}

    def rhs(t, y):
        counter["n"] += 1
        return sys_.rhs(t, y)

    start = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, base_duration), y0, method="RK45", rtol=1e-8, atol=1e-10)
    base_wall = time.perf_counter() - start
    baseline = base_duration / base_wall

    start = time.perf_counter()
    for _ in range(2000):
        sys_.rhs(0.1, y0)
    rhs_us = (time.perf_counter() - start) / 2000 * 1e6

    print(f"machine: {_cpu()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"numpy {np.__version__}")
    print("case: model II, stall + freeplay 1.5 deg, theta0 = 10 deg, U = 12 m/s, 1 kHz grid")
    print(f"fixed-step RK4 ({result.substeps} substeps/sample, event location): "
          f"{ours:.3f} simulated s per wall s ({duration:g} s simulated, {result.wall_time:.2f} s wall, "
          f"{result.freeplay_crossings} freeplay events, status {result.status})")
    print(f"baseline solve_ivp RK45 rtol 1e-8: {baseline:.3f} simulated s per wall s "
          f"({counter['n']} rhs calls for {base_duration:g} s, status {sol.status})")
    print(f"ratio ours/baseline: {ours / baseline:.2f}x")
    print(f"right-hand side: {rhs_us:.1f} us per call; {rhs_calls} calls per run "
          f"-> {rhs_calls * rhs_us * 1e-6 / result.wall_time * 100:.0f} % of the RK4 wall time")


if __name__ == "__main__":
    main()
