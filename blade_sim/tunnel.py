"""The wind tunnel: an airspeed that follows its setpoint at a finite rate.

The Duke tunnel is closed-circuit with a 2.3 × 1.75 ft test section and a maximum speed of
293 ft/s ≈ 89.3 m/s (the paper, "Experiments"). The fan does not jump: the airspeed approaches
the setpoint at ``ramp_rate`` [m/s²].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import SimulationError

__all__ = ["MAX_AIRSPEED", "Tunnel"]

#: 293 ft/s, the tunnel's maximum airspeed [m/s].
MAX_AIRSPEED = 293.0 * 0.3048


def check_airspeed(value: float) -> float:
    """A valid airspeed [m/s] or a :class:`SimulationError` saying why not."""
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise SimulationError(f"airspeed {value!r} must be a finite number of m/s")
    if not 0.0 <= value <= MAX_AIRSPEED:
        raise SimulationError(f"airspeed {value:g} m/s is outside 0..{MAX_AIRSPEED:.1f} m/s "
                              "(the tunnel's 293 ft/s)")
    return float(value)


@dataclass
class Tunnel:
    """Airspeed state [m/s] with a ramp-rate-limited approach to the setpoint."""

    airspeed: float = 0.0
    setpoint: float = 0.0
    ramp_rate: float = 2.0

    def __post_init__(self) -> None:
        self.airspeed = check_airspeed(self.airspeed)
        self.setpoint = check_airspeed(self.setpoint)
        if not (math.isfinite(self.ramp_rate) and self.ramp_rate > 0):
            raise SimulationError(f"ramp_rate {self.ramp_rate!r} m/s^2 must be > 0")

    def set(self, setpoint: float) -> None:
        """New setpoint (validated)."""
        self.setpoint = check_airspeed(setpoint)

    def advance(self, dt: float) -> float:
        """Move toward the setpoint for ``dt`` seconds; returns the new airspeed."""
        step = self.ramp_rate * dt
        delta = self.setpoint - self.airspeed
        self.airspeed = self.setpoint if abs(delta) <= step else self.airspeed + math.copysign(step, delta)
        return self.airspeed
