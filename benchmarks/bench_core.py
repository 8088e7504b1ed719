"""Core integration speed: simulated seconds per wall second, against solve_ivp in-process.

Cases: model II, ONERA stall on, freeplay φ_a = 1.5°, pluck φ_r(0) = 2°, 1 kHz grid:

* θ₀ = 5°, U = 15 m/s: a stalled freeplay LCO (11.5 Hz);
* θ₀ = 10°, U = 12 m/s: the same at the other setting angle of Fig. 13.

(The performance issue names θ₀ = 5°, U = 20 m/s. In this model that run diverges: the tip twist
passes the 40° limit at 0.59 s. It is run and reported, but a run that stops at 0.6 s is no
speed benchmark.)

Paths, all in this process on the same equations:

* ``numba``: the compiled kernel (blade_sim.kernel) with the default exponential step, one per
  1 kHz sample (the linear structure exact), and event location in the kernel;
* ``numba, RK4``: the same kernel with classical RK4 at its default 4 substeps (ω_max h ≤ 0.3;
  the default until issue 18);
* ``numba, RK4 1 substep``: RK4 at h = 1 ms (ω_max h = 1.05; the 167 Hz mode is then
  numerically damped by ζ_num > 1e-3, see tests/unit/blade_sim/test_exponential.py);
* ``numpy``: the readable reference right-hand side with the default step;
* baseline: scipy ``solve_ivp`` RK45, rtol 1e-8, atol 1e-10, on the reference right-hand side
  (no event location; dense output not requested).

Accuracy: LCO frequency (mean period of zero up-crossings) and amplitude (mean per-cycle
peak-to-peak) of the tip twist over the last 10 s of 20 s, against a tight run (RK4, 16
substeps).

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python benchmarks/bench_core.py
"""

from __future__ import annotations

import math
import os
import platform
import time

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from blade_sim import BladeSystem, OperatingPoint, load_blade, simulate
from blade_sim import kernel

from machine import cpu_name

DEG = math.pi / 180.0


def lco_frequency_and_amplitude(x: np.ndarray, sample_rate: float) -> tuple[float, float]:
    """Mean frequency of zero up-crossings and mean per-cycle peak-to-peak of ``x``."""
    x = x - x.mean()
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    crossings = i + (-x[i]) / (x[i + 1] - x[i])
    period = np.diff(crossings).mean() / sample_rate
    cycles = [np.ptp(x[int(a):int(b) + 1]) for a, b in zip(crossings[:-1], crossings[1:])]
    return 1.0 / period, float(np.mean(cycles))


@njit
def _rhs_loop(km, airspeed, y, calls, ydot, work):
    for _ in range(calls):
        kernel.rhs_into(km, airspeed, y, 0.0, 0.0, 0.0, ydot, work, 0.0)
    return ydot[0]


def main() -> None:
    model = load_blade("model_II", {"root.freeplay_half_width": 1.5 * DEG})

    def system(U: float, theta0_deg: float) -> BladeSystem:
        return BladeSystem(model, OperatingPoint(airspeed=U, setting_angle=theta0_deg * DEG))

    print(f"machine: {cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"numpy {np.__version__}")
    issue_case = system(20.0, 5.0)
    y0 = issue_case.pluck_state(2 * DEG)
    simulate(issue_case, 0.05, initial_state=y0)  # compile (or load the numba cache)
    run = simulate(issue_case, 5.0, initial_state=y0)
    print(f"issue case theta0 = 5 deg, U = 20 m/s: {run.status} ({run.message})")

    for U, theta0 in ((15.0, 5.0), (12.0, 10.0)):
        ref_sys = system(U, theta0)
        y0 = ref_sys.pluck_state(2 * DEG)
        print(f"\ncase: model II, stall + freeplay 1.5 deg, theta0 = {theta0:g} deg, U = {U:g} m/s, "
              "pluck 2 deg, 1 kHz grid")
        tight = simulate(system(U, theta0), 20.0, initial_state=y0, substeps=16, method="rk4")
        f_ref, a_ref = lco_frequency_and_amplitude(tight.channel("tip_twist")[-10000:], 1000.0)
        rows = {}
        for label, backend, method, substeps, duration in (
                ("numba", "numba", "exponential", None, 20.0),
                ("numba, RK4", "numba", "rk4", None, 20.0),
                ("numba, RK4 1 substep", "numba", "rk4", 1, 20.0),
                ("numpy", "numpy", "exponential", None, 2.0)):
            rows[label] = simulate(system(U, theta0), duration, initial_state=y0,
                                   backend=backend, substeps=substeps, method=method)

        base_duration = 0.5
        counter = {"n": 0}

        def rhs(t, y):
            counter["n"] += 1
            return ref_sys.rhs(t, y)

        start = time.perf_counter()
        sol = solve_ivp(rhs, (0.0, base_duration), y0, method="RK45", rtol=1e-8, atol=1e-10)
        baseline = base_duration / (time.perf_counter() - start)
        print(f"  baseline solve_ivp RK45 rtol 1e-8: {baseline:.3f} simulated s per wall s "
              f"({counter['n']} rhs calls for {base_duration:g} s, status {sol.status})")
        for label, result in rows.items():
            line = (f"  {label:20s}: {result.realtime_factor:8.2f} simulated s per wall s, "
                    f"{result.realtime_factor / baseline:6.0f}x baseline "
                    f"({result.time[-1]:g} s simulated, {result.substeps} substeps/sample, "
                    f"{result.freeplay_crossings} freeplay events, {result.status})")
            print(line)
            if result.time[-1] >= 20.0:
                f, a = lco_frequency_and_amplitude(result.channel("tip_twist")[-10000:], 1000.0)
                print(f"  {'':20s}  accuracy against RK4 at 16 substeps: LCO frequency {f:.4f} Hz "
                      f"({(f - f_ref) / f_ref * 100:+.4f} %), amplitude {a / DEG:.4f} deg "
                      f"({(a - a_ref) / a_ref * 100:+.4f} %)")

    km = kernel.pack(ref_sys)
    ydot = np.empty(y0.size)
    work = kernel.new_workspace(km)
    _rhs_loop(km, 12.0, y0, 10, ydot, work)
    calls = 200_000
    start = time.perf_counter()
    _rhs_loop(km, 12.0, y0, calls, ydot, work)
    inside = (time.perf_counter() - start) / calls * 1e6
    timings = {}
    for name, fn in (("numpy reference", lambda: ref_sys.rhs(0.1, y0)),
                     ("compiled, called from Python", lambda: kernel.rhs(km, 12.0, y0, 0.0, 0.0, 0.0))):
        fn()
        start = time.perf_counter()
        for _ in range(3000):
            fn()
        timings[name] = (time.perf_counter() - start) / 3000 * 1e6
    print()
    for name, us in timings.items():
        print(f"right-hand side, {name}: {us:.2f} us per call")
    print(f"right-hand side, compiled, inside a compiled loop: {inside:.3f} us per call")


if __name__ == "__main__":
    main()
