"""Excitation waveforms with exact first and second derivatives.

Each waveform is a frozen dataclass. ``w.evaluate(t)`` takes an array of times and returns
``(x, ẋ, ẍ)`` arrays; ``w(t)`` is the scalar form, the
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

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Burst", "Constant", "LinearSweep", "LogSweep", "Sine", "Step", "Sum", "Waveform"]

_TWO_PI = 2.0 * math.pi
Triple = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def _check(name: str, value: float, *, positive: bool = False, nonneg: bool = False) -> None:
    if not math.isfinite(value):
        raise ValueError(f"{name}={value!r} must be finite")
    if positive and value <= 0.0:
        raise ValueError(f"{name}={value!r} must be > 0")
    if nonneg and value < 0.0:
        raise ValueError(f"{name}={value!r} must be >= 0")


def _smoothstep(u: NDArray[np.float64]) -> Triple:
    """Quintic smoothstep S(u) = 10u³ − 15u⁴ + 6u⁵ on [0, 1] with S', S'' (zero at both ends)."""
    return (u**3 * (10.0 - 15.0 * u + 6.0 * u * u), 30.0 * u * u * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


#: Ramps shorter than this [s] are no ramp: 1/ramp² would overflow (found by the fuzz tests).
MIN_RAMP = 1e-6


def _envelope(t: NDArray[np.float64], start: float, stop: float, ramp: float) -> Triple:
    """On/off envelope: 0 before start, 1 in between, 0 after stop, with C² quintic ramps
    (a ramp below MIN_RAMP is treated as none)."""
    on = (t >= start) & (t <= stop)
    e = on.astype(float)
    de = np.zeros_like(t)
    dde = np.zeros_like(t)
    if ramp >= MIN_RAMP:
        for edge, direction in ((start, 1.0), (stop, -1.0)):
            s = (t - edge) * direction  # time since the start / until the stop
            inside = on & (s >= 0.0) & (s < ramp)
            if np.any(inside):
                v, dv, ddv = _smoothstep(np.clip(s / ramp, 0.0, 1.0))
                e = np.where(inside, v, e)
                de = np.where(inside, direction * dv / ramp, de)
                dde = np.where(inside, ddv / ramp**2, dde)
    return e, de, dde


def _product(env: Triple, sig: Triple) -> Triple:
    e, de, dde = env
    s, ds, dds = sig
    return e * s, de * s + e * ds, dde * s + 2.0 * de * ds + e * dds


class Waveform:
    """A waveform of time: position, rate and acceleration, vectorised (:meth:`evaluate`), with a
    scalar call on top."""

    def evaluate(self, t: ArrayLike) -> Triple:  # pragma: no cover - overridden
        raise NotImplementedError

    def __call__(self, t: float) -> tuple[float, float, float]:
        x, dx, ddx = self.evaluate(np.array([t], dtype=float))
        return float(x[0]), float(dx[0]), float(ddx[0])


def _chirp(amplitude: float, arg: NDArray[np.float64], w: NDArray[np.float64],
           dw: NDArray[np.float64] | float) -> Triple:
    """A sin(arg(t)) with arg' = w, w' = dw."""
    s, c = np.sin(arg), np.cos(arg)
    return amplitude * s, amplitude * w * c, amplitude * (dw * c - w * w * s)


@dataclass(frozen=True)
class Constant(Waveform):
    """x = value (e.g. a static cam offset)."""

    value: float

    def evaluate(self, t: ArrayLike) -> Triple:
        t = np.asarray(t, dtype=float)
        zero = np.zeros_like(t)
        return np.full_like(t, self.value), zero, zero.copy()


@dataclass(frozen=True)
class Sine(Waveform):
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

    def evaluate(self, t: ArrayLike) -> Triple:
        t = np.asarray(t, dtype=float)
        w = _TWO_PI * self.frequency
        sig = _chirp(self.amplitude, w * (t - self.start) + self.phase, np.full_like(t, w), 0.0)
        return _product(_envelope(t, self.start, self.stop, self.ramp), sig)


@dataclass(frozen=True)
class LinearSweep(Waveform):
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

    def evaluate(self, t: ArrayLike) -> Triple:
        t = np.asarray(t, dtype=float)
        tau = t - self.start
        rate = (self.f1 - self.f0) / self.duration
        sig = _chirp(self.amplitude, _TWO_PI * (self.f0 * tau + 0.5 * rate * tau * tau),
                     _TWO_PI * (self.f0 + rate * tau), _TWO_PI * rate)
        return _product(_envelope(t, self.start, self.start + self.duration, self.ramp), sig)


@dataclass(frozen=True)
class LogSweep(Waveform):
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

    def evaluate(self, t: ArrayLike) -> Triple:
        t = np.asarray(t, dtype=float)
        tau = np.clip(t - self.start, 0.0, self.duration)  # the envelope zeroes outside
        k = math.log(self.f1 / self.f0) / self.duration
        growth = np.exp(k * tau)
        w = _TWO_PI * self.f0 * growth
        sig = _chirp(self.amplitude, _TWO_PI * self.f0 * (growth - 1.0) / k, w, k * w)
        return _product(_envelope(t, self.start, self.start + self.duration, self.ramp), sig)


@dataclass(frozen=True)
class Step(Waveform):
    """A step of ``amplitude`` at ``time`` with a C² quintic rise of ``rise_time`` (0 = ideal)."""

    amplitude: float
    time: float = 0.0
    rise_time: float = 0.0

    def __post_init__(self) -> None:
        _check("amplitude", self.amplitude)
        _check("rise_time", self.rise_time, nonneg=True)

    def evaluate(self, t: ArrayLike) -> Triple:
        t = np.asarray(t, dtype=float)
        if self.rise_time < MIN_RAMP:
            x = np.where(t >= self.time, self.amplitude, 0.0)
            return x, np.zeros_like(t), np.zeros_like(t)
        u = np.clip((t - self.time) / self.rise_time, 0.0, 1.0)
        e, de, dde = _smoothstep(u)
        ramp = (t >= self.time) & (t < self.time + self.rise_time)
        a = self.amplitude
        return (a * e, np.where(ramp, a * de / self.rise_time, 0.0),
                np.where(ramp, a * dde / self.rise_time**2, 0.0))


@dataclass(frozen=True)
class Burst(Waveform):
    """``cycles`` whole cycles of A sin(2πf(t − start)), then rest (a modal-test burst)."""

    amplitude: float
    frequency: float
    cycles: float
    start: float = 0.0

    def __post_init__(self) -> None:
        _check("amplitude", self.amplitude)
        _check("frequency", self.frequency, positive=True)
        _check("cycles", self.cycles, positive=True)

    def evaluate(self, t: ArrayLike) -> Triple:
        stop = self.start + self.cycles / self.frequency
        return Sine(self.amplitude, self.frequency, start=self.start, stop=stop).evaluate(t)


@dataclass(frozen=True)
class Sum(Waveform):
    """The sum of several waveforms."""

    parts: tuple[Waveform, ...] = field(default_factory=tuple)

    def evaluate(self, t: ArrayLike) -> Triple:
        t = np.asarray(t, dtype=float)
        x, dx, ddx = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
        for part in self.parts:
            a, b, c = part.evaluate(t)
            x, dx, ddx = x + a, dx + b, ddx + c
        return x, dx, ddx
