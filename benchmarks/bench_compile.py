"""The first compilation of the numba kernels (what a fresh install pays once), cold cache.

Each row compiles into an empty ``NUMBA_CACHE_DIR`` in fresh processes of the installed
package (``python -P -m blade_sim.warmup FAMILY``):

* ``single``: the single-trajectory kernel, the Jacobian and the turbulence filter (what a
  campaign and every node need; ``./run.sh`` compiles only this);
* ``ensemble``: the ensemble kernel (sweeps, maps, calibration), on its own;
* ``both, one after the other``: the baseline, in this run;
* ``both, side by side``: what ``tools/bootstrap.sh test`` does (one process per family).

Printed: wall seconds and the ratio to the baseline. The figures go to benchmarks/RESULTS.md.

Run:  .venv/bin/python benchmarks/bench_compile.py
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import cpu_name


def compile_cold(*families: str, parallel: bool = False) -> float:
    """Wall seconds to compile ``families`` into a fresh cache directory."""
    cache = tempfile.mkdtemp(prefix="bench_compile_")
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    start = time.perf_counter()
    if parallel:
        subprocess.run([sys.executable, "-P", "-m", "blade_sim.warmup", *families], env=env,
                       check=True, capture_output=True)
    else:
        for family in families:
            subprocess.run([sys.executable, "-P", "-m", "blade_sim.warmup", family], env=env,
                           check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    print(f"bench_compile on {cpu_name()} ({os.cpu_count()} CPUs, {platform.machine()}), "
          f"Python {platform.python_version()}")
    single = compile_cold("single")
    ensemble = compile_cold("ensemble")
    serial = compile_cold("single", "ensemble")
    parallel = compile_cold("single", "ensemble", parallel=True)
    print(f"{'what':32s} {'wall s':>8} {'/ baseline':>10}")
    for name, seconds in (("single", single), ("ensemble", ensemble),
                          ("both, one after the other", serial),
                          ("both, side by side", parallel)):
        print(f"{name:32s} {seconds:8.1f} {seconds / serial:10.2f}")


if __name__ == "__main__":
    main()
