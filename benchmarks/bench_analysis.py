"""Signal-analysis cost: one 10 s window of 4 channels at 1 kHz (the budget is 20 ms).

Cases, all on data from the model core (model II) with sensor noise, timed in this process:

* ``rolling``: the analyzer's rolling metrics (RollingAnalyzer.compute: Welch PSD, peak,
  growth, bounds) over a 10 s window of 4 channels;
* ``point, LCO``: blade_analysis.points.analyze_point on a 10 s freeplay LCO (φ_a = 1.5° full
  gap, U = 10.5 m/s): spectra, envelope growth, LCO bounds and phases, classification;
* ``point, pluck decay``: analyze_point on a 10 s record with a pluck at 15 m/s (stabilised
  matrix pencil over 11 orders on 4 channels, envelope margin);
* ``flutter monitor``: mode tracking and the three predictions over 4 points (Monte Carlo
  spreads included).

The baseline is ``scipy.signal.welch`` of the same 4 channels (the least any spectral analysis
of the window costs); each line prints the time, its ratio to the baseline and to the budget.

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_analysis.py
"""

from __future__ import annotations

import math
import os
import platform
import time

import numpy as np
from scipy.signal import welch

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from machine import cpu_name

from blade_analysis.points import (FlutterMonitor, PointSettings, TestPoint,
                                   analyze_point)
from blade_analysis.rolling import RollingAnalyzer
from blade_sim import BladeSystem, OperatingPoint, load_blade, simulate

CHANNELS = ("tip_twist", "tip_flap", "tip_lag", "root_pitch")
BUDGET = 0.020


def _best(fn, repeat: int = 15) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _record(model, speed, pluck_deg, seconds=10.0, seed=0):
    system = BladeSystem(model, OperatingPoint(airspeed=speed))
    run = simulate(system, seconds, initial_state=system.pluck_state(math.radians(pluck_deg)))
    rng = np.random.default_rng(seed)
    data = {c: run.channel(c)[1:] + 1e-5 * rng.standard_normal(run.time.size - 1)
            for c in CHANNELS}
    return TestPoint(0, speed, 1000.0, run.time[1:], data)


def main() -> None:
    m2 = load_blade("model_II")
    freeplay = load_blade("model_II", {"root.freeplay_half_width": math.radians(0.75)})
    decay = _record(m2, 15.0, 1.0)
    lco = _record(freeplay, 10.5, 2.0, seconds=15.0)
    block = np.column_stack([lco.data[c] for c in CHANNELS])

    baseline = _best(lambda: [welch(block[:, i], fs=1000.0, nperseg=2048) for i in range(4)])

    rolling = RollingAnalyzer(list(CHANNELS), 1000.0, 10.0)
    for k, t in enumerate(lco.times):
        rolling.add(float(t), {c: float(lco.data[c][k]) for c in CHANNELS})
    t_rolling = _best(rolling.compute)
    settings_lco = PointSettings(reference="root_pitch")
    t_lco = _best(lambda: analyze_point(lco, settings_lco), 7)
    t_decay = _best(lambda: analyze_point(decay), 7)
    monitor = FlutterMonitor()
    for k, u in enumerate((15.0, 18.0, 21.0, 24.0)):
        p = _record(m2, u, 1.0, seconds=3.0, seed=k)
        monitor.add(analyze_point(TestPoint(k, u, 1000.0, p.times, p.data)))
    t_monitor = _best(monitor.predictions, 5)
    result = analyze_point(lco, settings_lco)

    print(f"machine: {cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"numpy {np.__version__}")
    print(f"window: 10 s x 4 channels at 1 kHz; budget {BUDGET * 1e3:.0f} ms")
    print(f"baseline scipy.signal.welch x4: {baseline * 1e3:.2f} ms")
    for name, t in (("rolling metrics", t_rolling), ("point, LCO (classified)", t_lco),
                    ("point, pluck decay (modal ID)", t_decay),
                    ("flutter monitor, 4 points", t_monitor)):
        print(f"{name:32s} {t * 1e3:8.2f} ms   {t / baseline:6.1f}x baseline   "
              f"{t / BUDGET:5.2f}x budget")
    print(f"(LCO point classified as {result.motion!r}; {result.classification.reasons[-1]})")


if __name__ == "__main__":
    main()
