"""Synthetic records with known answers, for the statistical acceptance of the analysis
(issue 15): tests/unit/blade_analysis/test_phantom_modes.py, test_motion_confusion.py,
test_turbulence_flutter_search.py and docs/make_validation.py ("Analysis on synthetic records
with known answers") use the same ones.

Pure (numpy, scipy). Each generator takes a ``numpy.random.Generator``; the seeds used by the
tests and the report are theirs, not analysis.md's (whose cases differ: two modes at 15.8 and
41 Hz in one channel).

Users rehearsing their own flutter-test software can use them the same way: every record comes
with its truth.
"""

from __future__ import annotations

import math
from collections import Counter
from functools import lru_cache

import numpy as np
from scipy import signal as sps
from scipy.integrate import solve_ivp

from . import classify, modal, prediction

__all__ = ["FS", "white_noise", "three_mode_decay", "MOTION_CLASSES", "NOISE_LEVELS",
           "motion_confusion", "modal_noise_statistics", "mode_interval_coverage",
           "binary_flutter_poles", "flutter_sequence", "prediction_coverage",
           "TURBULENCE_SPEEDS", "turbulence_flutter_search"]

FS = 1000.0
CHANNELS = 4


# ---------------------------------------------------------------------------------- modal

def white_noise(seed: int, seconds: float = 4.0, channels: int = CHANNELS) -> np.ndarray:
    """(samples, channels) of unit white noise: a record with no mode in it."""
    return np.random.default_rng(seed).standard_normal((int(seconds * FS), channels))


def three_mode_decay(seed: int, seconds: float = 2.0):
    """(record, [(f, ζ)], noise level): a 3-mode free decay over 4 channels.

    Frequencies 4.3, 11.6 and 23 Hz ± 10 %, ζ 0.5-4 %, random shapes and phases, white sensor
    noise of 2-10 % of each channel's RMS.
    """
    rng = np.random.default_rng(10_000 + seed)
    t = np.arange(int(seconds * FS)) / FS
    truth = [(f * rng.uniform(0.9, 1.1), rng.uniform(0.005, 0.04)) for f in (4.3, 11.6, 23.0)]
    y = np.zeros((t.size, CHANNELS))
    for f, z in truth:
        wn = 2 * math.pi * f / math.sqrt(1 - z * z)
        y += np.outer(np.exp(-z * wn * t) * np.cos(2 * math.pi * f * t + rng.uniform(0, 2 * math.pi)),
                      rng.uniform(0.3, 1.0, CHANNELS) * rng.choice([-1, 1], CHANNELS))
    level = rng.uniform(0.02, 0.10)
    y += level * np.sqrt(np.mean(y ** 2, axis=0)) * rng.standard_normal(y.shape)
    return y, truth, level


def modal_noise_statistics(method: str, trials: int, *,
                           noise_trials: int | None = None) -> dict[str, object]:
    """Modes found in ``noise_trials`` (default ``trials``) white-noise records and in
    ``trials`` noisy 3-mode decays: phantoms (a mode more than 2 % from every true one), missed
    modes, and the largest errors of the real ones."""
    noise_trials = trials if noise_trials is None else noise_trials
    # (bootstrap=0: which modes are found, and their estimates, do not depend on the bootstrap,
    # which only sets the standard errors; mode_interval_coverage tests those)
    noise_modes = sum(len(modal.identify_free_decay(white_noise(seed), FS, method=method,
                                                    bootstrap=0))
                      for seed in range(noise_trials))
    phantoms, missed, worst_f, worst_z = [], [], 0.0, 0.0
    for seed in range(trials):
        y, truth, level = three_mode_decay(seed)
        modes = modal.identify_free_decay(y, FS, method=method, bootstrap=0)
        for m in modes:
            if min(abs(m.frequency / f - 1) for f, _ in truth) > 0.02:
                phantoms.append((seed, round(level, 3), round(m.frequency, 2),
                                 round(m.damping_ratio, 4)))
        for f, z in truth:
            near = [m for m in modes if abs(m.frequency / f - 1) <= 0.02]
            if not near:
                missed.append((seed, round(f, 2)))
                continue
            worst_f = max(worst_f, abs(near[0].frequency / f - 1))
            worst_z = max(worst_z, abs(near[0].damping_ratio - z))
    return {"method": method, "trials": trials, "noise_trials": noise_trials,
            "noise_modes": noise_modes,
            "phantoms": phantoms, "missed": missed, "worst_frequency_error": worst_f,
            "worst_damping_error": worst_z}


def mode_interval_coverage(method: str, trials: int, *, level: float = 0.90,
                           bootstrap: int = 20, first_seed: int = 500) -> dict[str, float]:
    """How often the ``level`` intervals of :meth:`blade_analysis.modal.Mode.interval` hold the
    true frequency and damping, over the 3 modes of ``trials`` noisy decays (seeds from
    ``first_seed``, not those of :func:`modal_noise_statistics`)."""
    hits_f = hits_z = total = 0
    for seed in range(first_seed, first_seed + trials):
        y, truth, _ = three_mode_decay(seed)
        modes = modal.identify_free_decay(y, FS, method=method, bootstrap=bootstrap)
        for f, z in truth:
            m = min(modes, key=lambda m: abs(m.frequency - f))
            (f_lo, f_hi), (z_lo, z_hi) = m.interval(level)
            total += 1
            hits_f += f_lo <= f <= f_hi
            hits_z += z_lo <= z <= z_hi
    return {"method": method, "modes": total, "level": level, "bootstrap": bootstrap,
            "frequency": hits_f / total, "damping": hits_z / total}


# --------------------------------------------------------------------------- motion classes

SECONDS = 10.0
NOISE_LEVELS = (0.0, 0.01, 0.025, 0.05)
TRIALS = 5                       # per class and noise level
N = int(SECONDS * FS)
N_IRREGULAR = 2 * N              # Rössler and random: 20 s (≥ 160 section points)
N_FORCED = 4 * N                 # Duffing-Ueda at 5 Hz: 40 s (200 stroboscopic points)


def _t() -> np.ndarray:
    return np.arange(N) / FS


def periodic(rng):
    """An LCO-like fundamental 8-16 Hz with 2-5 harmonics (random amplitudes and phases)."""
    f = rng.uniform(8, 16)
    x = sum(rng.uniform(0.05, 0.5) ** k * np.sin(2 * np.pi * (k + 1) * f * _t() + rng.uniform(0, 6))
            for k in range(rng.integers(2, 6)))
    return x, {"dominant_frequency": f}, ("periodic", 1)


def period_two(rng):
    """A fundamental 8-16 Hz with a subharmonic of relative amplitude 0.2-0.5."""
    f = rng.uniform(8, 16)
    x = np.sin(2 * np.pi * f * _t()) + rng.uniform(0.2, 0.5) * np.sin(np.pi * f * _t() + rng.uniform(0, 6))
    return x, {"dominant_frequency": f}, ("periodic", 2)


def quasi_periodic(rng):
    """Two incommensurate tones (golden ratio), the second at 0.1-1 of the first."""
    f = rng.uniform(5, 9)
    x = np.sin(2 * np.pi * f * _t()) + rng.uniform(0.1, 1.0) * np.sin(
        2 * np.pi * f * (1 + math.sqrt(5)) / 2 * _t() + rng.uniform(0, 6))
    return x, {"dominant_frequency": f}, ("quasi-periodic", None)


@lru_cache(maxsize=None)
def _rossler(seconds: float = 90.0) -> np.ndarray:
    scale = 2 * np.pi * 8 / 1.07                     # the attractor's main line → 8 Hz
    t = np.arange(int(seconds * FS)) / FS * scale
    sol = solve_ivp(lambda _t, y: [-y[1] - y[2], y[0] + 0.2 * y[1], 0.2 + y[2] * (y[0] - 5.7)],
                    (0, t[-1]), [1.0, 1.0, 0.0], t_eval=t, rtol=1e-8, atol=1e-8, method="DOP853")
    return sol.y[0][int(10 * FS):]                   # transient dropped


@lru_cache(maxsize=None)
def _duffing_ueda(seconds: float = 130.0, forcing_hz: float = 5.0) -> np.ndarray:
    scale = 2 * np.pi * forcing_hz                   # x'' + 0.05x' + x³ = 7.5 cos τ, τ = scale·t
    t = np.arange(int(seconds * FS)) / FS * scale
    sol = solve_ivp(lambda tau, y: [y[1], -0.05 * y[1] - y[0] ** 3 + 7.5 * math.cos(tau)],
                    (0, t[-1]), [1.0, 0.0], t_eval=t, rtol=1e-8, atol=1e-8, method="DOP853")
    return sol.y[0][int(10 * FS):]


def chaotic(rng, n=None):
    """The Rössler attractor's x (a = b = 0.2, c = 5.7), scaled to an ≈ 8 Hz main line (maxima
    section), or the forced Duffing-Ueda oscillator (B = 7.5) at 5 Hz (stroboscopic)."""
    if rng.random() < 0.5:
        x, n = _rossler(), n or N_IRREGULAR
        start = rng.integers(0, x.size - n)
        return x[start:start + n], {"dominant_frequency": 8.0}, ("chaotic", None)
    x, n = _duffing_ueda(), n or N_FORCED
    start = rng.integers(0, x.size - n)
    return x[start:start + n], {"forcing_period": 0.2}, ("chaotic", None)


def random_response(rng, n=None):
    """One or two lightly damped modes (8-22 Hz, ζ 0.005-0.03) driven by white noise."""
    n = n or N_IRREGULAR
    x = np.zeros(n)
    for _ in range(rng.integers(1, 3)):
        f, z = rng.uniform(8, 22), rng.uniform(0.005, 0.03)
        wn = 2 * np.pi * f
        p = np.exp(complex(-z * wn, wn * math.sqrt(1 - z * z)) / FS)
        drive = rng.standard_normal(n + 5000)
        x += sps.lfilter([1.0], [1.0, -2 * p.real, abs(p) ** 2], drive)[5000:]
    return x, {}, ("random", None)


MOTION_CLASSES = {"periodic": periodic, "period-2": period_two, "quasi-periodic": quasi_periodic,
           "chaotic": chaotic, "random": random_response}


def motion_confusion(trials: int = TRIALS) -> dict[tuple[str, float], Counter]:
    """{(class, noise level): Counter of outcomes}: "ok" for the right class (and period),
    otherwise the description given. Windows: 10 s for the regular classes, 20 s (Rössler,
    random) and 40 s (Duffing-Ueda), so that the irregular ones hold the ≥ 100 section points
    that telling chaos from random motion needs."""
    out: dict[tuple[str, float], Counter] = {}
    for c, (name, make) in enumerate(MOTION_CLASSES.items()):
        for j, level in enumerate(NOISE_LEVELS):
            tally: Counter = Counter()
            for trial in range(trials):
                rng = np.random.default_rng([1000 + c, j, trial])
                x, kwargs, truth = make(rng)
                x = x + level * np.std(x) * rng.standard_normal(x.size)
                got = classify.classify_motion(x, FS, **kwargs)
                ok = (got.label, got.period if truth[1] else None) == truth
                tally[got.description if not ok else "ok"] += 1
            out[(name, level)] = tally
    return out


# ------------------------------------------------------------------------ flutter prediction

#: flutter speed of :func:`binary_flutter_poles` at ρ = 1.2 (where mode 2's ζ crosses zero)
BINARY_FLUTTER_SPEED = 8.528


def binary_flutter_poles(speed: float, density: float = 1.2):
    """A 2-DOF typical section (analysis.md AT-6): K = diag(ω₁², ω₂²) + q·60·[[0, 1], [−1, −0.3]],
    C = diag(2ζω) + U·diag(0.6, 0.3), ω = 2π·(10, 15.8), ζ = 0.02; [(f, ζ)] of its two modes,
    lowest first. Coalescence ("hard") flutter at 8.528 m/s."""
    w = 2 * math.pi * np.array([10.0, 15.8])
    q = 0.5 * density * speed ** 2
    K = np.diag(w ** 2) + q * 60 * np.array([[0.0, 1.0], [-1.0, -0.3]])
    C = np.diag(2 * 0.02 * w) + speed * np.diag([0.6, 0.3])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -C]])
    lam = np.linalg.eigvals(A)
    lam = sorted(lam[lam.imag > 0], key=lambda v: v.imag)
    return [(v.imag / (2 * math.pi), -v.real / abs(v)) for v in lam]


@lru_cache(maxsize=None)
def _blade_modes():
    """Model II's flap 1 and torsion 1 against airspeed (the core's eigenvalues)."""
    from blade_sim import load_blade
    from blade_sim.stability import flutter_search

    eig = flutter_search(load_blade("model_II"), np.arange(8.0, 27.01, 0.25))
    col = int(eig.flutter_mode)
    other = eig.mode_labels.index("flap 1")
    return (eig.airspeeds, eig.frequency[:, other], eig.damping[:, other],
            eig.frequency[:, col], eig.damping[:, col], float(eig.flutter_speed))


def flutter_sequence(kind: str, rng, points: int, damping_noise: float,
                     frequency_noise: float = 0.02):
    """(speeds, [(f₁, ζ₁, f₂, ζ₂)], stds, true flutter speed, density): a subcritical test
    sequence of ``points`` airspeeds from 40-60 % to 80-95 % of the flutter speed, with white
    measurement noise of the given standard deviations (also returned as the stated stds).

    kind: "binary" (the 2-DOF section), "blade" (model II's flap 1 and torsion 1, from the
    core's eigenvalues), or "soft" (one mode, ζ = ζ₀(1 − (q/q_F)^p), p 0.7-1.5, ζ₀ 2-6 %,
    V_F 15-30 m/s: a gradual, "soft" flutter, the case damping extrapolation is made for; f₁,
    ζ₁ repeat it).
    """
    lo, hi = rng.uniform(0.4, 0.6), rng.uniform(0.8, 0.95)
    if kind == "binary":
        vf, density = BINARY_FLUTTER_SPEED, 1.2
        speeds = np.linspace(lo, hi, points) * vf
        clean = [tuple(v for pole in binary_flutter_poles(u) for v in pole) for u in speeds]
    elif kind == "blade":
        grid, f1, z1, f2, z2, vf = _blade_modes()
        density = 1.225
        speeds = np.linspace(lo, hi, points) * vf
        clean = [tuple(float(np.interp(u, grid, c)) for c in (f1, z1, f2, z2)) for u in speeds]
    elif kind == "soft":
        vf, density = rng.uniform(15, 30), 1.225
        p, z0 = rng.uniform(0.7, 1.5), rng.uniform(0.02, 0.06)
        speeds = np.linspace(lo, hi, points) * vf
        clean = [(10.0, z0 * (1 - (u / vf) ** (2 * p)), 10.0, z0 * (1 - (u / vf) ** (2 * p)))
                 for u in speeds]
    else:
        raise ValueError(f"kind={kind!r}: binary, blade or soft")
    std = (frequency_noise, damping_noise, frequency_noise, damping_noise)
    rows = [tuple(v + s * rng.standard_normal() for v, s in zip(row, std)) for row in clean]
    return speeds, rows, [std] * points, vf, density


def prediction_coverage(kind: str, method: str, points: int, damping_noise: float,
                        trials: int, *, level: float = 0.90, first_seed: int = 0) -> dict:
    """How often ``method`` ("zw" or "damping")'s ``level`` interval (speed ± z·speed_std) held
    the true flutter speed over ``trials`` sequences, and the largest error of a prediction
    given confidence "high"."""
    from scipy.stats import norm

    k = float(norm.ppf(0.5 + level / 2))
    covered, predicted, high, worst_high = 0, 0, 0, 0.0
    declined: Counter[str] = Counter()
    for trial in range(first_seed, first_seed + trials):
        rng = np.random.default_rng([points, int(damping_noise * 1e5), trial])
        speeds, rows, stds, vf, density = flutter_sequence(kind, rng, points, damping_noise)
        if method == "zw":
            p = prediction.zimmerman_weissenburger(speeds, rows, stds, density=density)
        else:
            crit = [r[3] for r in rows]
            p = prediction.damping_extrapolation(speeds, crit, [s[3] for s in stds],
                                                 density=density)
        if p.speed is None or p.speed_std is None:
            declined[p.confidence] += 1
            continue
        predicted += 1
        covered += abs(p.speed - vf) <= k * p.speed_std
        if p.confidence == "high":
            high += 1
            worst_high = max(worst_high, abs(p.speed / vf - 1))
    return {"kind": kind, "method": method, "points": points, "damping_noise": damping_noise,
            "trials": trials, "predicted": predicted, "declined": dict(declined),
            "coverage": covered / predicted if predicted else None, "high": high,
            "worst_high_error": worst_high}


# ------------------------------------------------------------------- tunnel turbulence

#: The turbulence-only flutter search of issue 15 (model II, type 0, attached flow).
TURBULENCE_SPEEDS = (15.0, 17.0, 19.0, 21.0, 23.0, 24.0, 25.0)


@lru_cache(maxsize=1)
def _critical_eigenvalues() -> tuple[float, dict[float, complex]]:
    from blade_sim.params import load_blade
    from blade_sim.stability import flutter_search

    result = flutter_search(load_blade("model_II"), np.arange(14.0, 26.5, 0.5), stall=False,
                            geometric_nonlinearity=False)
    column = result.flutter_mode
    return result.flutter_speed, {float(u): complex(result.eigenvalues[k, column])
                                  for k, u in enumerate(result.airspeeds)}


def turbulence_flutter_search(seed: int, *, speeds=TURBULENCE_SPEEDS, dwell: float = 120.0,
                              intensity: float = 0.005, length_scale: float = 0.2):
    """Model II buffeted by Dryden turbulence (the rig core, no plucks) for ``dwell`` s at each
    airspeed, each point through the analyzer's per-point analysis and flutter monitor.

    Returns (rows, summary, flutter speed): per speed (U, true f, true ζ of the flutter-critical
    mode from the eigenvalues, the identified ζ nearest in frequency within 5 % or None, the
    point result), the :class:`~blade_analysis.points.FlutterSummary` after the last point,
    and the eigen flutter speed.
    """
    from blade_sim.params import load_blade
    from blade_sim.rig import Rig, RigConfig
    from blade_sim.turbulence import Turbulence

    from .points import FlutterMonitor, PointSettings, TestPoint, analyze_point

    flutter_speed, critical = _critical_eigenvalues()
    model = load_blade("model_II")
    settings = PointSettings()
    monitor = FlutterMonitor(settings)
    rows = []
    for index, speed in enumerate(speeds):
        rig = Rig(RigConfig(model, airspeed=speed, stall=False, geometric_nonlinearity=False,
                            turbulence=Turbulence(intensity, length_scale, seed)))
        samples = rig.advance(int(dwell * rig.fs))
        data = {c: samples.values[:, i] for i, c in enumerate(rig.channels)}
        result = analyze_point(TestPoint(index, speed, rig.fs, samples.times, data), settings)
        monitor.add(result)
        lam = critical[float(speed)]
        f_true = abs(lam.imag) / (2 * math.pi)
        z_true = -lam.real / abs(lam)
        near = [m for m in result.modes if abs(m.frequency - f_true) < 0.05 * f_true]
        found = min(near, key=lambda m: abs(m.frequency - f_true)).damping_ratio if near else None
        rows.append((float(speed), f_true, z_true, found, result))
    return rows, monitor.summary(), flutter_speed
