"""Describing-function LCO prediction for the freeplay root (Eqs. 17-18, physics.md §5, §7).

The freeplay moment M_k(Δ) is replaced by an equivalent linear spring K_φe = δ K_φs (Eq. 18),
δ being the describing function of a dead band of half-width φ_a for Δ = φ_m + A sin ψ:

.. math:: \\delta(A,\\varphi_m)=1-\\frac1\\pi\\sum_{s=\\pm1}\\big[\\arcsin u_s+u_s\\sqrt{1-u_s^2}\\big],
          \\qquad u_s=\\mathrm{clip}\\big((\\varphi_a-s\\,\\varphi_m)/A,\\,-1,\\,1\\big).

Amplitude-stiffness alignment (the paper's procedure after Ref. 19):

* curve 1: the linear instability speed U_cr against K_φe (:func:`stiffness_instability_curve`,
  flutter or divergence, whichever comes first);
* curve 2: K_φe against the LCO amplitude φ_L (the describing function);
* for each airspeed U, every K_φe with U_cr(K_φe) = U gives an LCO of amplitude φ_L, reported
  as μ = φ_L/φ_a. The LCO is **stable** where U_cr rises with K_φe: a larger amplitude stiffens
  the spring (δ grows with A), which lifts U_cr above U and damps the growth; it is unstable
  where U_cr falls with K_φe.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from .errors import BladeSimError
from .params import BladeModel
from .stability import flutter_search

__all__ = ["FreeplayLCO", "InstabilityCurve", "describing_function", "freeplay_lco",
           "lco_amplitude", "stiffness_instability_curve"]

FloatArray = NDArray[np.float64]


def describing_function(amplitude: FloatArray | float, half_width: float,
                        mean: float = 0.0) -> FloatArray:
    """δ(A, φ_m) = K_φe/K_φs of a dead band ±φ_a for Δ = φ_m + A sin ψ (A > 0)."""
    a = np.asarray(amplitude, dtype=float)
    if np.any(a <= 0):
        raise BladeSimError("describing_function: amplitude must be > 0")
    total = np.zeros_like(a)
    for s in (1.0, -1.0):
        u = np.clip((half_width - s * mean) / a, -1.0, 1.0)
        total += np.arcsin(u) + u * np.sqrt(1.0 - u * u)
    return 1.0 - total / np.pi


def lco_amplitude(delta: float, half_width: float, mean: float = 0.0) -> float:
    """Invert the describing function: the amplitude A with δ(A, φ_m) = ``delta``."""
    if not 0.0 < delta < 1.0:
        raise BladeSimError(f"delta={delta!r} must lie strictly between 0 and 1")
    lo = half_width + abs(mean)
    f = lambda a: float(describing_function(a, half_width, mean)) - delta  # noqa: E731
    hi = 2.0 * lo
    while f(hi) < 0:
        hi *= 2.0
        if hi > 1e6 * lo:
            raise BladeSimError("lco_amplitude: no amplitude reaches that describing function")
    return float(brentq(f, lo * (1 + 1e-12), hi, xtol=1e-12 * lo))


@dataclass(frozen=True)
class InstabilityCurve:
    """Curve 1: instability speed against the equivalent-stiffness ratio δ = K_φe/K_φs."""

    ratio: FloatArray
    speed: FloatArray
    frequency: FloatArray
    kind: list[str]

    def interpolant(self) -> PchipInterpolator:
        """U_cr(δ), monotone-piecewise cubic through the computed points."""
        return PchipInterpolator(self.ratio, self.speed)


def stiffness_instability_curve(model: BladeModel, ratios: Sequence[float],
                                airspeeds: Sequence[float], *, setting_angle: float = 0.0,
                                geometric_nonlinearity: bool = True) -> InstabilityCurve:
    """U_cr(K_φe) for K_φe = ratio × K_φs with a linear root (curve 1).

    Each point is a :func:`~blade_sim.stability.flutter_search` over ``airspeeds`` with the
    torsion modes of that spring; the first of flutter and divergence is kept.
    """
    if model.root.condition != "spring":
        raise BladeSimError("the describing-function analysis needs a spring root")
    speed, freq, kind = [], [], []
    for ratio in ratios:
        linear = model.with_overrides({"root.pitch_stiffness": ratio * model.root.pitch_stiffness,
                                       "root.freeplay_half_width": 0.0,
                                       "root.preload_moment": 0.0})
        result = flutter_search(linear, airspeeds, setting_angle=setting_angle,
                                geometric_nonlinearity=geometric_nonlinearity)
        candidates = []
        if result.flutter_speed is not None:
            candidates.append((result.flutter_speed, result.flutter_frequency or 0.0, "flutter"))
        if result.divergence_speed is not None:
            candidates.append((result.divergence_speed, 0.0, "divergence"))
        if not candidates:
            candidates.append((np.inf, np.nan, "stable"))
        u, f, k = min(candidates)
        speed.append(u)
        freq.append(f)
        kind.append(k)
    return InstabilityCurve(np.asarray(ratios, float), np.asarray(speed), np.asarray(freq), kind)


@dataclass(frozen=True)
class FreeplayLCO:
    """Predicted limit cycles: one row per (airspeed, branch).

    Attributes
    ----------
    airspeed : [m/s]; ratio : δ = K_φe/K_φs; amplitude : φ_L [rad] of the root twist;
    mu : φ_L/φ_a; stable : branch stability; frequency : [Hz] of the critical mode;
    kind : "flutter" or "divergence" (a divergence crossing predicts no oscillation).
    """

    airspeed: FloatArray
    ratio: FloatArray
    amplitude: FloatArray
    mu: FloatArray
    stable: NDArray[np.bool_]
    frequency: FloatArray
    kind: list[str]
    curve: InstabilityCurve


def freeplay_lco(model: BladeModel, airspeeds: Sequence[float], *, half_width: float | None = None,
                 mean: float = 0.0, ratios: Sequence[float] | None = None,
                 search_speeds: Sequence[float] | None = None, setting_angle: float = 0.0,
                 geometric_nonlinearity: bool = True) -> FreeplayLCO:
    """μ = φ_L/φ_a against U with stable and unstable branches (Fig. 8).

    Parameters
    ----------
    model : BladeModel
        Spring root; ``root.freeplay_half_width`` is φ_a unless ``half_width`` is given.
    airspeeds : the speeds at which LCOs are sought [m/s].
    mean : φ_m, mean spring twist about the band centre [rad] (a preload shifts it; 0 for the
        symmetric case of Fig. 8).
    ratios : δ grid for curve 1 (default 0.1-1 in 28 steps).
    search_speeds : airspeed grid of each flutter search (default 1-60 m/s by 0.5).
    """
    phi_a = model.root.freeplay_half_width if half_width is None else half_width
    if phi_a <= 0.0:
        raise BladeSimError("freeplay_lco needs a freeplay half-width > 0")
    ratio_grid = np.asarray(ratios if ratios is not None else np.linspace(0.1, 1.0, 28), float)
    speeds = np.asarray(search_speeds if search_speeds is not None
                        else np.arange(1.0, 60.01, 0.5), float)
    curve = stiffness_instability_curve(model, ratio_grid, speeds, setting_angle=setting_angle,
                                        geometric_nonlinearity=geometric_nonlinearity)
    finite = np.isfinite(curve.speed)
    interp = PchipInterpolator(curve.ratio[finite], curve.speed[finite])
    slope = interp.derivative()
    freq = PchipInterpolator(curve.ratio[finite], np.nan_to_num(curve.frequency[finite]))
    ratio_fine = np.linspace(curve.ratio[finite][0], min(curve.ratio[finite][-1], 1.0 - 1e-9), 2001)
    rows: list[tuple[float, float, float, float, bool, float, str]] = []
    for U in np.asarray(airspeeds, float):
        g = interp(ratio_fine) - U
        for i in np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:])):
            r = float(brentq(lambda x: float(interp(x)) - U, ratio_fine[i], ratio_fine[i + 1]))
            nearest = int(np.argmin(np.abs(curve.ratio - r)))
            kind = curve.kind[nearest]
            amp = lco_amplitude(r, phi_a, mean)
            rows.append((float(U), r, amp, amp / phi_a, bool(slope(r) > 0), float(freq(r)), kind))
    if not rows:
        empty = np.zeros(0)
        return FreeplayLCO(empty, empty, empty, empty, np.zeros(0, bool), empty, [], curve)
    cols = list(zip(*rows))
    return FreeplayLCO(np.array(cols[0]), np.array(cols[1]), np.array(cols[2]), np.array(cols[3]),
                       np.array(cols[4], bool), np.array(cols[5]), list(cols[6]), curve)
