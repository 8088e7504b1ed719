"""Compile the numba kernels once, into numba's on-disk cache next to the installed package.

The first run of a fresh install otherwise spends about a minute compiling
(:mod:`blade_sim.kernel`, :mod:`blade_sim.kernel_ensemble`); ``tools/bootstrap.sh`` runs this
after installing, so tests, nodes and benchmarks start with compiled kernels.

Run:  python -P -m blade_sim.warmup   (-P: import the installed package, not a checkout in the
      current directory, whose cache would not serve the installed one)
"""

from __future__ import annotations

import math
import time

from .integrate import simulate, simulate_ensemble
from .params import load_blade
from .stability import jacobian
from .system import BladeSystem, OperatingPoint


def main() -> None:
    """Touch every compiled entry point with a tiny case (freeplay, so the event code too)."""
    start = time.perf_counter()
    model = load_blade("model_II", {"root.freeplay_half_width": math.radians(1.5)})
    system = BladeSystem(model, OperatingPoint(airspeed=12.0, setting_angle=math.radians(5)))
    plucked = system.pluck_state(math.radians(2))
    simulate(system, 0.02, initial_state=plucked)
    simulate(BladeSystem(load_blade("model_II"), OperatingPoint(airspeed=12.0)), 0.01)
    simulate_ensemble(system, 0.02, airspeeds=[10.0, 12.0], initial_states=[plucked, plucked])
    jacobian(system, system.zero_state())
    print(f"blade_sim kernels compiled or loaded from the cache in "
          f"{time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
