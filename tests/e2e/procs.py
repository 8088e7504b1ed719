"""Process-tree helpers for the end-to-end tests, read from /proc (Linux), and their wait."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path


def _stat_fields(pid: int | str) -> list[str]:
    """The fields of /proc/<pid>/stat after the command name (state first, then the parent)."""
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()


def parents() -> dict[int, int]:
    """{pid: parent pid} of every live process."""
    out: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                out[int(entry.name)] = int(_stat_fields(entry.name)[1])
            except OSError:
                continue
    return out


def children(pid: int) -> list[int]:
    """The direct children of ``pid``."""
    return sorted(p for p, parent in parents().items() if parent == pid)


def descendants(pid: int) -> set[int]:
    """Every live descendant of ``pid``."""
    links = parents()
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, parent in links.items() if parent in frontier} - found
        found |= frontier
    return found


def alive(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie."""
    try:
        return _stat_fields(pid)[0] != "Z"
    except OSError:
        return False


#: Wall seconds a wait may take before it fails: a failsafe against a hang, generous for a
#: machine three times slower than a developer's (BLADE_TUNNEL_FAILSAFE overrides), as the
#: in-process harness's (blade_sim.ros.harness.FAILSAFE).
FAILSAFE = float(os.environ.get("BLADE_TUNNEL_FAILSAFE", "240"))


def wait_until(predicate: Callable[[], object], what: str, *, failsafe: float | None = None,
               progress: Callable[[], str] | None = None, period: float = 0.1) -> None:
    """Poll ``predicate`` until it is true; after ``failsafe`` wall seconds fail, naming what
    was awaited and how far things got (``progress()``). The poll period is the only sleep a
    test makes (tests/README.md)."""
    limit = FAILSAFE if failsafe is None else failsafe
    start = time.monotonic()
    while not predicate():
        if time.monotonic() - start > limit:
            state = f"; {progress()}" if progress is not None else ""
            raise AssertionError(f"waited {time.monotonic() - start:.0f} s of wall time for "
                                 f"{what}{state}")
        time.sleep(period)


def deliberate_delay(seconds: float) -> None:
    """A wall-clock delay made on purpose (e.g. a random moment at which a signal lands).
    What the test asserts must hold whatever the delay; waiting *for* something is
    :func:`wait_until`."""
    time.sleep(seconds)
