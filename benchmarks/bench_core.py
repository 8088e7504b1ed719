"""Core integration speed: simulated seconds per wall second, against solve_ivp in-process.

Case: model II, ONERA stall on, freeplay φ_a = 1.5°, θ₀ = 10°, U = 12 m/s, pluck 2° (a stalled
freeplay LCO; see tests/unit/blade_sim/test_dynamics.py), 1 kHz grid. Paths compared, all in
this process on the same equations:

* ``numba``: the compiled kernel (blade_sim.kernel), fixed-step RK4 with event location;
* ``numpy``: the readable reference right-hand side with the same integrator;
* baseline: scipy ``solve_ivp`` RK45, rtol 1e-8, atol 1e-10, on the reference right-hand side
  (no event location).

Also checks that the fast path is accurate: LCO peak-to-peak of tip twist and tip flap against a
tight reference run (numba, 16 substeps per sample).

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
from blade_sim import kernel

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from machine import cpu_name  # noqa: E402  (benchmarks/machine.py)


def main() -> None:
    model = load_blade("model_II", {"root.freeplay_half_width": math.radians(1.5)})

    def system() -> BladeSystem:
        return BladeSystem(model, OperatingPoint(airspeed=12.0, setting_angle=math.radians(10)))

    ref_sys = system()
    y0 = ref_sys.pluck_state(math.radians(2))
    simulate(system(), 0.05, initial_state=y0)  # compile (or load the numba cache)

    rows = {}
    for backend, duration in (("numba", 10.0), ("numpy", 2.0)):
        result = simulate(system(), duration, initial_state=y0, backend=backend)
        rows[backend] = result
    tight = simulate(system(), 10.0, initial_state=y0, substeps=16)

    base_duration = 0.5
    counter = {"n": 0}

    def rhs(t, y):
        counter["n"] += 1
        return ref_sys.rhs(t, y)

    start = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, base_duration), y0, method="RK45", rtol=1e-8, atol=1e-10)
    baseline = base_duration / (time.perf_counter() - start)

    packed = kernel.pack(ref_sys)
    timings = {}
    for name, fn in (("numpy", lambda: ref_sys.rhs(0.1, y0)),
                     ("numba (called from Python)", lambda: kernel.rhs(packed, 12.0, y0, 0.0, 0.0, 0.0))):
        fn()
        start = time.perf_counter()
        for _ in range(3000):
            fn()
        timings[name] = (time.perf_counter() - start) / 3000 * 1e6

    print(f"machine: {cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"numpy {np.__version__}")
    print("case: model II, stall + freeplay 1.5 deg, theta0 = 10 deg, U = 12 m/s, 1 kHz grid")
    for backend, result in rows.items():
        print(f"  {backend:6s}: {result.realtime_factor:8.2f} simulated s per wall s "
              f"({result.time[-1]:g} s simulated, {result.substeps} substeps/sample, "
              f"{result.freeplay_crossings} freeplay events, {result.status})")
    print(f"  baseline solve_ivp RK45 rtol 1e-8: {baseline:.3f} simulated s per wall s "
          f"({counter['n']} rhs calls for {base_duration:g} s, status {sol.status})")
    print(f"ratio numba/baseline: {rows['numba'].realtime_factor / baseline:.1f}x; "
          f"numba/numpy: {rows['numba'].realtime_factor / rows['numpy'].realtime_factor:.1f}x")
    for name, us in timings.items():
        print(f"  right-hand side, {name}: {us:.2f} us per call")
    window = slice(-3000, None)
    for channel in ("tip_twist", "tip_flap"):
        fast = np.ptp(rows["numba"].channel(channel)[window])
        ref = np.ptp(tight.channel(channel)[window])
        print(f"accuracy: {channel} LCO peak-to-peak {fast:.6g} vs tight reference {ref:.6g} "
              f"(16 substeps): {abs(fast - ref) / ref * 100:.4f} %")


if __name__ == "__main__":
    main()
