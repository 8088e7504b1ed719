"""Issue 15, part 5: a flutter search on tunnel turbulence alone (no plucks), model II.

The rig core (blade_sim.rig.Rig, Dryden turbulence 0.5 %, L_u = 0.2 m) at each airspeed for
120 s; the analyzer's per-point analysis (output-only SSI-cov on the random response) and its
flutter monitor; the critical mode's damping against the eigenvalues of the same model.
Two turbulence seeds, each a different realisation.

What 120 s of random response supports (measured, these seeds and the campaign 07 run): the
critical mode is found at 6 of 7 speeds, its damping error is 0.0005 … 0.016 (RMS ≈ 0.007);
the damping-estimate variance of output-only identification falls as 1 / duration, so a
per-point 0.01 at every speed needs ≈ 240 s.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from blade_analysis.points import FlutterMonitor, PointSettings, TestPoint, analyze_point
from blade_sim.params import load_blade
from blade_sim.rig import Rig, RigConfig
from blade_sim.stability import damping_ratio, flutter_search, frequency_hz
from blade_sim.turbulence import Turbulence

pytestmark = pytest.mark.xdist_group("ros2cli")    # CPU-bound: not beside the timing tests

SPEEDS = (15.0, 17.0, 19.0, 21.0, 23.0, 24.0, 25.0)
DWELL = 120.0


@pytest.fixture(scope="module")
def eigen():
    model = load_blade("model_II")
    result = flutter_search(model, np.arange(14.0, 26.5, 0.5), stall=False,
                            geometric_nonlinearity=False)
    column = result.flutter_mode
    rows = {float(u): result.eigenvalues[k, column] for k, u in enumerate(result.airspeeds)}
    return model, result.flutter_speed, rows


@pytest.mark.parametrize("seed", [int(s) for s in os.environ.get("BLADE_TUNNEL_TURBULENCE_SEEDS", "1,2").split(",")])
def test_turbulence_only_search_tracks_the_critical_damping_and_predicts_flutter(eigen, seed):
    model, flutter_speed, critical = eigen
    settings = PointSettings()
    monitor = FlutterMonitor(settings)
    errors, found = [], 0
    for index, speed in enumerate(SPEEDS):
        rig = Rig(RigConfig(model, airspeed=speed, stall=False, geometric_nonlinearity=False,
                            turbulence=Turbulence(0.005, 0.2, seed)))
        samples = rig.advance(int(DWELL * rig.fs))
        data = {c: samples.values[:, i] for i, c in enumerate(rig.channels)}
        result = analyze_point(TestPoint(index, speed, rig.fs, samples.times, data), settings)
        assert result.motion == "random", (speed, result.motion, result.notes)
        assert result.modes, (speed, result.notes)
        assert all(m.damping_ratio >= 0 for m in result.modes)
        monitor.add(result)
        lam = np.array([critical[speed]])
        f_true, z_true = frequency_hz(lam)[0], damping_ratio(lam)[0]
        near = [m for m in result.modes if abs(m.frequency - f_true) < 0.05 * f_true]
        if near:
            found += 1
            errors.append(min(near, key=lambda m: abs(m.frequency - f_true)).damping_ratio
                          - z_true)
    errors = np.array(errors)
    print(f"seed {seed}: found {found}/{len(SPEEDS)}, damping errors {np.round(errors, 4)}")
    assert found >= 6, (found, errors)
    assert np.max(np.abs(errors)) <= 0.025, errors
    assert np.sqrt(np.mean(errors ** 2)) <= 0.01, errors
    summary = monitor.predictions()
    zw = next(p for p in summary["predictions"] if p["method"] == "Zimmerman-Weissenburger")
    assert zw["speed"] is not None, zw
    print(f"seed {seed}: Z-W {zw['speed']:.3f} ± {zw['speed_std']:.3f} m/s ({zw['confidence']}) "
          f"against {flutter_speed:.3f}")
    assert abs(zw["speed"] - flutter_speed) <= 0.05 * flutter_speed, (zw, flutter_speed)
    damping = next(p for p in summary["predictions"] if p["method"] == "damping extrapolation")
    assert damping["confidence"] == "not applicable"     # the torsion mode humps (hard flutter)
    # at 25 m/s the predicted V_F is within the 15 % margin: the alarm must sound
    assert summary["alarm"] == ["Zimmerman-Weissenburger"], summary["alarm"]
