"""The wind tunnel: an airspeed that follows its setpoint at a finite rate, sample by sample.

The Duke tunnel is closed-circuit with a 2.3 × 1.75 ft test section and a maximum speed of
293 ft/s ≈ 89.3 m/s (the paper, "Experiments"). The fan does not jump: the airspeed approaches
the setpoint at ``ramp_rate`` [m/s²].

The ramp lives on the sample grid: a setpoint applied at sample k₀ with the airspeed U₀ there
gives, for every later sample k, U(k) = U₀ ± min(|U_set − U₀|, rate·(k − k₀)/f_s). Each sample's
airspeed is computed from (k₀, U₀) in closed form, never by accumulating steps, so it does not
depend on how the run is cut into blocks.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .errors import SimulationError

__all__ = ["MAX_AIRSPEED", "Tunnel", "check_airspeed", "check_ramp_rate"]

#: 293 ft/s, the tunnel's maximum airspeed [m/s] (89.3064 m/s).
MAX_AIRSPEED = 89.3064  # 293 × 0.3048 exactly (the float product is 89.30640000000001)


def check_airspeed(value: float) -> float:
    """A valid airspeed [m/s] or a :class:`SimulationError` saying why not."""
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise SimulationError(f"airspeed {value!r} must be a finite number of m/s")
    if not 0.0 <= value <= MAX_AIRSPEED:
        raise SimulationError(f"airspeed {value:g} m/s is outside 0..{MAX_AIRSPEED:.1f} m/s "
                              "(the tunnel's 293 ft/s)")
    return float(value)


def check_ramp_rate(value: float) -> float:
    """A valid ramp rate [m/s²] (finite, > 0) or a :class:`SimulationError`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not (math.isfinite(value) and value > 0):
        raise SimulationError(f"ramp_rate {value!r} m/s^2 must be finite and > 0")
    return float(value)


class Tunnel:
    """Airspeed [m/s] on the sample grid of ``sample_rate``, ramping to its setpoint.

    Parameters
    ----------
    airspeed : the airspeed (and setpoint) at sample 0 [m/s].
    ramp_rate : [m/s²].
    sample_rate : [Hz].
    """

    def __init__(self, airspeed: float = 0.0, ramp_rate: float = 2.0, *,
                 sample_rate: float = 1000.0) -> None:
        self.sample_rate = float(sample_rate)
        self._start_index = 0
        self._start_speed = check_airspeed(airspeed)
        self.setpoint = self._start_speed
        self.ramp_rate = check_ramp_rate(ramp_rate)

    def speed(self, index: int) -> float:
        """Airspeed at sample ``index`` (≥ the index of the last change)."""
        return float(self.speeds(index, 1)[0])

    def speeds(self, index: int, count: int) -> NDArray[np.float64]:
        """Airspeeds at samples ``index`` … ``index + count − 1``."""
        elapsed = (np.arange(index, index + count) - self._start_index) / self.sample_rate
        travel = abs(self.setpoint - self._start_speed)
        step = self.ramp_rate * elapsed
        sign = math.copysign(1.0, self.setpoint - self._start_speed)
        return np.where(step >= travel, self.setpoint, self._start_speed + sign * step)

    def at_rest_from(self, index: int) -> int:
        """First sample ≥ ``index`` with the airspeed at its setpoint."""
        travel = abs(self.setpoint - self._start_speed)
        k = self._start_index + max(0, math.ceil(travel / self.ramp_rate * self.sample_rate))
        while k > self._start_index and self.speed(k - 1) == self.setpoint:
            k -= 1
        while self.speed(k) != self.setpoint:
            k += 1
        return max(k, index)

    def set(self, setpoint: float, index: int) -> None:
        """New setpoint (validated) from sample ``index`` on: the ramp restarts there."""
        setpoint = check_airspeed(setpoint)
        self._rebase(index)
        self.setpoint = setpoint

    def set_ramp_rate(self, rate: float, index: int) -> None:
        """New ramp rate (validated) from sample ``index`` on."""
        rate = check_ramp_rate(rate)
        self._rebase(index)
        self.ramp_rate = rate

    def _rebase(self, index: int) -> None:
        self._start_speed = self.speed(index)
        self._start_index = index
