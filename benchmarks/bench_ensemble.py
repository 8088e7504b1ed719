"""Ensembles: trajectory-seconds per wall second for 64 trajectories, against one-at-a-time runs
of the single-trajectory kernel in the same process.

Case: model II, stall on, θ₀ = 5°, pluck φ_r(0) = 2°, 64 airspeeds, 6 s each, 1 kHz: with
freeplay φ_a = 1.5° over 9-16 m/s (freeplay LCOs with band-edge events), and without freeplay
over 19-26 m/s (decays, then stall LCOs past the onset). Paths:

* baseline: :func:`blade_sim.simulate` per trajectory, one after another (one core);
* ``simulate_ensemble``: the vectorised ensemble kernel on 1 and on all threads, with the
  default exponential step (one per sample) and with RK4 at 4 substeps (the default until
  issue 18) and at 1 substep (h = 1 ms).

Accuracy: LCO frequency and amplitude of the tip twist over the last 3 s, against the same
ensemble with RK4 at 16 substeps: the largest error over the trajectories in LCO, and the median.

Then what a user waits for: :func:`blade_tunnel.sweeps.lco_sweep` over 32 airspeeds (statics at
each, then the runs), the ensemble (default) against one process per core running one trajectory
at a time.

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_ensemble.py
"""

from __future__ import annotations

import math
import os
import platform
import time

import numba
import numpy as np

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from blade_sim import BladeSystem, OperatingPoint, load_blade, simulate, simulate_ensemble
from blade_tunnel.sweeps import lco_sweep

from bench_core import lco_frequency_and_amplitude
from machine import cpu_name

DEG = math.pi / 180.0
TRAJECTORIES = 64
DURATION = 6.0


def main() -> None:
    threads = numba.get_num_threads()
    print(f"machine: {cpu_name()}, {os.cpu_count()} cores ({threads} numba threads), "
          f"Python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}")
    for label, overrides, lowest, highest in (
            ("freeplay 1.5 deg", {"root.freeplay_half_width": 1.5 * DEG}, 9.0, 16.0),
            ("no freeplay", {}, 19.0, 26.0)):
        speeds = np.linspace(lowest, highest, TRAJECTORIES)
        model = load_blade("model_II", overrides)
        shared = BladeSystem(model, OperatingPoint(airspeed=12.0, setting_angle=5 * DEG))
        starts = np.tile(shared.pluck_state(2 * DEG), (TRAJECTORIES, 1))
        simulate_ensemble(shared, 0.01, airspeeds=speeds[:2], initial_states=starts[:2])
        print(f"\ncase: model II, stall, {label}, theta0 = 5 deg, {TRAJECTORIES} airspeeds "
              f"{lowest:g}-{highest:g} m/s, {DURATION:g} s each, 1 kHz")

        subset = 8
        start = time.perf_counter()
        for U in speeds[:subset]:
            simulate(BladeSystem(model, OperatingPoint(airspeed=U, setting_angle=5 * DEG)),
                     DURATION, initial_state=starts[0])
        baseline = subset * DURATION / (time.perf_counter() - start)
        print(f"  baseline, simulate() one at a time ({subset} of them): "
              f"{baseline:7.0f} trajectory-s per wall s")
        results = {}
        for method, substeps in (("exponential", None), ("rk4", None), ("rk4", 1)):
            for n_threads in sorted({1, threads}):
                numba.set_num_threads(n_threads)
                result = simulate_ensemble(shared, DURATION, airspeeds=speeds,
                                           initial_states=starts, substeps=substeps,
                                           method=method)
                results[(method, result.substeps, n_threads)] = result
                rate = result.trajectory_seconds_per_second
                print(f"  simulate_ensemble, {method}, {result.substeps} substeps, "
                      f"{n_threads} thread(s): "
                      f"{rate:7.0f} trajectory-s per wall s = {rate / baseline:5.1f}x baseline "
                      f"({result.status.count('diverged')} diverged, "
                      f"{int(result.freeplay_crossings.sum())} freeplay events)")
        numba.set_num_threads(threads)
        tight = simulate_ensemble(shared, DURATION, airspeeds=speeds, initial_states=starts,
                                  substeps=16, method="rk4")
        window = int(3.0 * 1000)
        for method, substeps in (("exponential", 1), ("rk4", 4), ("rk4", 1)):
            fast = results[(method, substeps, threads)]
            errors_f, errors_a = [], []
            for m in range(TRAJECTORIES):
                x_ref = tight.channel("tip_twist")[m, -window:]
                if tight.status[m] != "completed" or np.ptp(x_ref) < 0.5 * DEG:
                    continue
                f_ref, a_ref = lco_frequency_and_amplitude(x_ref, 1000.0)
                f, a = lco_frequency_and_amplitude(fast.channel("tip_twist")[m, -window:], 1000.0)
                errors_f.append(abs(f - f_ref) / f_ref * 100)
                errors_a.append(abs(a - a_ref) / a_ref * 100)
            if errors_f:
                print(f"  accuracy of {method}, {substeps} substeps against RK4 at 16, "
                      f"{len(errors_f)} trajectories "
                      f"in LCO (> 0.5 deg peak-to-peak): LCO frequency worst "
                      f"{max(errors_f):.4f} % (median {np.median(errors_f):.4f} %), amplitude "
                      f"worst {max(errors_a):.4f} % (median {np.median(errors_a):.4f} %)")

    sweep_speeds = np.linspace(9.0, 16.0, 32)
    for label, overrides in (("freeplay 1.5 deg", {"root.freeplay_half_width": 1.5 * DEG}),
                             ("no freeplay", {})):
        model = load_blade("model_II", overrides)
        timings = {}
        print(f"\nlco_sweep, {label}, theta0 = 5 deg, 32 airspeeds x {DURATION:g} s:")
        for backend in ("numba", "ensemble"):
            start = time.perf_counter()
            points = lco_sweep(model, sweep_speeds, setting_angle=5 * DEG,
                               initial_root_pitch=2 * DEG, duration=DURATION, settle=2.0,
                               backend=backend)
            timings[backend] = time.perf_counter() - start
            print(f"  backend {backend!r:10s}: {timings[backend]:.2f} s wall "
                  f"({sum(p.status == 'lco' for p in points)} LCO points)")
        print(f"  ensemble against one simulate() per point over {os.cpu_count()} processes: "
              f"{timings['numba'] / timings['ensemble']:.1f}x faster")


if __name__ == "__main__":
    main()
