"""Excitation waveforms with exact first and second derivatives.

Each waveform is a frozen dataclass called as ``w(t) -> (x, ẋ, ẍ)``, the
:class:`blade_sim.excitation.TimeSignal` protocol. Amplitudes are SI (rad for the cam pitch θ,
m for the shake-table displacement v_b); frequencies are Hz; times are s. The paper's
θ = θ_c cos Ωt is ``Sine(theta_c, Omega / 2π, phase=π/2)``.

Start and stop edges can be softened by a quintic-smoothstep envelope of length ``ramp``, which
keeps the commanded acceleration continuous (the shake-table acceleration is a force on the blade).
Without a ramp a sine starts with a jump in velocity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["Burst", "Constant", "LinearSweep", "LogSweep", "Sine", "Step", "Sum"]

_TWO_PI = 2.0 * math.pi


def _check(name: str, value: float, *, positive: bool = False, nonneg: bool = False) -> None:
    if not math.isfinite(value):
        raise ValueError(f"{name}={value!r} must be finite")
    if positive and value <= 0.0:
        raise ValueError(f"{name}={value!r} must be > 0")
    if nonneg and value < 0.0:
        raise ValueError(f"{name}={value!r} must be >= 0")


def _smoothstep(u: float) -> tuple[float, float, float]:
    """Quintic smoothstep S(u) = 10u³ − 15u⁴ + 6u⁵ on [0, 1] with S', S'' (zero at both ends)."""
    return (u**3 * (10.0 - 15.0 * u + 6.0 * u * u), 30.0 * u * u * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


def _envelope(t: float, start: float, stop: float, ramp: float) -> tuple[float, float, float]:
    """On/off envelope: 0 before start, 1 in between, 0 after stop, C² quintic ramps."""
    if t < start or t > stop:
        return 0.0, 0.0, 0.0
    if ramp <= 0.0:
        return 1.0, 0.0, 0.0
    for edge, direction in ((start, 1.0), (stop, -1.0)):
        s = (t - edge) * direction  # time since the start / until the stop
        if 0.0 <= s < ramp:
            e, de, dde = _smoothstep(s / ramp)
            return e, direction * de / ramp, dde / ramp**2
    return 1.0, 0.0, 0.0


def _product(env: tuple[float, float, float], sig: tuple[float, float, float]
             ) -> tuple[float, float, float]:
    e, de, dde = env
    s, ds, dds = sig
    return e * s, de * s + e * ds, dde * s + 2.0 * de * ds + e * dds


@dataclass(frozen=True)
class Constant:
    """x = value (e.g. a static cam offset)."""

    value: float

    def __call__(self, t: float) -> tuple[float, float, float]:
        return self.value, 0.0, 0.0


@dataclass(frozen=True)
class Sine:
    """x = A sin(2πf(t − start) + phase), on [start, stop] with optional ramps."""

    amplitude: float
    frequency: float
    phase: float = 0.0
    start: float = 0.0
    stop: float = math.inf
    ramp: float = 0.0

    def __post_init__(self) -> None:
        _check("amplitude", self.amplitude)
        _check("frequency", self.frequency, positive=True)
        _check("ramp", self.ramp, nonneg=True)
        if self.stop <= self.start:
            raise ValueError(f"stop={self.stop} must be after start={self.start}")

    def __call__(self, t: float) -> tuple[float, float, float]:
        w = _TWO_PI * self.frequency
        arg = w * (t - self.start) + self.phase
        a = self.amplitude
        sig = (a * math.sin(arg), a * w * math.cos(arg), -a * w * w * math.sin(arg))
        return _product(_envelope(t, self.start, self.stop, self.ramp), sig)


@dataclass(frozen=True)
class LinearSweep:
    """Linear chirp from f0 to f1 over ``duration``: phase 2π(f0 τ + (f1−f0)τ²/(2T))."""

    amplitude: float
    f0: float
    f1: float
    duration: float
    start: float = 0.0
    ramp: float = 0.0

    def __post_init__(self) -> None:
        _check("amplitude", self.amplitude)
        _check("f0", self.f0, positive=True)
        _check("f1", self.f1, positive=True)
        _check("duration", self.duration, positive=True)

    def __call__(self, t: float) -> tuple[float, float, float]:
        tau = t - self.start
        rate = (self.f1 - self.f0) / self.duration
        arg = _TWO_PI * (self.f0 * tau + 0.5 * rate * tau * tau)
        w = _TWO_PI * (self.f0 + rate * tau)
        dw = _TWO_PI * rate
        a = self.amplitude
        sig = (a * math.sin(arg), a * w * math.cos(arg),
               a * (dw * math.cos(arg) - w * w * math.sin(arg)))
        return _product(_envelope(t, self.start, self.start + self.duration, self.ramp), sig)


@dataclass(frozen=True)
class LogSweep:
    """Exponential chirp from f0 to f1 over ``duration``: f(τ) = f0 (f1/f0)^{τ/T}."""

    amplitude: float
    f0: float
    f1: float
    duration: float
    start: float = 0.0
    ramp: float = 0.0

    def __post_init__(self) -> None:
        _check("amplitude", self.amplitude)
        _check("f0", self.f0, positive=True)
        _check("f1", self.f1, positive=True)
        _check("duration", self.duration, positive=True)
        if self.f0 == self.f1:
            raise ValueError("a log sweep needs f0 != f1; use Sine for a constant frequency")

    def __call__(self, t: float) -> tuple[float, float, float]:
        tau = t - self.start
        k = math.log(self.f1 / self.f0) / self.duration
        growth = math.exp(k * tau)
        arg = _TWO_PI * self.f0 * (growth - 1.0) / k
        w = _TWO_PI * self.f0 * growth
        dw = k * w
        a = self.amplitude
        sig = (a * math.sin(arg), a * w * math.cos(arg),
               a * (dw * math.cos(arg) - w * w * math.sin(arg)))
        return _product(_envelope(t, self.start, self.start + self.duration, self.ramp), sig)


@dataclass(frozen=True)
class Step:
    """A step of ``amplitude`` at ``time`` with a C² quintic rise of ``rise_time`` (0 = ideal)."""

    amplitude: float
    time: float = 0.0
    rise_time: float = 0.0

    def __post_init__(self) -> None:
        _check("amplitude", self.amplitude)
        _check("rise_time", self.rise_time, nonneg=True)

    def __call__(self, t: float) -> tuple[float, float, float]:
        if t < self.time:
            return 0.0, 0.0, 0.0
        s = t - self.time
        if s >= self.rise_time:
            return self.amplitude, 0.0, 0.0
        e, de, dde = _smoothstep(s / self.rise_time)
        a = self.amplitude
        return a * e, a * de / self.rise_time, a * dde / self.rise_time**2


@dataclass(frozen=True)
class Burst:
    """``cycles`` whole cycles of A sin(2πf(t − start)), then rest (a modal-test burst)."""

    amplitude: float
    frequency: float
    cycles: float
    start: float = 0.0

    def __post_init__(self) -> None:
        _check("amplitude", self.amplitude)
        _check("frequency", self.frequency, positive=True)
        _check("cycles", self.cycles, positive=True)

    def __call__(self, t: float) -> tuple[float, float, float]:
        stop = self.start + self.cycles / self.frequency
        return Sine(self.amplitude, self.frequency, start=self.start, stop=stop)(t)


@dataclass(frozen=True)
class Sum:
    """The sum of several signals."""

    parts: tuple[object, ...] = field(default_factory=tuple)

    def __call__(self, t: float) -> tuple[float, float, float]:
        x = dx = ddx = 0.0
        for part in self.parts:
            a, b, c = part(t)  # type: ignore[operator]
            x, dx, ddx = x + a, dx + b, ddx + c
        return x, dx, ddx
