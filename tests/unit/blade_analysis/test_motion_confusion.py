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

import numpy as np
import pytest
from scipy import signal as sps

from blade_analysis import classify
from blade_analysis.synthetic import FS, N, TRIALS, chaotic, motion_confusion

# CPU-bound for tens of seconds: on the ros2 CLI tests' worker (pytest-xdist --dist loadgroup),
# never beside their `ros2 topic hz` measurement of a real-time rig, which needs a free core
pytestmark = pytest.mark.xdist_group("ros2cli")


@pytest.fixture(scope="module")
def matrix():
    return motion_confusion()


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
