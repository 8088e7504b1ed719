"""The claims of docs/validation.md that the other theory tests do not already assert."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import find_peaks, welch

from blade_excitation.waveforms import Sine
from blade_sim import BladeSystem, Excitation, OperatingPoint, load_blade, simulate
from blade_tunnel.sweeps import lco_sweep, onset_and_divergence

DEG = math.pi / 180.0
PAPER_PHI_A = 1.5 * DEG


def _fig14_flap_peaks(half_width: float) -> tuple[list[tuple[float, float]], int]:
    """Flap PSD peaks (Hz, height relative to the largest) for θ_c = 1°, Ω = 4.3 Hz, θ₀ = 5°, U = 9."""
    model = load_blade("model_II", {"root.freeplay_half_width": half_width})
    system = BladeSystem(model, OperatingPoint(airspeed=9.0, setting_angle=5 * DEG),
                         Excitation(pitch=Sine(1.0 * DEG, 4.3, phase=math.pi / 2)))
    result = simulate(system, 12.0)
    x = result.channel("tip_flap")[2000:]
    freq, psd = welch(x - x.mean(), fs=1000.0, nperseg=4096)
    idx, _ = find_peaks(psd, height=0.01 * psd.max())
    return [(float(freq[i]), float(psd[i] / psd.max())) for i in idx], result.freeplay_crossings


def test_fig14_full_width_reading_shows_the_dominant_freeplay_peak():
    """Full-width φ_a: a dominant peak near the freeplay LCO frequency (paper 11.8 Hz theory,
    11.25 Hz test; measured 10.74 Hz) beside the 4.3 Hz excitation."""
    peaks, crossings = _fig14_flap_peaks(0.5 * PAPER_PHI_A)
    dominant = max(peaks, key=lambda p: p[1])
    assert 9.5 < dominant[0] < 12.5
    assert any(abs(f - 4.3) < 0.3 and h > 0.1 for f, h in peaks)
    assert crossings > 300


def test_fig14_half_width_reading_stays_in_contact():
    """Half-width φ_a: the aerodynamic moment holds the root on the band edge; only 4.3 Hz."""
    peaks, crossings = _fig14_flap_peaks(PAPER_PHI_A)
    dominant = max(peaks, key=lambda p: p[1])
    assert abs(dominant[0] - 4.3) < 0.3
    assert not any(8.0 < f < 14.0 and h > 0.05 for f, h in peaks)
    assert crossings < 60  # start-up transient only


def test_full_width_reading_matches_the_paper_pluck_threshold():
    """U = 10.5 m/s, θ₀ = 0: φ_r(0) = 1° stays at the rest point, 2° reaches the LCO (paper)."""
    model = load_blade("model_II", {"root.freeplay_half_width": 0.5 * PAPER_PHI_A})
    small, large = lco_sweep(model, [10.5], initial_root_pitch=[1.0 * DEG, 2.0 * DEG],
                             duration=6.0, settle=4.0, channel="root_pitch")
    assert small.amplitude < 0.3 * DEG and abs(small.mean) > 0.4 * DEG
    assert large.status == "lco" and large.amplitude > 1.0 * DEG and abs(large.mean) < 0.1 * DEG


def test_theta0_5_type1_band_is_within_ten_percent_of_the_paper(model_ii):
    """Paper: LCO onset 22.5 m/s, divergence 23.2 m/s (θ₀ = 5°, type 1); measured 23.25, 23.75."""
    points = lco_sweep(model_ii, np.arange(21.0, 25.01, 0.25), setting_angle=5 * DEG,
                       duration=6.0, settle=4.0)
    onset, divergence = onset_and_divergence(points)
    assert onset == pytest.approx(22.5, rel=0.10)
    assert divergence == pytest.approx(23.2, rel=0.10)
    assert onset < divergence


@pytest.mark.parametrize("geometric, paper_onset, paper_divergence",
                         [(True, 14.0, 16.25), (False, 14.2, 17.3)], ids=["type1", "type0"])
def test_low_re_stall_variant_puts_theta0_10_within_15_percent(geometric, paper_onset,
                                                               paper_divergence):
    """model_II_low_re_stall (α_st 10.21°, stall width 5°, fitted by
    calibrations/model_II_theta10_stall.yaml): the θ₀ = 10° stall LCO band of Fig. 3 within 15 %
    of the paper's theory, with an LCO between onset and divergence; the shipped model_II has
    none there (onset 20.5/25.5 m/s)."""
    variant = load_blade("model_II_low_re_stall")
    points = lco_sweep(variant, np.arange(10.0, 20.01, 0.5), setting_angle=10 * DEG,
                       geometric_nonlinearity=geometric, duration=6.0, settle=4.0)
    onset, divergence = onset_and_divergence(points)
    assert onset == pytest.approx(paper_onset, rel=0.15)
    assert divergence == pytest.approx(paper_divergence, rel=0.15)
    assert any(p.status == "lco" and onset <= p.airspeed < divergence for p in points)
    shipped = lco_sweep(load_blade("model_II"), [paper_onset], setting_angle=10 * DEG,
                        geometric_nonlinearity=geometric, duration=6.0, settle=4.0)
    assert shipped[0].status not in ("lco", "diverged")


def test_aperiodic_freeplay_motion_near_figs_9_to_12_is_type_1_only():
    """docs/maps/chaos_search.md: with the half-width reading, θ₀ = 0, U = 10.8 m/s and
    φ_r(0) = 2.0-2.3° (the neighbourhood of Figs. 9-11), the analyzer classifies type 1 motion
    about the rest position beside the band edge as quasi-periodic (at 2.1 and 2.2° in the map),
    and no type 0 motion as aperiodic (paper: more chaotic motion in type 1, Fig. 12). Four plucks,
    so that one trajectory crossing a basin boundary does not decide the test."""
    model = load_blade("model_II", {"root.freeplay_half_width": PAPER_PHI_A})
    plucks = [a * DEG for a in (2.0, 2.1, 2.2, 2.3)]
    classes = {}
    for geometric in (True, False):
        points = lco_sweep(model, [10.8], initial_root_pitch=plucks, duration=16.0, settle=6.0,
                           channel="root_pitch", geometric_nonlinearity=geometric)
        classes[geometric] = [p.motion_class for p in points]
        if geometric:
            for p in points:
                if p.motion_class == "quasi-periodic":
                    assert 1.2 * DEG < abs(p.mean) < 1.5 * DEG    # beside the band edge
                    assert p.amplitude < 0.3 * DEG
    assert "quasi-periodic" in classes[True]
    assert not set(classes[False]) & {"quasi-periodic", "chaotic", "random"}


def test_fig12_rest_position_is_the_static_solution_beside_the_half_width_band():
    """Eq. 17: φ_p+ is the static solution beside the upper band edge. θ₀ = 0, 9.5 m/s, type 1:
    1.51° with φ_a read as the half-width (paper: 1.6°, within 10 %), 0.75° with the full-width
    reading (outside)."""
    from blade_sim.statics import solve_static

    rest = {}
    for half_width in (PAPER_PHI_A, 0.5 * PAPER_PHI_A):
        system = BladeSystem(load_blade("model_II", {"root.freeplay_half_width": half_width}),
                             OperatingPoint(airspeed=9.5))
        n3 = 3 * system.structure.n
        eq = solve_static(system, initial=system.pluck_state(2 * half_width)[:n3])
        assert eq.root_pitch > half_width              # on the spring, beside the edge
        rest[half_width] = eq.root_pitch
    assert rest[PAPER_PHI_A] == pytest.approx(1.6 * DEG, rel=0.10)
    assert rest[0.5 * PAPER_PHI_A] < 0.9 * 1.6 * DEG


#: The one-sided gap reading (docs/validation.md §4): the 1.5° dead space from the unloaded root,
#: band [0°, 1.5°].
ONE_SIDED_GAP = {"root.freeplay_half_width": 0.5 * PAPER_PHI_A,
                 "root.freeplay_centre": 0.5 * PAPER_PHI_A}


def test_one_sided_gap_reading_keeps_fig12_rest_and_fig14_peak_but_not_fig8_threshold():
    """docs/validation.md §4: band 0-1.5° reproduces Fig. 12's rest position (1.51° against 1.6°)
    and Fig. 14's dominant freeplay peak (10.74 Hz against 11.8 / 11.25 Hz) together, but its
    pluck threshold at 10.5 m/s is 2.2°: φ_r(0) = 2° settles beside the edge (paper: an LCO)."""
    from blade_sim.statics import solve_static

    model = load_blade("model_II", ONE_SIDED_GAP)
    system = BladeSystem(model, OperatingPoint(airspeed=9.5))
    n3 = 3 * system.structure.n
    rest = solve_static(system, initial=system.pluck_state(2.25 * DEG)[:n3]).root_pitch
    assert rest > PAPER_PHI_A and rest == pytest.approx(1.6 * DEG, rel=0.10)

    forced = BladeSystem(model, OperatingPoint(airspeed=9.0, setting_angle=5 * DEG),
                         Excitation(pitch=Sine(1.0 * DEG, 4.3, phase=math.pi / 2)))
    result = simulate(forced, 12.0)
    x = result.channel("tip_flap")[2000:]
    freq, psd = welch(x - x.mean(), fs=1000.0, nperseg=4096)
    assert 9.5 < freq[np.argmax(psd)] < 12.5 and result.freeplay_crossings > 300

    plucks = lco_sweep(model, [10.5], initial_root_pitch=[1.0 * DEG, 2.0 * DEG, 2.5 * DEG],
                       duration=8.0, settle=4.0, channel="root_pitch")
    assert [p.amplitude > 0.5 * DEG for p in plucks] == [False, False, True]
