"""Compilation progress: whether numba's cache holds a kernel family, and what a user is told
while one compiles (first run only). :func:`compiling` wraps the first call of a family in a
process; :mod:`blade_sim.warmup` loads families ahead of time. Both the callers of the kernels
(:mod:`blade_sim.integrate`, :mod:`blade_sim.stability`) and :mod:`blade_sim.warmup` import
this module, which imports only the kernels themselves.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["FAMILIES", "PROGRESS_PERIOD", "compiling", "is_cached"]

#: Seconds between the progress lines of a compilation.
PROGRESS_PERIOD = 15.0

#: The kernel families: (what a user is told, the dispatchers whose cache tells whether it is
#: compiled). Each is compiled by its first call; see :func:`_touch`.
FAMILIES: dict[str, str] = {
    "single": "the single-trajectory kernel (one run, the rig, the Jacobian)",
    "ensemble": "the ensemble kernel (sweeps, maps, calibration)",
}

_announced: set[str] = set()
_lock = threading.Lock()


def _dispatchers(family: str) -> list:
    from . import kernel, kernel_ensemble, turbulence

    if family == "single":
        return [kernel.integrate_block, kernel.rhs_jacobian, turbulence._advance_filters]  # noqa: SLF001
    if family == "ensemble":
        return [kernel_ensemble.integrate_ensemble_block]
    raise ValueError(f"unknown kernel family {family!r}; choose from {sorted(FAMILIES)}")


def is_cached(family: str) -> bool | None:
    """Whether numba's cache holds ``family``'s kernels for this source and this CPU (None if
    that cannot be told: numba's cache internals changed)."""
    try:
        from numba.core.registry import cpu_target

        magic = cpu_target.target_context.codegen().magic_tuple()
        for dispatcher in _dispatchers(family):
            if dispatcher.signatures:       # compiled (or loaded) in this process already
                continue
            index = dispatcher._cache._cache_file._load_index()  # noqa: SLF001
            if not any(len(key) > 1 and key[1] == magic for key in index):
                return False
        return True
    except Exception:  # noqa: BLE001  (a private API: say "don't know" rather than fail)
        return None


def _stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


@contextmanager
def compiling(family: str, echo: Callable[[str], None] = _stderr) -> Iterator[None]:
    """Around the first call of ``family``'s kernels in this process: when they must be
    compiled, say so at once, every :data:`PROGRESS_PERIOD` s, and at the end."""
    with _lock:
        first = family not in _announced
        _announced.add(family)
    if not first or is_cached(family) is not False:
        yield
        return
    what = FAMILIES[family]
    echo(f"blade_sim: compiling {what}, first run only (numba caches it; under a minute on a "
         "2-core machine, longer on a slower or busy one) …")
    start = time.monotonic()
    done = threading.Event()

    def progress() -> None:
        while not done.wait(PROGRESS_PERIOD):
            echo(f"blade_sim: … still compiling {family} ({time.monotonic() - start:.0f} s)")

    ticker = threading.Thread(target=progress, name=f"compiling {family}", daemon=True)
    ticker.start()
    try:
        yield
    finally:
        done.set()
        ticker.join()
    echo(f"blade_sim: {family} kernel compiled in {time.monotonic() - start:.1f} s")
