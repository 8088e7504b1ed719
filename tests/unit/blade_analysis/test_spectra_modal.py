"""Acceptance tests AT-1 to AT-5 and AT-11 of analysis.md §6 (fixed seeds)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal as sps

from blade_analysis import modal, spectra
from analysis_signals import free_decay, random_response


def _near(modes, f):
    return min(modes, key=lambda m: abs(m.frequency - f))


@pytest.mark.parametrize("method", ["mp", "era"])
def test_at1_two_mode_decay_1s_20db(method):
    modes = modal.identify_free_decay(free_decay(1.0, 20.0), 1000.0, method=method,
                                      max_frequency=60.0)
    assert len(modes) == 2
    for f, z, _ in ((15.8, 0.02, 1), (41.0, 0.01, 1)):
        m = _near(modes, f)
        assert abs(m.frequency - f) < 0.02
        assert abs(m.damping_ratio - z) < 0.001
        # stable over ≥ 4 of the orders around the signal rank (4: here r − 2 … r + 4)
        assert m.damping_std < 0.001 and m.orders >= 4


@pytest.mark.parametrize("method", ["mp", "era"])
def test_at2_short_noisy_decay(method):
    modes = modal.identify_free_decay(free_decay(0.5, 10.0), 1000.0, method=method,
                                      max_frequency=60.0)
    m = _near(modes, 15.8)
    assert abs(m.damping_ratio - 0.02) < 0.005
    assert abs(m.frequency - 15.8) < 0.08


def test_single_order_functions_agree_with_the_cached_models():
    y = free_decay(1.0, 30.0)
    a = modal.matrix_pencil(y, 1000.0, 4)
    b = modal.era(y, 1000.0, 4)
    assert [round(p.frequency, 6) for p in a] == [round(p.frequency, 6) for p in
                                                   modal.pencil_model(y, 1000.0)(4)]
    assert abs(a[0].frequency - b[0].frequency) < 0.01


def test_at3_log_decrement_hilbert_and_band_pass_bias():
    clean = free_decay(2.0, 200.0, modes=((15.8, 0.02, 1.0),))
    f, z = modal.log_decrement(clean, 1000.0)
    assert abs(z / 0.02 - 1) < 0.01 and abs(f / 15.8 - 1) < 0.01
    f, z = modal.hilbert_damping(clean, 1000.0)
    assert abs(z / 0.02 - 1) < 0.01
    two = free_decay(2.0, 200.0)
    sos = sps.butter(4, [10.8, 20.8], btype="bandpass", fs=1000.0, output="sos")
    _, z = modal.log_decrement(sps.sosfiltfilt(sos, two), 1000.0)
    assert abs(z - 0.02) < 0.002


def test_at4_ssi_cov_on_random_response():
    modes = modal.identify_output_only(random_response(300.0), 500.0, max_frequency=60.0)
    m1, m2 = _near(modes, 15.8), _near(modes, 41.0)
    assert abs(m1.damping_ratio - 0.02) < 0.003
    assert abs(m1.frequency - 15.8) < 0.05
    assert abs(m2.damping_ratio - 0.01) < 0.0015
    # the two identified shapes are the model's [1, 0.5] and [0.6, −1] (MAC ≈ 1)
    assert modal.mac(m1.shape, np.array([1.0, 0.5])) > 0.95
    assert modal.mac(m2.shape, np.array([0.6, -1.0])) > 0.95


def test_at5_random_decrement_and_half_power():
    y = random_response(600.0)[:, 0]
    signature, triggers = modal.random_decrement(y, 500.0, 0.5)
    assert triggers > 1000
    m = _near(modal.identify_free_decay(signature, 500.0, max_frequency=60.0), 15.8)
    assert abs(m.damping_ratio - 0.02) < 0.003
    long = spectra.SpectrumSettings(lines=int(16 * 500 / 2.56), power_of_two=False)
    hp = spectra.half_power_damping(*spectra.power_spectrum(y, 500.0, long), fmin=10, fmax=22)
    assert hp.damping_ratio is not None and abs(hp.damping_ratio - 0.02) < 0.006
    short = spectra.SpectrumSettings(lines=int(2 * 500 / 2.56), power_of_two=False)
    hp = spectra.half_power_damping(*spectra.power_spectrum(y, 500.0, short), fmin=10, fmax=22)
    assert hp.damping_ratio is None and hp.message.startswith("unresolved")


@pytest.mark.parametrize("window", ["hann", "flattop", "uniform"])
def test_at11_parseval_and_interpolated_peak(window):
    fs, a, f0 = 1000.0, 0.3, 15.83
    rng = np.random.default_rng(4)
    t = np.arange(20000) / fs
    x = a * np.sin(2 * math.pi * f0 * t) + 0.001 * rng.standard_normal(t.size)
    settings = spectra.SpectrumSettings(lines=800, window=window)
    f, p = spectra.power_spectrum(x, fs, settings)
    df = f[1] - f[0]
    assert abs(np.sum(p) * df / (a * a / 2 + 1e-6) - 1) < 0.01
    peak = spectra.dominant_peak(f, p)
    tolerance = 0.1 if window == "hann" else 0.5   # the parabola fits the Hann lobe best
    assert abs(peak.frequency - f0) < tolerance * df


def test_harmonics_flatness_and_settings_errors():
    fs = 1000.0
    t = np.arange(16384) / fs
    x = np.sin(2 * math.pi * 10 * t) + 0.3 * np.sin(2 * math.pi * 5 * t) \
        + 0.1 * np.sin(2 * math.pi * 20 * t)
    f, p = spectra.power_spectrum(x, fs)
    h = spectra.harmonic_content(f, p, 10.0)
    assert abs(h["subharmonic_half"] - 0.09) < 0.01 and abs(h["harmonic_2"] - 0.01) < 0.002
    noise = np.random.default_rng(0).standard_normal(16384)
    assert spectra.spectral_flatness(spectra.power_spectrum(noise, fs)[1]) > 0.5
    assert spectra.spectral_flatness(p) < 0.05
    with pytest.raises(ValueError, match="window"):
        spectra.SpectrumSettings(window="kaiser")
    with pytest.raises(ValueError, match="NaN"):
        spectra.power_spectrum(np.full(64, np.nan), fs)
    f, g = spectra.cross_spectrum(x, np.roll(x, 0), fs)
    fc, c = spectra.coherence(x, x + 0.01 * noise, fs)
    assert np.all(np.abs(np.angle(g[1:50])) < 1e-9)
    assert c[np.argmin(np.abs(fc - 10.0))] > 0.99      # coherent at the tone …
    assert np.median(c[np.abs(fc - 10.0) > 30]) < 0.5  # … not where only the noise is
