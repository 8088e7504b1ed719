"""Calibrated flutter prediction (issue 15, part 2), over Monte Carlo trials of synthetic
subcritical sequences (blade_analysis.synthetic.flutter_sequence): the 2-DOF typical section,
model II itself (the core's eigenvalues) and a soft single-mode flutter; damping noise 0.001
and 0.003, frequency noise 0.02 Hz, 3 to 8 airspeeds from 40-60 % to 80-95 % of V_F.

* the 90 % interval (speed ± 1.645 σ) holds the true flutter speed in ≥ 85 % of the trials
  that predict, over the 240 trials of each predictor and case (40 per number of airspeeds
  and noise level; single cells of 40 range 0.80-1.00, binomial σ ≈ 0.05);
* a prediction labelled "high" is never more than 5 % off;
* damping extrapolation declines the coalescence (hump) cases as "not applicable".

Figures: docs/validation.md §7.
"""

from __future__ import annotations

import pytest

from blade_analysis.synthetic import prediction_coverage

# CPU-bound for tens of seconds: on the ros2 CLI tests' worker (pytest-xdist --dist loadgroup),
# never beside their `ros2 topic hz` measurement of a real-time rig, which needs a free core
pytestmark = pytest.mark.xdist_group("ros2cli")

CASES = [("binary", "zw"), ("blade", "zw"), ("soft", "damping")]


@pytest.mark.parametrize("kind, method", CASES, ids=[f"{k}-{m}" for k, m in CASES])
def test_ninety_percent_interval_covers_and_high_is_within_five_percent(kind, method):
    cells = [prediction_coverage(kind, method, n, noise, trials=40)
             for n in (3, 5, 8) for noise in (0.001, 0.003)]
    predicted = sum(c["predicted"] for c in cells)
    covered = sum(c["coverage"] * c["predicted"] for c in cells)
    assert predicted >= 200, cells
    assert covered / predicted >= 0.85, [(c["points"], c["damping_noise"], c["coverage"])
                                         for c in cells]
    assert max(c["worst_high_error"] for c in cells) <= 0.05, cells


@pytest.mark.parametrize("kind", ["binary", "blade"])
def test_damping_extrapolation_declines_coalescence_flutter(kind):
    c = prediction_coverage(kind, "damping", 5, 0.001, trials=20)
    assert c["declined"].get("not applicable", 0) + c["declined"].get("none", 0) >= 18, c
