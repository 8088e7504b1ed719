"""Process-tree helpers for the end-to-end tests, read from /proc (Linux)."""

from __future__ import annotations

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

