"""What tunnel turbulence costs: the rig with and without Dryden gusts, and the analysis of a
turbulence point (output-only SSI-cov over 118 s) against a pluck point (free decay).

Cases: model II, θ₀ = 0, attached flow, type 0, 18 m/s, 1 kHz; turbulence 0.5 %, L_u = 0.2 m.
Baselines in the same process: the rig without turbulence; the analysis of a 3 s pluck point.

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_turbulence.py
"""

from __future__ import annotations

import math
import os
import platform
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from blade_analysis.points import PointSettings, TestPoint, analyze_point
from blade_sim.interface import PLUCK_JOINT
from blade_sim.params import load_blade
from blade_sim.rig import Command, Rig, RigConfig
from blade_sim.turbulence import Turbulence

from machine import cpu_name

SECONDS = 60.0


def _rig(turbulence: Turbulence) -> Rig:
    return Rig(RigConfig(load_blade("model_II"), airspeed=18.0, stall=False,
                         geometric_nonlinearity=False, turbulence=turbulence))


def rig_rate(turbulence: Turbulence, repeats: int = 3) -> float:
    """Best simulated seconds per wall second over ``repeats`` runs of ``SECONDS``."""
    _rig(turbulence).advance(1000)                       # compile / load the kernels
    best = math.inf
    for _ in range(repeats):
        rig = _rig(turbulence)
        start = time.perf_counter()
        rig.advance(int(SECONDS * rig.fs))
        best = min(best, time.perf_counter() - start)
    return SECONDS / best


def analysis_time(point: TestPoint, repeats: int = 3) -> float:
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        analyze_point(point, PointSettings())
        best = min(best, time.perf_counter() - start)
    return best


def _point(rig: Rig, seconds: float) -> TestPoint:
    samples = rig.advance(int(seconds * rig.fs))
    data = {c: samples.values[:, i] for i, c in enumerate(rig.channels)}
    return TestPoint(0, 18.0, rig.fs, samples.times, data)


def main() -> None:
    print(f"{cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    calm = rig_rate(Turbulence())
    gusty = rig_rate(Turbulence(0.005, 0.2, 1))
    print(f"rig, 18 m/s, {SECONDS:g} s: no turbulence {calm:.1f} sim s / wall s (baseline); "
          f"turbulence {gusty:.1f} ({gusty / calm:.3f} x baseline)")
    pluck = _rig(Turbulence())
    pluck.schedule(Command(PLUCK_JOINT, math.radians(1.0), 0))
    t_pluck = analysis_time(_point(pluck, 3.0))
    t_random = analysis_time(_point(_rig(Turbulence(0.005, 0.2, 1)), 120.0))
    print(f"point analysis: 3 s pluck {1e3 * t_pluck:.1f} ms (baseline); 120 s turbulence "
          f"(SSI-cov) {1e3 * t_random:.1f} ms ({t_random / t_pluck:.2f} x baseline)")


if __name__ == "__main__":
    main()
