"""argparse types for the command line: a bad number or path is refused by argparse itself
(``error: argument --window: …``, exit status 2) before anything runs."""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from blade_tunnel.errors import BladeTunnelError

__all__ = ["bounded_float", "bounded_int", "check_output_folder", "new_file", "output_folder"]


def bounded_float(low: float, high: float, *, open_low: bool = False
                  ) -> Callable[[str], float]:
    """A finite float in [low, high] (or (low, high] with ``open_low``)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        below = value <= low if open_low else value < low
        if not math.isfinite(value) or below or value > high:
            bracket = "(" if open_low else "["
            raise argparse.ArgumentTypeError(
                f"{text} is not a finite number in {bracket}{low:g}, {high:g}]")
        return value

    parse.__name__ = "number"
    return parse


def bounded_int(low: int, high: int) -> Callable[[str], int]:
    """An integer in [low, high]."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{text} is not an integer in [{low}, {high}]")
        return value

    parse.__name__ = "integer"
    return parse


def new_file(text: str) -> Path:
    """A file to be written: its directory must exist and take a file (checked before a long
    run, not after)."""
    path = Path(text)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"directory {parent} does not exist")
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a directory")
    try:
        _leads_somewhere(path)
        _writable(parent)
    except BladeTunnelError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return path


def check_output_folder(path: Path) -> Path:
    """A folder to write into (made later if absent), refused at once with one line
    (:class:`BladeTunnelError`) if it is a file, a dangling or looping symbolic link, read-only
    (no write permission bit: a folder made read-only on purpose is refused even to root), on
    a read-only file system, or under something that is not a folder."""
    _leads_somewhere(path)
    if path.exists():
        if not path.is_dir():
            raise BladeTunnelError(f"{path} exists and is not a folder")
        _writable(path)
        return path
    ancestor = path.absolute().parent
    while not ancestor.exists():
        _leads_somewhere(ancestor)
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise BladeTunnelError(f"cannot make {path}: {ancestor} is not a folder")
    _writable(ancestor)
    return path


def output_folder(text: str) -> Path:
    """argparse type of ``--output DIR``: :func:`check_output_folder`."""
    try:
        return check_output_folder(Path(text))
    except BladeTunnelError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _leads_somewhere(path: Path) -> None:
    if path.is_symlink():
        try:
            path.resolve(strict=True)
        except (OSError, RuntimeError):
            raise BladeTunnelError(f"{path} is a symbolic link that leads nowhere (dangling, "
                                   "or a loop)") from None


def _writable(folder: Path) -> None:
    """Whether a file can be made in ``folder``: its mode has a write bit, and a probe file
    can be made and removed (a read-only file system, a full quota, no permission)."""
    mode = folder.stat().st_mode
    if not mode & 0o222:
        raise BladeTunnelError(f"{folder} is read-only (mode {mode & 0o777:o})")
    try:
        handle, probe = tempfile.mkstemp(prefix=".blade-tunnel-probe-", dir=folder)
        os.close(handle)
        os.unlink(probe)
    except OSError as exc:
        raise BladeTunnelError(f"cannot write in {folder}: {exc.strerror or exc}") from None
