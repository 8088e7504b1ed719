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

import pytest

from blade_analysis import modal
from blade_analysis.synthetic import FS, modal_noise_statistics, white_noise

# CPU-bound for tens of seconds: on the ros2 CLI tests' worker (pytest-xdist --dist loadgroup),
# never beside their `ros2 topic hz` measurement of a real-time rig, which needs a free core
pytestmark = pytest.mark.xdist_group("ros2cli")


@pytest.mark.parametrize("method, trials", [("mp", 200), ("era", 50)])
def test_white_noise_gives_no_mode(method, trials):
    found = [m for seed in range(trials)
             for m in modal.identify_free_decay(white_noise(seed), FS, method=method)]
    assert found == []


def test_white_noise_gives_no_output_only_mode():
    found = [m for seed in range(200) for m in modal.identify_output_only(white_noise(seed), FS)]
    assert found == []


@pytest.mark.parametrize("method, trials", [("mp", 200), ("era", 50)])
def test_noisy_decays_give_their_modes_and_no_other(method, trials):
    stats = modal_noise_statistics(method, trials, noise_trials=0)   # (noise: the test above)
    assert stats["phantoms"] == []
    assert stats["missed"] == []
    assert stats["worst_frequency_error"] < 0.005 and stats["worst_damping_error"] < 0.002, stats
