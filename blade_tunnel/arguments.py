"""argparse types for the command line: a bad number or path is refused by argparse itself
(``error: argument --window: …``, exit status 2) before anything runs."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

__all__ = ["bounded_float", "bounded_int", "new_file"]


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
    """A file to be written: its directory must exist (checked before a long run, not after)."""
    path = Path(text)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"directory {parent} does not exist")
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a directory")
    return path
