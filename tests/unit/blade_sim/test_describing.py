"""Describing-function LCO (Eqs. 17-18) against quadrature and time integration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from blade_sim import BladeSystem, OperatingPoint, load_blade, simulate
from blade_sim.describing import describing_function, freeplay_lco, lco_amplitude
from blade_sim.root import RootSpring

PHI_A = math.radians(1.5)


@pytest.mark.parametrize("amplitude_ratio,mean_ratio", [(1.2, 0.0), (2.0, 0.0), (5.0, 0.0),
                                                        (2.0, 0.4), (3.0, -1.5), (1.5, 0.9)])
def test_describing_function_equals_the_first_harmonic_by_quadrature(amplitude_ratio, mean_ratio):
    """δ = (1/(πA K)) ∫ M_k(φ_m + A sin ψ) sin ψ dψ for the dead band."""
    k, amp, mean = 2.0, amplitude_ratio * PHI_A, mean_ratio * PHI_A
    spring = RootSpring(k, PHI_A)
    kinks = [0.5 * math.pi, 1.5 * math.pi]
    for edge in (PHI_A, -PHI_A):  # where the twist meets a band edge
        u = (edge - mean) / amp
        if abs(u) < 1:
            kinks += [math.asin(u) % (2 * math.pi), (math.pi - math.asin(u)) % (2 * math.pi)]
    numeric = quad(lambda psi: spring.moment(mean + amp * math.sin(psi)) * math.sin(psi),
                   0.0, 2 * math.pi, limit=200, points=sorted(kinks), epsabs=1e-13)[0]
    assert describing_function(amp, PHI_A, mean) == pytest.approx(numeric / (math.pi * amp * k),
                                                                  abs=1e-9)


def test_describing_function_limits_and_inverse():
    assert describing_function(0.99 * PHI_A, PHI_A) == pytest.approx(0.0, abs=1e-12)
    assert describing_function(1e4 * PHI_A, PHI_A) == pytest.approx(1.0, abs=2e-4)
    for delta in (0.05, 0.3, 0.7, 0.95):
        assert describing_function(lco_amplitude(delta, PHI_A), PHI_A) == pytest.approx(delta)


@pytest.fixture(scope="module")
def fig8():
    """θ₀ = 0, φ_a = 1.5°, type 1 (the paper's Fig. 8)."""
    model = load_blade("model_II", {"root.freeplay_half_width": PHI_A})
    return model, freeplay_lco(model, [7.0, 10.5, 12.0], ratios=np.linspace(0.15, 1.0, 18),
                               search_speeds=np.arange(1.0, 40.1, 1.0))


def test_fig8_has_an_unstable_and_a_stable_branch(fig8):
    _model, lco = fig8
    assert 7.0 not in lco.airspeed  # below the turning point (≈ 8.2 m/s) there is no LCO
    at = lco.airspeed == 10.5
    assert at.sum() == 2
    small, large = np.sort(lco.mu[at])
    assert not lco.stable[at][np.argmin(lco.mu[at])] and lco.stable[at][np.argmax(lco.mu[at])]
    assert 1.0 < small < large
    assert set(lco.kind) == {"flutter"}
    # the stable branch grows with airspeed (Fig. 8)
    stable = lco.stable
    assert np.all(np.diff(lco.mu[stable][np.argsort(lco.airspeed[stable])]) > 0)


@pytest.mark.parametrize("speed", [10.5, 12.0])
def test_stable_branch_matches_time_integration(fig8, speed):
    """The describing function's stable μ is within 6 % of the simulated LCO (measured 2-3 %)."""
    model, lco = fig8
    predicted = lco.mu[(lco.airspeed == speed) & lco.stable][0]
    system = BladeSystem(model, OperatingPoint(airspeed=speed))
    result = simulate(system, 5.0, initial_state=system.pluck_state(math.radians(3.5)))
    root = result.channel("root_pitch")[-2000:]
    simulated = 0.5 * np.ptp(root) / PHI_A
    assert simulated == pytest.approx(predicted, rel=0.06)
