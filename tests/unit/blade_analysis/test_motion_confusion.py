"""Statistical acceptance of the motion classes (issue 15, part 3): the confusion matrix.

Five classes × sensor noise 0, 1, 2.5 and 5 % of the signal RMS, at 1 kHz, seeds not used in
tuning (the rules were set on seeds 0-5 of similar generators). Windows: 10 s for the regular
classes; 20 s (Rössler, random) and 40 s (Duffing-Ueda) for the irregular ones, so that their
sections hold the ≥ 100 points (cycles) that telling chaos from random motion needs; shorter
ones must be called indeterminate, never random or chaotic (last test):

* periodic: an LCO-like fundamental 8-16 Hz with 2-5 harmonics (random amplitudes and phases);
* period-2: a fundamental with a subharmonic of relative amplitude 0.2-0.5;
* quasi-periodic: two incommensurate tones (golden ratio), the second at 0.1-1 of the first;
* chaotic: the Rössler attractor's x (a = b = 0.2, c = 5.7), scaled to an ≈ 8 Hz main line
  (autonomous, maxima section), and the forced Duffing-Ueda oscillator (B = 7.5) at 5 Hz
  (stroboscopic section);
* random: one or two lightly damped modes (ζ 0.005-0.03) driven by white noise.

Asserted: every record gets its own class (periodic ones with the right period), and above all
noise, or noise on a periodic or quasi-periodic signal, is never called chaotic. The matrix is in
docs/validation.md.
"""

from __future__ import annotations

import math
from collections import Counter
from functools import lru_cache

import numpy as np
import pytest
from scipy import signal as sps
from scipy.integrate import solve_ivp

from blade_analysis import classify

FS = 1000.0
SECONDS = 10.0
NOISE = (0.0, 0.01, 0.025, 0.05)
TRIALS = 5                       # per class and noise level
N = int(SECONDS * FS)
N_IRREGULAR = 2 * N              # Rössler and random: 20 s (≥ 160 section points)
N_FORCED = 4 * N                 # Duffing-Ueda at 5 Hz: 40 s (200 stroboscopic points)


def _t() -> np.ndarray:
    return np.arange(N) / FS


def periodic(rng):
    f = rng.uniform(8, 16)
    x = sum(rng.uniform(0.05, 0.5) ** k * np.sin(2 * np.pi * (k + 1) * f * _t() + rng.uniform(0, 6))
            for k in range(rng.integers(2, 6)))
    return x, {"dominant_frequency": f}, ("periodic", 1)


def period_two(rng):
    f = rng.uniform(8, 16)
    x = np.sin(2 * np.pi * f * _t()) + rng.uniform(0.2, 0.5) * np.sin(np.pi * f * _t() + rng.uniform(0, 6))
    return x, {"dominant_frequency": f}, ("periodic", 2)


def quasi_periodic(rng):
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
    if rng.random() < 0.5:
        x, n = _rossler(), n or N_IRREGULAR
        start = rng.integers(0, x.size - n)
        return x[start:start + n], {"dominant_frequency": 8.0}, ("chaotic", None)
    x, n = _duffing_ueda(), n or N_FORCED
    start = rng.integers(0, x.size - n)
    return x[start:start + n], {"forcing_period": 0.2}, ("chaotic", None)


def random_response(rng, n=None):
    n = n or N_IRREGULAR
    x = np.zeros(n)
    for _ in range(rng.integers(1, 3)):
        f, z = rng.uniform(8, 22), rng.uniform(0.005, 0.03)
        wn = 2 * np.pi * f
        p = np.exp(complex(-z * wn, wn * math.sqrt(1 - z * z)) / FS)
        drive = rng.standard_normal(n + 5000)
        x += sps.lfilter([1.0], [1.0, -2 * p.real, abs(p) ** 2], drive)[5000:]
    return x, {}, ("random", None)


CLASSES = {"periodic": periodic, "period-2": period_two, "quasi-periodic": quasi_periodic,
           "chaotic": chaotic, "random": random_response}


def confusion() -> dict[tuple[str, float], Counter]:
    out: dict[tuple[str, float], Counter] = {}
    for c, (name, make) in enumerate(CLASSES.items()):
        for j, level in enumerate(NOISE):
            tally: Counter = Counter()
            for trial in range(TRIALS):
                rng = np.random.default_rng([1000 + c, j, trial])
                x, kwargs, truth = make(rng)
                x = x + level * np.std(x) * rng.standard_normal(x.size)
                got = classify.classify_motion(x, FS, **kwargs)
                ok = (got.label, got.period if truth[1] else None) == truth
                tally[got.description if not ok else "ok"] += 1
            out[(name, level)] = tally
    return out


@pytest.fixture(scope="module")
def matrix():
    return confusion()


def test_every_class_is_recognised_at_every_noise_level(matrix):
    wrong = {key: dict(t) for key, t in matrix.items() if t["ok"] != TRIALS}
    assert wrong == {}


def test_noise_and_regular_motion_are_never_chaos(matrix):
    called_chaos = {key: t["chaotic"] for key, t in matrix.items()
                    if key[0] != "chaotic" and t["chaotic"]}
    assert called_chaos == {}


def test_white_noise_is_random_not_chaotic():
    for seed in range(5):
        got = classify.classify_motion(np.random.default_rng(2000 + seed).standard_normal(N), FS)
        assert got.label == "random", (seed, got.reasons)


def test_too_few_cycles_to_tell_chaos_from_random_is_indeterminate():
    """5 s of forced chaos (25 stroboscopic points) or of a 6-Hz random mode (≈ 30 maxima)."""
    for trial in range(5):
        rng = np.random.default_rng([3000, trial])
        x, kwargs, _ = chaotic(rng, n=int(5 * FS))
        got = classify.classify_motion(x, FS, **kwargs)
        assert got.label == "indeterminate", got.reasons
        wn = 2 * np.pi * 6.0
        p = np.exp(complex(-0.02 * wn, wn) / FS)
        x = sps.lfilter([1.0], [1.0, -2 * p.real, abs(p) ** 2], rng.standard_normal(5000))
        got = classify.classify_motion(x, FS)
        assert got.label == "indeterminate", got.reasons
