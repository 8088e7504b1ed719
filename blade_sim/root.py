"""Root pitch spring: linear, or with freeplay and preload (Eq. 4, physics.md §5).

The spring twist is Δ = φ(0, t) − θ(t): blade root pitch minus the pitch of the spring support
(the cam, physics.md §6). The restoring moment is the continuous piecewise-linear law

.. math:: M_k(\\Delta) = M_{pre} + K_\\phi\\,[\\Delta - \\mathrm{clip}(\\Delta, \\Delta_-, \\Delta_+)],
          \\qquad \\Delta_\\pm = \\Delta_c \\pm \\varphi_a,

a dead band of half-width φ_a centred on Δ_c in which the spring holds the preload moment M_pre.
With Δ_c = 0 and M_pre = 0 this is the symmetric freeplay of physics.md §5 (recommended
reading U8). The paper's Eq. 4 with a static deviation φ_p is Δ_c = φ_p, M_pre = K_φ(φ_p − φ_a).
With φ_a = 0 it is a linear spring with preload, M_k = M_pre + K_φ Δ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import equations
from .params import RootParameters

__all__ = ["RootSpring"]


@dataclass(frozen=True)
class RootSpring:
    """The root moment law M_k(Δ) [N m] of Eq. 4."""

    stiffness: float
    half_width: float = 0.0
    centre: float = 0.0
    preload: float = 0.0

    @classmethod
    def from_parameters(cls, root: RootParameters) -> RootSpring:
        """Build from a blade file's ``root`` section (a clamped root has no spring)."""
        if root.condition != "spring":
            raise ValueError("a clamped root has no pitch spring")
        return cls(root.pitch_stiffness, root.freeplay_half_width, root.freeplay_centre,
                   root.preload_moment)

    @property
    def band(self) -> tuple[float, float]:
        """Dead-band edges (Δ₋, Δ₊) [rad]; equal for a spring without freeplay."""
        return self.centre - self.half_width, self.centre + self.half_width

    def moment(self, twist: float | np.ndarray) -> float | np.ndarray:
        """M_k(Δ) [N m] for spring twist Δ [rad]."""
        lo, hi = self.band
        return self.preload + self.stiffness * (twist - np.clip(twist, lo, hi))

    def nonlinear_part(self, twist: float) -> float:
        """M_k(Δ) − K_φ Δ [N m]: what the freeplay adds to the linear spring."""
        lo, hi = self.band
        return float(equations.root_spring_excess.py_func(twist, lo, hi, self.preload,
                                                          self.stiffness))

    def potential(self, twist: float | np.ndarray) -> float | np.ndarray:
        """Strain energy V_k(Δ) [J] with dV_k/dΔ = M_k, zero at the band centre."""
        lo, hi = self.band
        outside = twist - np.clip(twist, lo, hi)
        return self.preload * (twist - self.centre) + 0.5 * self.stiffness * outside**2

    def in_band(self, twist: float) -> bool:
        """True inside the dead band (δ = 0 in Eq. 13)."""
        lo, hi = self.band
        return self.half_width > 0.0 and lo < twist < hi
