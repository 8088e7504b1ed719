"""Tunnel turbulence: Dryden gusts on the sample grid, seeded, off by default.

The free stream of a real tunnel is not steady: grid and fan turbulence of a fraction of a
percent to a few percent of the airspeed buffets the blade all the time, and this broadband
response is what a flutter test identifies its modes from between plucks (output-only, e.g.
SSI-cov). The model here:

* **Spectra** — Dryden (MIL-F-8785C), isotropic: σ_u = σ_w = ``intensity`` × U, longitudinal
  integral scale L_u = ``length_scale`` and vertical L_w = L_u / 2. One-sided PSDs [(m/s)²/Hz]
  at frequency f [Hz], with Ω = 2πf / U:

  Φ_u(f) = σ_u² (4 L_u / U) / (1 + (L_u Ω)²),
  Φ_w(f) = σ_w² (2 L_w / U) (1 + 3 (L_w Ω)²) / (1 + (L_w Ω)²)²

  (:func:`dryden_psd`). A von Kármán spectrum differs from these mainly above the blade's
  modes' reduced frequencies; the rational Dryden forms have an exact state-space filter.
* **Filters** — u_g is a first-order Gauss-Markov process and w_g the Dryden vertical filter
  (1 + √3 τ s) / (1 + τ s)², τ = L_w / U, written as √3 x₁ + (1 − √3) x₂ with x₂ = x₁ filtered
  once more. Both are discretised *exactly* over each sample period at that period's airspeed
  (transition and noise covariance in closed form, :func:`_advance_filters`), so the variance and
  spectrum hold at any sample rate and through a tunnel ramp. The filters start stationary.
* **Where it enters** — uniform over the span (one-point turbulence: with L_u comparable to the
  0.5 m span, a partially coherent field would excite the higher bending modes less). u_g adds
  to the airspeed of each sample period (dynamic pressure and reduced time of every strip);
  w_g is the vertical gust of the strip inflow (:class:`blade_sim.excitation.Excitation`
  ``gust``), linearly interpolated between samples at the integrator's stage times. The
  ``airspeed`` channel still reads the tunnel's mean speed, as a pitot behind a settling chamber
  would.
* **Determinism** — sample k's white input comes from the generator seeded by (seed, 1,
  k // 1024) (the sensor noise uses (seed, k // 1024)), and the filters advance sample by sample
  in order, so the gusts are a function of the seed, the airspeed history and the sample index
  only, however a run is cut into calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .errors import SimulationError

__all__ = ["Turbulence", "GustGenerator", "SampledGust", "dryden_psd", "GUST_CHUNK"]

FloatArray = NDArray[np.float64]

#: Samples per white-noise generator of the gusts.
GUST_CHUNK = 1024
#: Distance from a sample instant, in sample periods, within which a time is that sample (the
#: stage times (k + c)·h of the integrator differ from k/f_s by a few ulp, never by this much).
SAMPLE_SNAP = 1e-9
#: Largest turbulence intensity accepted (σ/U).
MAX_INTENSITY = 0.2
_SQRT3 = math.sqrt(3.0)


@dataclass(frozen=True)
class Turbulence:
    """Tunnel turbulence settings (SI): ``intensity`` σ/U of both components (0 = off),
    ``length_scale`` the longitudinal integral scale L_u [m], ``seed`` of the gust stream."""

    intensity: float = 0.0
    length_scale: float = 0.2
    seed: int = 0

    def __post_init__(self) -> None:
        if isinstance(self.intensity, bool) or not isinstance(self.intensity, (int, float)) \
                or not (math.isfinite(self.intensity) and 0.0 <= self.intensity <= MAX_INTENSITY):
            raise SimulationError(f"turbulence intensity={self.intensity!r} must be within "
                                  f"0..{MAX_INTENSITY} (a fraction of the airspeed)")
        if isinstance(self.length_scale, bool) or not isinstance(self.length_scale, (int, float)) \
                or not (math.isfinite(self.length_scale) and 1e-3 <= self.length_scale <= 100.0):
            raise SimulationError(f"turbulence length_scale={self.length_scale!r} must be within "
                                  f"0.001..100 m")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise SimulationError(f"turbulence seed={self.seed!r} must be an integer >= 0")

    @property
    def enabled(self) -> bool:
        return self.intensity > 0.0


def dryden_psd(component: str, frequency: FloatArray, airspeed: float, intensity: float,
               length_scale: float) -> FloatArray:
    """One-sided Dryden PSD [(m/s)²/Hz] of ``"u"`` or ``"w"`` at ``frequency`` [Hz] (module
    docstring; L_w = L_u / 2)."""
    f = np.asarray(frequency, dtype=float)
    sigma2 = (intensity * airspeed) ** 2
    if component == "u":
        x = length_scale * 2.0 * np.pi * f / airspeed
        return sigma2 * 4.0 * length_scale / airspeed / (1.0 + x * x)
    if component == "w":
        lw = 0.5 * length_scale
        x = lw * 2.0 * np.pi * f / airspeed
        return sigma2 * 2.0 * lw / airspeed * (1.0 + 3.0 * x * x) / (1.0 + x * x) ** 2
    raise ValueError(f"component={component!r}: choose 'u' or 'w'")


@njit(cache=True, error_model="numpy")
def _advance_filters(state: FloatArray, normals: FloatArray, speeds: FloatArray, h: float,
                     length_u: float, length_w: float, out: FloatArray) -> None:
    """Advance the normalised filter states (ũ, x₁, x₂: unit stationary variance of ũ and of
    w̃ = √3 x₁ + (1 − √3) x₂) over one sample period per row of ``speeds`` [m/s], and write
    (ũ, w̃) at the end of each period into ``out``."""
    for k in range(speeds.size):
        U = speeds[k]
        if U > 0.0:
            # longitudinal: exact AR(1) of the Gauss-Markov process, time constant L_u / U
            e = math.exp(-U * h / length_u)
            state[0] = e * state[0] + math.sqrt(max(0.0, 1.0 - e * e)) * normals[k, 0]
            # vertical: x1' = p(-x1) + sqrt(p) n, x2' = p(x1 - x2), p = U / L_w; transition
            # e^{-ph} [[1, 0], [ph, 1]], noise covariance in closed form (a = 2ph)
            ph = U * h / length_w
            e = math.exp(-ph)
            a = 2.0 * ph
            ea = math.exp(-a)
            q11 = 0.5 * (1.0 - ea)
            q12 = 0.25 * (1.0 - ea * (1.0 + a))
            q22 = 0.125 * (2.0 - ea * (2.0 + 2.0 * a + a * a))
            x1 = e * state[1]
            x2 = e * (ph * state[1] + state[2])
            c11 = math.sqrt(max(q11, 0.0))
            c21 = q12 / c11 if c11 > 0.0 else 0.0
            c22 = math.sqrt(max(q22 - c21 * c21, 0.0))
            state[1] = x1 + c11 * normals[k, 1]
            state[2] = x2 + c21 * normals[k, 1] + c22 * normals[k, 2]
        out[k, 0] = state[0]
        out[k, 1] = _SQRT3 * state[1] + (1.0 - _SQRT3) * state[2]


class GustGenerator:
    """The normalised gust sequence of a run, sample by sample in order (module docstring).

    :meth:`extend` takes the mean airspeed of the next sample periods and returns (ũ, w̃), unit
    variance, at the samples that end them; the gusts are σ = ``intensity`` × U times these.
    :attr:`index` is the next sample to be generated, :attr:`last` the values at the sample
    before it (sample 0 holds the stationary initial state). :meth:`snapshot` and
    :meth:`restore` take the generator back (the rig does, when a run stops short of a chunk).
    """

    def __init__(self, turbulence: Turbulence, sample_rate: float) -> None:
        self.turbulence = turbulence
        self.h = 1.0 / float(sample_rate)
        self._cache: tuple[int, FloatArray] | None = None
        first = self._normals(0, 1)[0]
        # stationary start: var(ũ) = 1, var(x1) = 1/2, cov(x1, x2) = var(x2) = 1/4
        x1 = math.sqrt(0.5) * first[1]
        self.state = np.array([first[0], x1, 0.5 * x1 + math.sqrt(0.125) * first[2]])
        self.index = 1
        self.last = np.array([self.state[0], _SQRT3 * self.state[1]
                              + (1.0 - _SQRT3) * self.state[2]])

    def _normals(self, first: int, count: int) -> FloatArray:
        out = np.empty((count, 3))
        k = first
        while k < first + count:
            chunk = k // GUST_CHUNK
            if self._cache is None or self._cache[0] != chunk:
                rng = np.random.default_rng(np.random.SeedSequence(
                    [self.turbulence.seed, 1, chunk]))
                self._cache = (chunk, rng.standard_normal((GUST_CHUNK, 3)))
            lo = k - chunk * GUST_CHUNK
            n = min(GUST_CHUNK - lo, first + count - k)
            out[k - first:k - first + n] = self._cache[1][lo:lo + n]
            k += n
        return out

    def extend(self, speeds: FloatArray) -> FloatArray:
        """(ũ, w̃) rows at samples index … index + n − 1, after the n periods whose mean
        airspeeds [m/s] are ``speeds``."""
        speeds = np.ascontiguousarray(speeds, dtype=float)
        out = np.empty((speeds.size, 2))
        if speeds.size:
            t = self.turbulence
            _advance_filters(self.state, self._normals(self.index, speeds.size), speeds,
                             self.h, t.length_scale, 0.5 * t.length_scale, out)
            self.index += speeds.size
            self.last = out[-1].copy()
        return out

    def snapshot(self) -> tuple[FloatArray, int, FloatArray]:
        return self.state.copy(), self.index, self.last.copy()

    def restore(self, snapshot: tuple[FloatArray, int, FloatArray]) -> None:
        state, self.index, last = snapshot
        self.state, self.last = state.copy(), last.copy()


class SampledGust:
    """The vertical gust as a time signal for the integrator: w_g at the samples, linear in
    between (:class:`blade_sim.excitation.Excitation` ``gust``); keeps the latest samples."""

    def __init__(self, sample_rate: float, keep: int = 16384) -> None:
        self.fs = float(sample_rate)
        self.keep = keep
        self._first = 0                      # sample index of _values[0]
        self._values = np.zeros(1)           # w_g(sample 0) = 0 until set

    def set(self, first: int, values: FloatArray) -> None:
        """Samples ``first`` … of w_g [m/s] (continuing or overwriting the stored ones)."""
        end = first + len(values)
        stored_end = self._first + self._values.size
        if first > stored_end or first < self._first:
            raise SimulationError(f"gust samples from {first} do not continue the stored "
                                  f"{self._first}..{stored_end - 1}")
        head = self._values[:first - self._first]
        merged = np.concatenate([head, np.asarray(values, dtype=float)])
        drop = max(0, merged.size - self.keep)
        self._values = merged[drop:]
        self._first += drop
        assert self._first + self._values.size == end

    def evaluate(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """w_g at ``times`` [s]: the stored sample where a time is a sample instant (within
        :data:`SAMPLE_SNAP` of a sample period), else linear between the two samples around it.

        Computed from the sample index alone, so a value never depends on how many samples are
        stored beyond it: the rig's chunks end at a sample, where the stage times of the last
        step land (in floating point) a hair before or after that sample, and an interpolation
        over the stored grid (``np.interp``) then clamped to the last value in one cut and
        extrapolated into the next period in another, which broke cut-invariance (issue 25).
        """
        t = np.asarray(times, dtype=float)
        position = t * self.fs
        nearest = np.rint(position)
        on_sample = np.abs(position - nearest) <= SAMPLE_SNAP
        below = np.where(on_sample, nearest, np.floor(position)).astype(np.int64)
        fraction = np.where(on_sample, 0.0, position - below)
        local = below - self._first
        needed = local + (fraction > 0.0)
        if t.size and (local.min() < 0 or needed.max() >= self._values.size):
            raise SimulationError(
                f"gust wanted at t = {float(t.min()):.6f}..{float(t.max()):.6f} s, outside the "
                f"stored samples {self._first}..{self._first + self._values.size - 1}")
        upper = np.minimum(local + 1, self._values.size - 1)
        low_values = self._values[local]
        w = np.where(fraction > 0.0,
                     low_values + fraction * (self._values[upper] - low_values), low_values)
        zero = np.zeros_like(w)
        return w, zero, zero

    def __call__(self, t: float) -> tuple[float, float, float]:
        w, _, _ = self.evaluate(np.array([t]))
        return float(w[0]), 0.0, 0.0
