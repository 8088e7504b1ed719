"""AT-10 of analysis.md §6: stepped-sine response, linear SDOF and a hardening Duffing."""

from __future__ import annotations

import math

import numpy as np
from scipy import signal as sps
from scipy.integrate import solve_ivp

from blade_analysis import forced

FS, FN, ZETA = 1000.0, 15.8, 0.02


def _sdof_point(f):
    wn = 2 * math.pi * FN
    system = sps.lti([wn ** 2], [1, 2 * ZETA * wn, wn ** 2])
    t = np.arange(int(6.0 * FS)) / FS
    u = 0.01 * np.sin(2 * math.pi * f * t)
    _, y, _ = sps.lsim(system, u, t)
    keep = t >= 4.0                   # 8 time constants: the transient is e^-8 ≈ 3e-4
    return forced.first_harmonic_response(y[keep], u[keep], FS, f)


def test_at10_linear_sdof_peak_q_and_phase():
    freqs = np.concatenate([[1.0], np.arange(15.60, 15.90, 0.005)])
    points = [_sdof_point(f) for f in freqs]
    gain = np.array([p.gain for p in points])
    static = gain[0] / abs(1 / (1 - (1.0 / FN) ** 2))
    k = int(np.argmax(gain[1:])) + 1
    f_peak = FN * math.sqrt(1 - 2 * ZETA ** 2)
    assert abs(freqs[k] - f_peak) <= 0.006
    q_theory = 1 / (2 * ZETA * math.sqrt(1 - ZETA ** 2))
    assert abs(gain[k] / static / q_theory - 1) < 0.02
    at_fn = points[int(np.argmin(np.abs(freqs - FN)))]
    assert abs(at_fn.phase_deg + 90) < 1.0
    assert points[0].subharmonic_ratio < 1e-3 and points[0].harmonic_ratios[2.0] < 1e-3


def _duffing_sweep(freqs, x0):
    """x'' + 2ζω x' + ω² x + k x³ = F cos Ωt, state carried from step to step."""
    w, z, k3, F = 2 * math.pi * 2.0, 0.05, 4000.0, 5.0
    state = np.array(x0, float)
    points = []
    for f in freqs:
        W = 2 * math.pi * f
        T = 30 / f
        sol = solve_ivp(lambda t, y: [y[1], F * math.cos(W * t) - 2 * z * w * y[1] - w * w * y[0]
                                      - k3 * y[0] ** 3], (0, T), state, rtol=1e-8, atol=1e-10,
                        t_eval=np.arange(int(T * 200)) / 200.0, method="DOP853")
        state = sol.y[:, -1]
        t = sol.t
        keep = t >= 15 / f
        points.append(forced.first_harmonic_response(sol.y[0][keep], np.cos(W * t[keep]), 200.0, f))
    return points


def test_at10_duffing_up_down_sweep_hysteresis():
    freqs = np.arange(1.6, 3.61, 0.1)
    up = _duffing_sweep(freqs, [0.0, 0.0])
    down = _duffing_sweep(freqs[::-1], [0.0, 0.0])
    h = forced.sweep_hysteresis(up, down)
    assert h.hysteresis and h.jump_up is not None and h.jump_down is not None
    assert h.jump_up > h.jump_down + 0.15    # hardening: the up sweep jumps down later
    linear = [_sdof_point(f) for f in (14.0, 15.0, 16.0)]
    assert not forced.sweep_hysteresis(linear, linear[::-1]).hysteresis


def test_refine_frequency_finds_a_sine_far_below_a_line():
    t = np.arange(8000) / FS
    x = 0.01 * np.sin(2 * math.pi * 4.3 * t + 0.3) + 1e-4 * np.random.default_rng(0).standard_normal(t.size)
    assert abs(forced.refine_frequency(x, FS, 4.46) - 4.3) < 1e-3
