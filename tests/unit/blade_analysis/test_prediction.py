"""AT-6 of analysis.md §6: flutter prediction on the binary flutter model (V_F = 8.528 m/s)."""

from __future__ import annotations

import numpy as np
import pytest

from blade_analysis import prediction
from analysis_signals import binary_flutter_poles

V_F = 8.528


def _points(fractions, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    speeds = [f * V_F for f in fractions]
    rows = []
    for u in speeds:
        (f1, z1), (f2, z2) = binary_flutter_poles(u)
        z1, z2 = (z * (1 + noise * rng.standard_normal()) for z in (z1, z2))
        rows.append((f1, z1, f2, z2))
    return speeds, rows


def test_zw_from_exact_poles_within_1_percent():
    speeds, rows = _points([0.6, 0.7, 0.8])
    p = prediction.zimmerman_weissenburger(speeds, rows, density=1.2)
    assert p.speed is not None and abs(p.speed / V_F - 1) < 0.01
    assert p.points == 3


def test_zw_with_5_percent_damping_noise_within_3_percent():
    """Over 40 noise draws: 90 % within 3 % of V_F (σ ≈ 1.4 %), no bias beyond 1 %, and the
    Monte Carlo spread reported for a draw covers its error."""
    errors = []
    for seed in range(40):
        speeds, rows = _points([0.6, 0.7, 0.8], noise=0.05, seed=seed)
        p = prediction.zimmerman_weissenburger(speeds, rows, density=1.2)
        errors.append(p.speed / V_F - 1)
    errors = np.array(errors)
    assert np.mean(np.abs(errors) < 0.03) >= 0.9
    assert abs(np.mean(errors)) < 0.01
    speeds, rows = _points([0.6, 0.7, 0.8], noise=0.05, seed=2)
    stds = [(0.01, 0.05 * r[1], 0.01, 0.05 * r[3]) for r in rows]
    p = prediction.zimmerman_weissenburger(speeds, rows, stds, density=1.2)
    assert p.speed_std is not None and abs(p.speed - V_F) < 2 * p.speed_std


def test_damping_extrapolation_does_not_silently_mislead():
    """On coalescence flutter the damping trend is a poor guide: the estimator must say so
    (no crossing, or low confidence), never a confident wrong number."""
    speeds, rows = _points([0.4, 0.5, 0.6, 0.7])
    for k in (1, 3):
        zeta = [r[k] for r in rows]
        p = prediction.damping_extrapolation(speeds, zeta, [1e-3] * 4, density=1.2)
        if p.speed is not None and abs(p.speed / V_F - 1) > 0.05:
            assert p.confidence == "low", p


def test_refuses_fewer_than_three_points_and_raises_the_alarm():
    speeds, rows = _points([0.6, 0.7])
    for p in (prediction.zimmerman_weissenburger(speeds, rows),
              prediction.damping_extrapolation(speeds, [r[3] for r in rows]),
              prediction.envelope_prediction(speeds, [1.0, 0.5])):
        assert p.speed is None and p.confidence == "none" and "at least 3" in p.message
    speeds, rows = _points([0.6, 0.7, 0.8])
    p = prediction.zimmerman_weissenburger(speeds, rows, density=1.2)
    assert prediction.flutter_alarm([p], current_speed=0.8 * V_F, margin=0.3) == [p.method]
    assert prediction.flutter_alarm([p], current_speed=0.8 * V_F, margin=0.15) == []


def test_envelope_prediction_on_a_linear_margin_trend():
    speeds = [10.0, 12.0, 14.0, 16.0]
    margin = [3.0 - 0.15 * u + 0.01 * e for u, e in zip(speeds, (1, -1, 1, -1))]
    p = prediction.envelope_prediction(speeds, margin)
    assert p.speed == pytest.approx(20.0, rel=0.02) and p.speed_std is not None


def test_envelope_margin_falls_with_damping():
    fs = 1000.0
    t = np.arange(2000) / fs
    values = [prediction.envelope_margin(np.exp(-z * 2 * np.pi * 15 * t) *
                                         np.cos(2 * np.pi * 15 * t), fs)
              for z in (0.05, 0.02, 0.005, 0.0)]
    assert values[0] > values[1] > values[2] > values[3]
    assert abs(values[3]) < 0.1


def test_damping_extrapolation_is_not_applicable_to_a_hump_mode():
    """Issue 15: on a hump mode (the damping rises, then falls towards flutter) a damping trend
    from three plucks predicted +41 % with confidence "high"; it now declines."""
    from blade_analysis.prediction import damping_extrapolation

    p = damping_extrapolation([14.0, 18.0, 21.0], [0.040, 0.060, 0.045], [0.001, 0.001, 0.001])
    assert p.speed is None and p.confidence == "not applicable" and "hump" in p.message
    # a rise within the noise is no hump
    p = damping_extrapolation([14.0, 18.0, 21.0], [0.040, 0.0405, 0.02], [0.001, 0.001, 0.001])
    assert p.speed is not None


@pytest.mark.parametrize("tested, reach_ok", [((10.0, 12.0, 14.0), False),
                                               ((20.0, 21.0, 22.0), True)])
def test_high_confidence_only_close_to_the_tested_airspeeds(tested, reach_ok):
    """A linear ζ(q) crossing at 23 m/s, noise-free: from 10-14 m/s (64 % beyond) the spread is
    small but the confidence is low; from 20-22 m/s (5 % beyond) it is high."""
    from blade_analysis.prediction import damping_extrapolation

    q = lambda u: 0.5 * 1.225 * u * u   # noqa: E731
    zeta = [0.05 * (1 - q(u) / q(23.0)) for u in tested]
    p = damping_extrapolation(tested, zeta, [1e-5] * 3)
    assert p.speed == pytest.approx(23.0, rel=1e-6)
    assert (p.confidence == "high") == reach_ok, p
    if not reach_ok:
        assert p.confidence == "low"
