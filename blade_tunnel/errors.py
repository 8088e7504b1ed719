"""The error type of the orchestration package: a campaign, map or calibration file, or a run
request, that cannot be carried out. A :class:`ValueError`, like the error types of the packages
below (:class:`blade_sim.errors.BladeSimError`, :class:`blade_excitation.programme.ProgrammeError`,
:class:`blade_analysis.bag.BagError`); :func:`blade_tunnel.cli.main` turns any of them into
one line and exit status 2 (:data:`USER_ERRORS`)."""

from __future__ import annotations

from blade_analysis.bag import BagError
from blade_excitation.programme import ProgrammeError
from blade_sim.errors import BladeSimError
from blade_sim.textfiles import InputFileError

__all__ = ["USER_ERRORS", "BladeTunnelError"]


class BladeTunnelError(ValueError):
    """A campaign, map or calibration that cannot be run as asked; the message says why."""


#: What a user's input can raise, from any layer: one line and exit 2 (blade_tunnel.cli.main).
USER_ERRORS: tuple[type[Exception], ...] = (BladeTunnelError, BladeSimError, ProgrammeError,
                                            BagError, InputFileError)
