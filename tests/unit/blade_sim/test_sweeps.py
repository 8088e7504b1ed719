"""Nonlinear sweeps and forced response."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_sim import load_blade
from blade_sim.stability import flutter_search
from blade_tunnel.sweeps import classify_motion, forced_response, lco_sweep, onset_and_divergence


def test_motion_classification_on_synthetic_signals():
    """The sweep statuses: static / growing by the sweep's own rules, the bounded motion by the
    analyzer's classifier (one vocabulary)."""
    fs = 1000.0
    t = np.arange(0, 2, 1 / fs)
    assert classify_motion(1e-6 * np.sin(2 * np.pi * 10 * t), fs)[0] == "static"
    status, freq, scatter, description = classify_motion(0.1 * np.sin(2 * np.pi * 12.3 * t), fs)
    assert status == "lco" and description == "period-1"
    assert freq == pytest.approx(12.3, abs=0.05) and scatter < 1e-3
    # a two-tone AM signal (12.3 Hz carrier, 1.7 Hz modulation: incommensurate lines) is
    # quasi-periodic, not chaotic, given enough cycles (8 s); on 2 s it cannot be told
    long = np.arange(0, 8, 1 / fs)
    am = 0.1 * np.sin(2 * np.pi * 12.3 * long) * (1 + 0.3 * np.sin(2 * np.pi * 1.7 * long + 1))
    assert classify_motion(am, fs)[0] == "quasi-periodic"
    assert classify_motion(am[:2000], fs)[0] in ("quasi-periodic", "indeterminate")
    period2 = 0.1 * np.sin(2 * np.pi * 12 * long) + 0.04 * np.sin(2 * np.pi * 6 * long + 0.3)
    assert classify_motion(period2, fs)[:4:3] == ("lco", "period-2")
    assert classify_motion(0.01 * np.exp(2 * t) * np.sin(2 * np.pi * 12 * t), fs)[0] == "growing"
    # residual ringing below 10 % of the disturbance counts as static
    assert classify_motion(0.0003 * np.sin(2 * np.pi * 23.5 * t), fs, disturbance=0.0175)[0] == "static"


def test_attached_flow_sweep_brackets_the_eigenvalue_flutter_speed(model_ii):
    """Type 0, stall off, θ₀ = 0: the sweep goes unstable exactly past the linear U_cr."""
    speed = flutter_search(model_ii, np.arange(20.0, 30.1, 1.0)).flutter_speed
    points = lco_sweep(model_ii, [speed - 0.5, speed + 0.5], stall=False,
                       geometric_nonlinearity=False, duration=3.0, settle=2.0)
    assert points[0].status == "static"
    assert points[1].status in ("growing", "diverged")


def test_sweep_runs_in_parallel_with_identical_results(model_ii):
    speeds = [18.0, 24.5]
    kwargs = {"setting_angle": math.radians(5), "duration": 2.0, "settle": 1.0}
    serial = lco_sweep(model_ii, speeds, processes=1, backend="numba", **kwargs)
    parallel = lco_sweep(model_ii, speeds, processes=2, backend="numba", **kwargs)
    assert serial == parallel
    ensemble = lco_sweep(model_ii, speeds, **kwargs)   # one vectorised ensemble (default)
    for a, b in zip(serial, ensemble):
        assert a.status == b.status
        for name in ("upper", "lower", "mean", "amplitude", "frequency"):
            assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-9, abs=1e-12)


def test_initial_disturbance_decides_the_freeplay_outcome():
    """θ₀ = 0, φ_a = 1.5°, U = 10.5 m/s (Fig. 8's two outcomes).

    φ_r(0) = 1° stays at the rest point by the band edge (a 0.18° oscillation about 1.39°, cf.
    the paper's motion about φ_p+ = 1.6°); 3.5° reaches the large LCO spanning both edges
    (μ ≈ 2.0), beyond the unstable describing-function branch at φ_L ≈ 2.1°.
    """
    model = load_blade("model_II", {"root.freeplay_half_width": math.radians(1.5)})
    small, large = lco_sweep(model, [10.5], initial_root_pitch=[math.radians(1.0), math.radians(3.5)],
                             duration=5.0, settle=3.0, channel="root_pitch")
    assert small.amplitude < math.radians(0.5)
    assert math.radians(1.0) < abs(small.mean) < math.radians(1.8)
    assert large.status == "lco" and large.amplitude > math.radians(2.5)
    assert abs(large.mean) < math.radians(0.1)
    assert onset_and_divergence([large]) == (10.5, None)


def test_linearized_and_time_domain_forced_response_agree_off_resonance(model_ii):
    """θ_c = 1°, θ₀ = 5°, U = 15.6 m/s (Fig. 4), type 0: within 1 % away from resonances."""
    freqs = [3.0, 6.0, 14.0, 28.0]
    lin = forced_response(model_ii, freqs, geometric_nonlinearity=False)
    tim = forced_response(model_ii, freqs, geometric_nonlinearity=False, method="time",
                          duration=3.0, settle=2.0)
    for channel in ("tip_flap", "tip_twist"):
        np.testing.assert_allclose(tim.amplitude[channel], lin.amplitude[channel], rtol=0.01)


def test_forced_twist_resonance_exceeds_the_safety_limit(model_ii):
    """Near the first twist frequency the response passes the limits, as in the paper's test."""
    result = forced_response(model_ii, [18.0, 8.0], method="time", duration=3.0, settle=2.0)
    assert list(result.exceeded) == [True, False]
    assert math.isnan(result.amplitude["tip_twist"][0])
    lin = forced_response(model_ii, np.arange(14.0, 22.0, 0.25))
    assert 17.0 < lin.frequency[np.argmax(lin.amplitude["tip_twist"])] < 19.5
