"""Exceptions of the blade_sim core.

Each subclasses :class:`ValueError`, so ``except ValueError`` keeps working for callers
that do not care about the distinction.
"""

from __future__ import annotations

import re

#: Characters of a bad value an error or log line quotes (the rest is counted, not printed).
QUOTE_LIMIT = 100
#: Characters of one error or log line at most.
LINE_LIMIT = 600
_QUOTED = re.compile("'[^']{%d,}'|\"[^\"]{%d,}\"" % (QUOTE_LIMIT + 1, QUOTE_LIMIT + 1))


def shorten(text: str, *, quote: int = QUOTE_LIMIT, line: int = LINE_LIMIT) -> str:
    """An error or log line that quotes at most ``quote`` characters of any quoted value (a
    2 MB string field, a joint name of 100 000 characters) and is at most ``line`` long; what
    is cut is counted ("… 1999900 more characters")."""
    def cut(match: re.Match[str]) -> str:
        value = match.group(0)
        mark = value[0]
        return f"{value[:quote + 1]}… {len(value) - quote - 2} more characters{mark}"

    text = _QUOTED.sub(cut, text)
    if len(text) > line:
        text = f"{text[:line]}… ({len(text) - line} more characters)"
    return text


class BladeSimError(ValueError):
    """Base class for every error raised by the blade_sim core."""


class ParameterError(BladeSimError):
    """A blade/rig parameter file or override is invalid.

    Attributes
    ----------
    field : str
        Dotted name of the offending field, e.g. ``"blade.torsional_stiffness"``.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}")


class SimulationError(BladeSimError):
    """A simulation cannot be set up as requested (bad options, bad excitation)."""
