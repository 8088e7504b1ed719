"""The per-point analysis on data from the model core (issue: signal analysis, 'what it must show').

* model II plucks at U = 15, 18, 21, 24 m/s: the flutter-critical mode is identified within 2 % in
  frequency and 0.005 in damping of the core's eigenvalues, and the Zimmerman–Weissenburger
  prediction from the four points lands within 5 % of the eigen flutter speed;
* a freeplay pluck (φ_a = 1.5° read as the full gap, U = 10.5 m/s): φ_r(0) = 2° is an LCO whose
  bounds match the time history within 2 %, φ_r(0) = 1° decays.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_analysis.points import (FlutterMonitor, PointSegmenter, PointSettings, TestPoint,
                                   analyze_point)
from blade_analysis.stream import analyze_stream
from blade_sim.integrate import simulate
from blade_sim.params import load_blade
from blade_sim.stability import flutter_search
from blade_sim.system import BladeSystem, OperatingPoint

CHANNELS = ("tip_twist", "tip_flap", "tip_lag", "root_pitch")
SPEEDS = (15.0, 18.0, 21.0, 24.0)
NOISE = {"tip_twist": 1e-5, "tip_flap": 1e-5, "tip_lag": 1e-5, "root_pitch": 1e-5}


def _pluck(model, speed, pitch_deg, duration, seed, index=0):
    system = BladeSystem(model, OperatingPoint(airspeed=speed))
    run = simulate(system, duration, initial_state=system.pluck_state(math.radians(pitch_deg)))
    rng = np.random.default_rng(seed)
    data = {c: run.channel(c) + NOISE[c] * rng.standard_normal(run.time.size) for c in CHANNELS}
    data["airspeed"] = np.full(run.time.size, speed)
    return TestPoint(index, speed, 1000.0, run.time, data), run


@pytest.fixture(scope="module")
def model_ii_points():
    model = load_blade("model_II")
    eig = flutter_search(model, [12.0, *SPEEDS, 25.0, 26.0])
    monitor = FlutterMonitor()
    for k, u in enumerate(SPEEDS):
        point, _ = _pluck(model, u, 1.0, 3.0, seed=k, index=k)
        monitor.add(analyze_point(point))
    return eig, monitor


def test_identified_critical_mode_matches_the_eigenvalues(model_ii_points):
    eig, monitor = model_ii_points
    col = eig.flutter_mode
    for k, result in enumerate(monitor.results):
        assert result.motion == "decaying"
        f_ref = eig.frequency[k + 1, col]
        z_ref = eig.damping[k + 1, col]
        mode = min(result.modes, key=lambda m: abs(m.frequency - f_ref))
        assert abs(mode.frequency / f_ref - 1) < 0.02, (result.airspeed, mode, f_ref)
        assert abs(mode.damping_ratio - z_ref) < 0.005, (result.airspeed, mode, z_ref)


def test_zimmerman_weissenburger_predicts_the_eigen_flutter_speed(model_ii_points):
    eig, monitor = model_ii_points
    out = monitor.predictions()
    zw = next(p for p in out["predictions"] if p["method"] == "Zimmerman-Weissenburger")
    assert zw["speed"] is not None
    assert abs(zw["speed"] / eig.flutter_speed - 1) < 0.05, (zw, eig.flutter_speed)
    assert zw["points"] == 4
    tracks = monitor.tracks()
    crit = next(t for t in tracks if t.index == out["critical_track"])
    assert len(crit.speeds) == 4               # tracked over all four points
    # hump-mode flutter: the damping trend is no guide, and the estimator says so
    damping = next(p for p in out["predictions"] if p["method"] == "damping extrapolation")
    assert damping["speed"] is None or damping["confidence"] == "low"
    assert "Zimmerman-Weissenburger" in out["alarm"]     # 25.7 < 24 × 1.15


def test_monitor_refuses_to_predict_from_two_points(model_ii_points):
    _, full = model_ii_points
    monitor = FlutterMonitor()
    for r in full.results[:2]:
        monitor.add(r)
    assert all(p["speed"] is None for p in monitor.predictions()["predictions"])


@pytest.fixture(scope="module")
def freeplay_model():
    return load_blade("model_II", {"root.freeplay_half_width": math.radians(0.75)})


def test_freeplay_lco_bounds_and_the_decaying_pluck(freeplay_model):
    settings = PointSettings(reference="root_pitch")
    point, run = _pluck(freeplay_model, 10.5, 2.0, 15.0, seed=7)
    result = analyze_point(point, settings)
    assert result.motion.startswith("lco"), result.notes
    tail = run.channel("root_pitch")[-10000:]
    bounds = result.lco.bounds["root_pitch"]
    assert abs(bounds.upper / tail.max() - 1) < 0.02
    assert abs(bounds.lower / tail.min() - 1) < 0.02
    assert result.classification.label == "periodic"
    small, _ = _pluck(freeplay_model, 10.5, 1.0, 15.0, seed=8)
    assert analyze_point(small, settings).motion == "decaying"


def test_segmenter_cuts_plateaus_and_offline_stream_matches_per_point(model_ii_points):
    model = load_blade("model_II")
    a, _ = _pluck(model, 15.0, 1.0, 2.0, seed=0)
    b, _ = _pluck(model, 18.0, 1.0, 2.0, seed=1)
    ramp = np.linspace(15.0, 18.0, 300)[1:-1]
    times = np.arange(a.times.size + ramp.size + b.times.size) / 1000.0
    data = {c: np.concatenate([a.data[c], np.zeros(ramp.size), b.data[c]])
            for c in (*CHANNELS, "airspeed")}
    data["airspeed"][a.times.size:a.times.size + ramp.size] = ramp
    monitor = analyze_stream(times, data, 1000.0)
    assert [r.airspeed for r in monitor.results] == [15.0, 18.0]
    direct = analyze_point(TestPoint(1, 18.0, 1000.0, b.times, b.data))
    streamed = monitor.results[1]
    assert [m.frequency for m in streamed.modes] == [m.frequency for m in direct.modes]
    seg = PointSegmenter(CHANNELS, 1000.0, PointSettings(min_dwell=5.0))
    assert all(seg.add(float(t), {"airspeed": 15.0}) == [] for t in times[:3000])
    assert seg.close() == []                            # 3 s < min_dwell


def _stream(n=6000, speed=15.0):
    rng = np.random.default_rng(1)
    times = (np.arange(n) + 1) / 1000.0
    data = {c: rng.standard_normal(n) for c in CHANNELS}
    data["airspeed"] = np.full(n, speed)
    return times, data


def _feed(seg, times, data, late_marks=(), lag=0):
    """Feed samples; each late mark (time, index) is delivered ``lag`` samples after its time."""
    out = []
    pending = sorted(late_marks)
    for k, t in enumerate(times):
        while pending and times[max(0, k - lag)] >= pending[0][0]:
            out += seg.mark(*pending.pop(0))
        out += seg.add(float(t), {c: float(v[k]) for c, v in data.items()})
    return out + seg.close()


def test_programme_marks_split_same_speed_points_identically_early_or_late():
    times, data = _stream()
    marks = [(1.0005, 0), (3.2, 1), (4.5, 2)]
    early = PointSegmenter(CHANNELS, 1000.0, PointSettings(min_dwell=1.0))
    for m in marks:
        early.mark(*m)
    a = _feed(early, times, data)
    b = _feed(PointSegmenter(CHANNELS, 1000.0, PointSettings(min_dwell=1.0)), times, data,
              late_marks=marks, lag=137)
    # before the first mark: 0.999 s < min_dwell, no point; 4.5 → 6.0 is the last
    assert [(p.programme_point, p.times[0], p.times[-1]) for p in a] == \
        [(0, 1.001, 3.199), (1, 3.2, 4.499), (2, 4.5, 6.0)]
    assert [(p.programme_point, p.times[0], p.times[-1]) for p in b] == \
        [(p.programme_point, p.times[0], p.times[-1]) for p in a]
    for p, q in zip(a, b):
        assert all(np.array_equal(p.data[c], q.data[c], equal_nan=True) for c in p.data)


def test_a_marked_point_is_analysed_over_its_last_plateau():
    times, data = _stream()
    data["airspeed"][:400] = np.linspace(10.0, 15.0, 400)      # ramp at the start
    data["airspeed"][5000:] = np.linspace(14.9, 0.0, 1000)      # safety ramp-down at the end
    seg = PointSegmenter(CHANNELS, 1000.0, PointSettings(min_dwell=1.0))
    seg.mark(0.0005, 4)
    (point,) = _feed(seg, times, data)
    assert point.programme_point == 4 and point.airspeed == 15.0
    assert point.times[0] == pytest.approx(0.400) and point.times[-1] == pytest.approx(5.0)


def test_a_long_plateau_keeps_only_the_latest_max_point_duration():
    """A plateau longer than max_point_duration: the point is its latest part, exactly, and the
    buffer stays bounded (it is compacted and reused, not grown, while the samples stream)."""
    times, data = _stream(n=20000)
    settings = PointSettings(min_dwell=1.0, max_point_duration=3.0)
    seg = PointSegmenter(CHANNELS, 1000.0, settings)
    sizes = set()
    for k, t in enumerate(times):
        seg.add(float(t), {c: float(v[k]) for c, v in data.items()})
        sizes.add(seg._buffer._t.size)
    (point,) = seg.close()
    assert point.times.size == 3000
    np.testing.assert_array_equal(point.times, times[-3000:])
    for c in CHANNELS:
        np.testing.assert_array_equal(point.data[c], data[c][-3000:])
    assert max(sizes) <= 3000 + 3000 // 8 + 1


def test_settings_are_validated():
    with pytest.raises(ValueError, match="reference"):
        PointSettings(reference="strain")
    with pytest.raises(ValueError, match="min_dwell"):
        PointSettings(min_dwell=-1.0)


def test_a_record_with_missing_samples_is_reported_incomplete_not_identified(model_ii_points):
    """Samples lost on the way (a subscriber that fell behind) leave holes in the grid: the
    point says how many and is not identified as if it were whole; the monitor skips it."""
    from blade_analysis.wire import point_keys

    model = load_blade("model_II")
    point, _ = _pluck(model, 15.0, 1.0, 3.0, seed=3)
    keep = np.ones(point.times.size, dtype=bool)
    keep[1200:1236] = False                          # 36 samples lost in a burst
    keep[2500] = False
    holed = TestPoint(0, 15.0, 1000.0, point.times[keep],
                      {c: v[keep] for c, v in point.data.items()})
    assert point.missing_samples == 0 and holed.missing_samples == 37
    result = analyze_point(holed)
    assert result.motion == "incomplete" and result.modes == [] and result.missing_samples == 37
    assert "37 samples missing" in result.notes[0]
    assert point_keys(result)["missing_samples"] == "37"
    assert "missing_samples" not in point_keys(analyze_point(point))
    _, full = model_ii_points
    monitor = FlutterMonitor()
    for r in (*full.results[:3], result):
        monitor.add(r)
    zw = next(p for p in monitor.predictions()["predictions"]
              if p["method"] == "Zimmerman-Weissenburger")
    assert zw["points"] == 3                         # the holed point is not one of them


def test_the_segmenter_counts_the_samples_a_marked_point_missed_even_before_its_first():
    """A point marked at t = 1.0 s whose first 500 samples and 20 in the middle never came
    (an analyzer that fell behind): 520 missing, early or late mark alike; a whole one has 0."""
    times, data = _stream(n=4000)
    keep = np.ones(times.size, dtype=bool)
    keep[999:1499] = False                  # 1.000 … 1.499 s: the start of point 1
    keep[2500:2520] = False
    marks = [(0.0, 0), (1.0, 1), (3.0005, 2)]
    holed = {c: v[keep] for c, v in data.items()}
    for lag in (0, 300):
        seg = PointSegmenter(CHANNELS, 1000.0, PointSettings(min_dwell=0.5))
        if not lag:
            for m in marks:
                seg.mark(*m)
        points = _feed(seg, times[keep], holed, late_marks=marks if lag else (), lag=lag)
        assert [(p.programme_point, p.missing_samples) for p in points] == \
            [(0, 0), (1, 520), (2, 0)], lag
    whole = _feed(PointSegmenter(CHANNELS, 1000.0, PointSettings(min_dwell=0.5)), times, data,
                  late_marks=marks, lag=100)
    assert [p.missing_samples for p in whole] == [0, 0, 0]
