"""The compiled kernels: load them from numba's on-disk cache, or compile them, and say so.

numba compiles a kernel on its first call in a process and caches the machine code next to the
installed package (or in ``NUMBA_CACHE_DIR``), keyed by the source and the CPU. A later process
loads it in a fraction of a second; the first one compiles for tens of seconds (more on a slow
machine), which must not look like a hang. So:

* :func:`~blade_sim.compilation.compiling` wraps the first call of a kernel family in a process: when the cache does
  not hold it (:func:`is_cached`), it prints at once what it is doing ("compiling the
  single-trajectory kernel, first run only …"), then the elapsed time every
  :data:`PROGRESS_PERIOD` s, then how long it took. With the cache warm it prints nothing.
  :class:`blade_sim.integrate.Integrator`, :func:`~blade_sim.integrate.simulate_ensemble` and
  :func:`~blade_sim.stability.jacobian` call it, so every command and node reports its own
  compilation;
* :func:`load` loads (or compiles) the families a program needs *before* it starts anything
  else (the simulator node does, before ``rclpy.init``: a Ctrl-C while compiling then ends the
  process cleanly instead of interrupting rclpy halfway);
* ``python -P -m blade_sim.warmup [FAMILY ...]`` is what ``tools/bootstrap.sh`` runs after the
  install: each family in a process of its own, at the same time (the families share no
  compiled code that matters: two cores compile them in the time of the longer one). ``./run.sh``
  asks only for the single-trajectory kernel (a campaign needs no ensemble); the test extra
  asks for all of them.

Compile times: benchmarks/RESULTS.md, "First compilation" (``benchmarks/bench_compile.py``).
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time

from .compilation import FAMILIES, PROGRESS_PERIOD, _stderr, compiling, is_cached

__all__ = ["FAMILIES", "PROGRESS_PERIOD", "compiling", "is_cached", "load", "main"]

def _touch(family: str) -> None:
    """Call ``family``'s kernels once on a tiny case (a freeplay blade, so the event code too)."""
    from .integrate import simulate, simulate_ensemble
    from .params import load_blade
    from .rig import Rig, RigConfig
    from .stability import jacobian
    from .system import BladeSystem, OperatingPoint
    from .turbulence import Turbulence

    model = load_blade("model_II", {"root.freeplay_half_width": math.radians(1.5)})
    system = BladeSystem(model, OperatingPoint(airspeed=12.0, setting_angle=math.radians(5)))
    plucked = system.pluck_state(math.radians(2))
    if family == "single":
        simulate(system, 0.02, initial_state=plucked)
        jacobian(system, system.zero_state())
        Rig(RigConfig(model, airspeed=12.0, turbulence=Turbulence(0.01))).advance(2)
    else:
        simulate_ensemble(system, 0.02, airspeeds=[10.0, 12.0],
                          initial_states=[plucked, plucked])


def load(*families: str) -> None:
    """Load (or compile, saying so) ``families`` in this process now."""
    for family in families or tuple(FAMILIES):
        with compiling(family):
            _touch(family)


def main(argv: list[str] | None = None) -> int:
    """``python -P -m blade_sim.warmup [FAMILY ...]``: every family (default all) loaded or
    compiled, each in a process of its own when more than one must be compiled."""
    parser = argparse.ArgumentParser(prog="python -m blade_sim.warmup", description=__doc__
                                     .split("\n\n")[0])
    parser.add_argument("families", nargs="*", metavar="FAMILY",
                        help=f"kernel families ({', '.join(FAMILIES)}; default: all)")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.families) - set(FAMILIES))
    if unknown:
        parser.error(f"unknown kernel families {unknown}; choose from {list(FAMILIES)}")
    families = list(dict.fromkeys(args.families or FAMILIES))
    start = time.monotonic()
    cold = [f for f in families if is_cached(f) is not True]
    try:
        if len(cold) > 1:
            # one process per family, side by side; each reports its own progress
            env = {**os.environ, "BLADE_TUNNEL_WARMUP_CHILD": "1"}
            children = [subprocess.Popen([sys.executable, "-P", "-m", "blade_sim.warmup", f],
                                         env=env) for f in cold]
            statuses = [child.wait() for child in children]
            if any(statuses):
                return next(s for s in statuses if s)
            families = [f for f in families if f not in cold]
        load(*families)
    except KeyboardInterrupt:
        _stderr("blade_sim: compilation interrupted; it starts again at the next run")
        return 130
    if not os.environ.get("BLADE_TUNNEL_WARMUP_CHILD"):
        print(f"blade_sim kernels ({', '.join(args.families or FAMILIES)}) ready in "
              f"{time.monotonic() - start:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
