"""Exceptions of the blade_sim core.

Each subclasses :class:`ValueError`, so ``except ValueError`` keeps working for callers
that do not care about the distinction.
"""

from __future__ import annotations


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
