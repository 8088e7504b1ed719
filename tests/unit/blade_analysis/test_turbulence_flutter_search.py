"""Issue 15, part 5: a flutter search on tunnel turbulence alone (no plucks), model II.

The rig core (blade_sim.rig.Rig, Dryden turbulence 0.5 %, L_u = 0.2 m) at each airspeed for
120 s; the analyzer's per-point analysis (output-only SSI-cov on the random response) and its
flutter monitor; the critical mode's damping against the eigenvalues of the same model
(blade_analysis.synthetic.turbulence_flutter_search, which docs/validation.md §8 runs over six
seeds). Two turbulence seeds here, each a different realisation; more with
BLADE_TUNNEL_TURBULENCE_SEEDS=1,2,3,….
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from blade_analysis.synthetic import TURBULENCE_SPEEDS, turbulence_flutter_search

pytestmark = pytest.mark.xdist_group("ros2cli")    # CPU-bound: not beside the timing tests

SEEDS = [int(s) for s in os.environ.get("BLADE_TUNNEL_TURBULENCE_SEEDS", "1,2").split(",")]


@pytest.mark.parametrize("seed", SEEDS)
def test_turbulence_only_search_tracks_the_critical_damping_and_predicts_flutter(seed):
    rows, summary, flutter_speed = turbulence_flutter_search(seed)
    for speed, _f, _z, _found, result in rows:
        assert result.motion == "random", (speed, result.motion, result.notes)
        assert all(m.damping_ratio >= 0 for m in result.modes)   # no unstable phantom
    errors = np.array([found - z for _u, _f, z, found, _r in rows if found is not None])
    print(f"seed {seed}: found {errors.size}/{len(TURBULENCE_SPEEDS)}, damping errors "
          f"{np.round(errors, 4)}")
    assert errors.size >= 6, errors
    assert np.max(np.abs(errors)) <= 0.025, errors
    assert np.sqrt(np.mean(errors ** 2)) <= 0.01, errors
    zw = summary.prediction("Zimmerman-Weissenburger")
    assert zw.speed is not None, zw
    print(f"seed {seed}: Z-W {zw.speed:.3f} ± {zw.speed_std:.3f} m/s ({zw.confidence}) "
          f"against {flutter_speed:.3f}")
    assert abs(zw.speed - flutter_speed) <= 0.05 * flutter_speed, (zw, flutter_speed)
    # the torsion mode humps (hard flutter): damping extrapolation does not apply
    assert summary.prediction("damping extrapolation").confidence == "not applicable"
    # at 25 m/s the predicted V_F is within the 15 % margin: the alarm must sound
    assert summary.alarm == ["Zimmerman-Weissenburger"], summary.alarm
