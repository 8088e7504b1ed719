"""Statistical acceptance of modal identification (issue 15, part 1): noise yields no mode.

Over many seeds, not one lucky seed, and with cases unlike analysis.md §6 (whose decays are two
modes at 15.8 and 41 Hz in one channel):

* pure white noise, 4 channels, 4 s at 1 kHz: no stable mode at all, by matrix pencil, ERA and
  SSI-cov (before the signal-rank anchoring, 35 of 40 such records gave a "mode");
* 3-mode free decays (frequencies drawn around 4.3, 11.6 and 23 Hz, ζ 0.5-4 %, random shapes
  over 4 channels, 2-10 % white sensor noise): no mode other than the three, and each of the
  three found with |Δf/f| < 0.5 % and |Δζ| < 0.002.

The numbers are in docs/validation.md ("Modal identification on noise").
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_analysis import modal

FS = 1000.0
CHANNELS = 4


def _noise(seed: int, seconds: float = 4.0) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal((int(seconds * FS), CHANNELS))


def _three_mode_decay(seed: int, seconds: float = 2.0):
    """(record, [(f, ζ)], noise level): a 3-mode decay with white sensor noise."""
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


@pytest.mark.parametrize("method, trials", [("mp", 200), ("era", 50)])
def test_white_noise_gives_no_mode(method, trials):
    found = [m for seed in range(trials)
             for m in modal.identify_free_decay(_noise(seed), FS, method=method)]
    assert found == []


def test_white_noise_gives_no_output_only_mode():
    found = [m for seed in range(200) for m in modal.identify_output_only(_noise(seed), FS)]
    assert found == []


@pytest.mark.parametrize("method, trials", [("mp", 200), ("era", 50)])
def test_noisy_decays_give_their_modes_and_no_other(method, trials):
    phantoms, missed, worst_f, worst_z = [], [], 0.0, 0.0
    for seed in range(trials):
        y, truth, level = _three_mode_decay(seed)
        modes = modal.identify_free_decay(y, FS, method=method)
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
    assert phantoms == []
    assert missed == []
    assert worst_f < 0.005 and worst_z < 0.002, (worst_f, worst_z)
