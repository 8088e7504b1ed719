"""Excitation inputs of the rig: the pitch cam, the shake table (physics.md §6) and the
tunnel's vertical gust.

* ``pitch``: θ(t) [rad], the pitch of the spring support driven by the cam. The blade pitch φ
  stays absolute and the spring moment is M_k(φ(0) − θ), so there is no inertial pitch forcing
  (recommended reading U10; the paper's inertial terms of Eqs. 12-13 are not added as well).
* ``lateral``: v_b(t) [m], chordwise (lag-direction) motion of the base, positive toward the
  leading edge. v is measured relative to the base, so the lag equations get the inertial force
  −m v̈_b (Eq. 11's A_i ω² v̄_bc cos ωt for a cosine), and v̇_b adds to the relative airspeed.

* ``gust``: w_g(t) [m/s], the vertical (flapwise, positive up) gust of the tunnel turbulence,
  uniform over the span (:mod:`blade_sim.turbulence`). It adds to the strip inflow as a
  downward blade velocity would (ẇ → ẇ − w_g in Eq. 5's inflow angle); its rate is not added to
  α̇ (the apparent-mass term of a gust, which the ONERA α̇ terms of a moving aerofoil do not
  describe, is neglected).

Any object with ``__call__(t) -> (value, first derivative, second derivative)`` is a signal;
:mod:`blade_excitation.waveforms` provides sines, sweeps, steps and bursts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

__all__ = ["Excitation", "TimeSignal"]


class TimeSignal(Protocol):
    """A smooth function of time with its first two derivatives."""

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(x(t), ẋ(t), ẍ(t)) in SI units."""
        ...


@dataclass(frozen=True)
class Excitation:
    """The two excitation channels; ``None`` means the channel is at rest."""

    pitch: TimeSignal | None = None
    lateral: TimeSignal | None = None
    gust: TimeSignal | None = None

    def pitch_at(self, t: float) -> float:
        """Cam (spring-support) pitch θ(t) [rad]."""
        return 0.0 if self.pitch is None else self.pitch(t)[0]

    def lateral_at(self, t: float) -> tuple[float, float, float]:
        """Shake-table (v_b, v̇_b, v̈_b) [m, m/s, m/s²]."""
        return (0.0, 0.0, 0.0) if self.lateral is None else self.lateral(t)

    def gust_at(self, t: float) -> float:
        """Vertical gust velocity w_g(t) [m/s] (positive up)."""
        return 0.0 if self.gust is None else self.gust(t)[0]
