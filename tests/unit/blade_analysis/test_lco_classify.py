"""AT-7 to AT-9 of analysis.md §6: LCO metrics and motion classification (fixed seeds)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from blade_analysis import classify, lco

FS, F0, A = 1000.0, 15.8, 5e-3


def _lco(envelope_rate=0.0, seconds=10.0, seed=3):
    t = np.arange(int(seconds * FS)) / FS
    env = np.exp(envelope_rate * t)
    x = env * (A * np.sin(2 * math.pi * F0 * t) + 0.1 * A * np.sin(6 * math.pi * F0 * t))
    return x + 0.002 * A * np.random.default_rng(seed).standard_normal(t.size), t


def test_at7_lco_bounds_frequency_and_state():
    x, t = _lco()
    clean = A * np.sin(2 * math.pi * F0 * t) + 0.1 * A * np.sin(6 * math.pi * F0 * t)
    m = lco.lco_metrics({"tip_flap": x, "tip_twist": -2 * x}, FS, reference="tip_flap")
    b = m.bounds["tip_flap"]
    assert abs(b.upper / clean.max() - 1) < 0.01 and abs(b.lower / clean.min() - 1) < 0.01
    assert abs(m.frequency / F0 - 1) < 5e-4
    assert m.state == "steady" and b.amplitude_cv < 0.02
    assert abs(abs(m.phase_deg["tip_twist"]) - 180) < 1.0
    c = classify.classify_motion(x, FS, dominant_frequency=m.frequency)
    assert c.label == "periodic" and c.period == 1


@pytest.mark.parametrize("rate, state", [(0.5, "growing"), (-0.5, "decaying")])
def test_at7_growing_and_decaying(rate, state):
    x, _ = _lco(rate)
    g = lco.envelope_growth(x, FS)
    assert g.state == state
    assert abs(g.rate / rate - 1) < 0.05


def test_at8_period_doubling():
    w = 2 * math.pi * 10.0
    t = np.arange(20000) / FS
    x = np.sin(w * t) + 0.3 * np.sin(w * t / 2)
    strobe = classify.stroboscopic(x, FS, 2 * math.pi / w, phase=0.25)
    assert classify.period_count(strobe, 0.01) == 2
    c = classify.classify_motion(x, FS, forcing_period=2 * math.pi / w)
    assert c.label == "periodic" and c.period == 2
    from blade_analysis import spectra
    h = spectra.harmonic_content(*spectra.power_spectrum(x, FS), 10.0)
    assert h["subharmonic_half"] > 0.05


def _logistic(r, n=2000):
    x = np.empty(n + 500)
    x[0] = 0.3
    for i in range(1, x.size):
        x[i] = r * x[i - 1] * (1 - x[i - 1])
    return x[500:]


def _duffing_ueda(b, periods=800):
    T = 2 * math.pi
    sol = solve_ivp(lambda t, y: [y[1], -0.05 * y[1] - y[0] ** 3 + b * math.cos(t)],
                    (0, T * (periods + 100)), [1.0, 0.0], t_eval=T * np.arange(100, periods + 100),
                    rtol=1e-8, atol=1e-8, method="DOP853")
    return sol.y[0]


@pytest.mark.parametrize("name, series, chaotic", [
    ("logistic 3.97", lambda: _logistic(3.97), True),
    ("logistic 3.55", lambda: _logistic(3.55), False),
    ("Duffing-Ueda B=7.5", lambda: _duffing_ueda(7.5), True),
    ("Duffing-Ueda B=1", lambda: _duffing_ueda(1.0), False),
    ("quasi-periodic", lambda: np.sin(np.arange(2000.0)) + 0.5 * np.sin(math.sqrt(2) * np.arange(2000.0)), False),
])
def test_at9_zero_one_test(name, series, chaotic):
    k = classify.zero_one_test(series())
    assert (k > 0.9) if chaotic else (k < 0.1), (name, k)


def test_at9_noise_is_random_not_chaos_and_chaos_is_deterministic():
    noise = np.random.default_rng(0).standard_normal(2000)
    assert classify.zero_one_test(noise) > 0.9          # the 0-1 test alone is fooled …
    det, *_ = classify.determinism(noise)
    assert not det                                     # … the surrogate check is not
    assert classify.determinism(_logistic(3.97))[0]
    assert classify.determinism(_duffing_ueda(7.5))[0]


def test_classify_motion_of_continuous_signals():
    rng = np.random.default_rng(5)
    t = np.arange(60000) / FS
    qp = np.sin(2 * math.pi * 10 * t) + 0.5 * np.sin(2 * math.pi * 10 * math.sqrt(2) * t)
    assert classify.classify_motion(qp, FS, dominant_frequency=10.0).label == "quasi-periodic"
    assert classify.classify_motion(rng.standard_normal(20000), FS).label == "random"
    short = qp[:400]          # four cycles: too few section points to judge
    c = classify.classify_motion(short, FS, dominant_frequency=10.0)
    assert c.label == "indeterminate" and "too few section points" in c.reasons[-1]
