"""Model updating (issue 19, part 1): a calibration recovers a parameter whose truth is known,
with an interval that holds it, and predicts a held-out target; bad files are refused."""

from __future__ import annotations

import pytest

from blade_tunnel.calibrate import (CalibrationError, calibrate, calibration_from_dict, evaluate,
                                 write_report)

pytestmark = pytest.mark.xdist_group("ros2cli")   # CPU-bound: not beside the timing tests

SPEEDS = {"start": 15.0, "stop": 40.0, "step": 1.0}


def _spec(**change):
    data = {"blade": "model_II",
            "parameters": {"root.pitch_stiffness": {"bounds": [1.5, 3.5]}},
            "targets": [{"quantity": "flutter_speed", "value": 0.0, "sigma": 0.05}],
            "speeds": SPEEDS, "starts": 2, **change}
    return calibration_from_dict(data)


def test_a_known_stiffness_is_recovered_and_a_held_out_target_predicted(tmp_path):
    """The 'measurement' is the model itself with K_φ = 2.6 N m/rad: the fit must find 2.6
    within its 90 % interval from the flutter speed alone, and then predict the flutter
    frequency and the wind-off torsion frequency it was not given."""
    truth = _spec()
    held = [{"quantity": "flutter_frequency", "value": 0.0, "sigma": 0.05},
            {"quantity": "mode_frequency", "mode": "torsion 1", "airspeed": 0.0,
             "value": 0.0, "sigma": 0.05}]
    true_speed = float(evaluate(truth, [2.6], truth.targets)[0])
    true_held = evaluate(truth, [2.6], calibration_from_dict(
        {"blade": "model_II", "parameters": {"root.pitch_stiffness": {"bounds": [1.5, 3.5]}},
         "targets": held, "speeds": SPEEDS}).targets)
    spec = _spec(targets=[{"quantity": "flutter_speed", "value": true_speed, "sigma": 0.05,
                           "source": "the model at 2.6"}],
                 held_out=[{**h, "value": float(v)} for h, v in zip(held, true_held)])
    result = calibrate(spec)
    fitted = result.as_dict()["parameters"][0]
    lo, hi = fitted["interval_90"]
    assert result.identifiable
    assert fitted["value"] == pytest.approx(2.6, rel=2e-3) and lo <= 2.6 <= hi
    assert abs(result.fitted[0]["normalised"]) < 0.1
    for row in result.held_out:
        assert abs(row["residual"]) < 0.01 * abs(row["value"]), row
    report = write_report(result, tmp_path)
    assert "Held-out targets" in report.read_text()
    assert (tmp_path / "residuals.png").stat().st_size > 1000


@pytest.mark.parametrize("change,message", [
    ({"parameters": {"blade.no_such_field": {"bounds": [0, 1]}}}, "not a numeric field"),
    ({"parameters": {"root.pitch_stiffness": {"bounds": [3.0, 1.0]}}}, "lower < upper"),
    ({"parameters": {"root.pitch_stiffness": {"bounds": [5.0, 6.0]}}}, "outside the bounds"),
    ({"targets": [{"quantity": "lco_onset", "value": 1, "sigma": 1}]}, "quantity"),
    ({"targets": [{"quantity": "flutter_speed", "value": 1, "sigma": 0}]}, "sigma"),
    ({"targets": [{"quantity": "mode_frequency", "value": 1, "sigma": 1}]}, "mode label"),
    ({"targets": []}, "at least one"),
    ({"targets": [{"quantity": "stall_lco_onset", "value": 14, "sigma": 1}]}, "needs speeds"),
    ({"targets": [{"quantity": "divergence_speed", "value": 14, "sigma": 1,
                   "speeds": {"start": 20, "stop": 10, "step": 1}}]}, "start < stop"),
    ({"parameters": {"polar.no_such": {"bounds": [0, 1]}}}, "not a numeric field"),
])
def test_bad_calibration_files_are_refused(change, message):
    with pytest.raises(CalibrationError, match=message):
        _spec(**change)


def test_sweep_targets_refine_the_grid_and_the_polar_parameters_regenerate_the_polar():
    """stall_lco_onset / divergence_speed at θ₀ = 10°, type 1, on a 1 m/s grid: each lies
    within the grid step above the sweep's own first event and is refined to 1/32 of it; the
    polar parameters move them (the shipped α_st = 13° has no event below 18 m/s)."""
    from blade_tunnel.sweeps import lco_sweep, onset_and_divergence

    grid = {"start": 10.0, "stop": 18.0, "step": 1.0}
    targets = [{"quantity": q, "value": 14.0, "sigma": 0.5, "setting_angle_deg": 10.0,
                "speeds": grid} for q in ("stall_lco_onset", "divergence_speed")]
    spec = calibration_from_dict({"blade": "model_II", "targets": targets, "parameters": {
        "polar.stall_angle_deg": {"bounds": [9.0, 13.0]},
        "polar.stall_width_deg": {"bounds": [1.0, 5.0]}}})
    assert [p.initial for p in spec.parameters] == [13.0, 2.0]
    onset, divergence = evaluate(spec, [10.0, 4.0], spec.targets)
    assert onset < divergence
    for value in (onset, divergence):
        assert (value * 32) % 1.0 == pytest.approx(0.0, abs=1e-9)     # on the 1/32 m/s grid
    from blade_tunnel.calibrate import _fields
    from blade_sim.params import load_blade

    model = load_blade("model_II", _fields(spec, [10.0, 4.0]))
    points = lco_sweep(model, [10.0 + k for k in range(9)], setting_angle=0.17453292519943295,
                       duration=6.0, settle=4.0)
    grid_onset, grid_divergence = onset_and_divergence(points)
    assert grid_onset - 1.0 < onset <= grid_onset
    assert grid_divergence - 1.0 < divergence <= grid_divergence
    with pytest.raises(CalibrationError, match="no stall lco onset"):
        evaluate(spec, [13.0, 2.0], spec.targets[:1])


RATE = 500.0       # not the default 1000 Hz: the bag's own rate is what the model run uses
NAMES = ["tip_twist", "tip_flap", "root_pitch"]


def _pluck_bag(path, stiffness: float, airspeed: float):
    """A 'measured' bag: model II with K_φ = ``stiffness``, a 1° pluck at ``airspeed``, 4 s."""
    import math

    import numpy as np

    from blade_analysis.bag import BagWriter, JointStateEncoder, qos_record
    from blade_sim import BladeSystem, OperatingPoint, load_blade, simulate

    model = load_blade("model_II", {"root.pitch_stiffness": stiffness})
    system = BladeSystem(model, OperatingPoint(airspeed=airspeed))
    run = simulate(system, 4.0, sample_rate=RATE,
                   initial_state=system.pluck_state(math.radians(1.0)))
    values = np.column_stack([run.channel(c) for c in NAMES])
    stamps = (np.arange(1, values.shape[0] + 1) * (1e9 / RATE)).astype(np.int64)
    with BagWriter(path) as writer:
        writer.add_topic("/blade/measurements", "sensor_msgs/msg/JointState", [qos_record()])
        writer.write_many("/blade/measurements", stamps,
                          JointStateEncoder(NAMES).encode_array(stamps, values))
    return path


def test_a_stiffness_is_recovered_from_a_recorded_bag_and_a_second_bag_is_predicted(tmp_path):
    """Record targets measured from bags: the tip-twist PSD peak of a pluck at 20 m/s recorded
    with K_φ = 2.4 N m/rad (the model's 2.104 + 14 %) gives back 2.4 within its interval; the
    peak of a second bag at 12 m/s, held out, is predicted. The bag's value and the model's at
    the truth are the same function of the same samples, so they agree exactly."""
    fit_bag = _pluck_bag(tmp_path / "pluck20", 2.4, 20.0)
    held_bag = _pluck_bag(tmp_path / "pluck12", 2.4, 12.0)
    record = {"quantity": "psd_peak_frequency", "channel": "tip_twist", "sigma": 0.05,
              "initial_root_pitch_deg": 1.0, "duration": 4.0, "settle": 0.0,
              "band_hz": [5.0, 40.0]}
    spec = calibration_from_dict(
        {"blade": "model_II", "starts": 0,
         "parameters": {"root.pitch_stiffness": {"bounds": [1.5, 3.5]}},
         "targets": [{**record, "airspeed": 20.0, "bag": "pluck20"}],
         "held_out": [{**record, "airspeed": 12.0, "bag": "pluck12"}]}, base_dir=tmp_path)
    target = spec.targets[0]
    assert target.sample_rate == RATE and target.source == "bag pluck20"
    assert float(evaluate(spec, [2.4], spec.targets)[0]) == target.value
    assert target.value != pytest.approx(float(evaluate(spec, [2.10378], spec.targets)[0]),
                                         rel=1e-2)        # the bag is not the default blade
    result = calibrate(spec)
    fitted = result.as_dict()["parameters"][0]
    lo, hi = fitted["interval_90"]
    assert fitted["value"] == pytest.approx(2.4, rel=5e-3) and lo <= 2.4 <= hi
    held = result.held_out[0]
    assert abs(held["residual"]) < 0.02 and abs(held["normalised"]) < 1.0, held
    assert fit_bag.exists() and held_bag.exists()


def test_lco_amplitude_is_the_analyzer_amplitude_of_the_settled_record():
    """The freeplay LCO of validation.md §4 (full-width reading, 10.5 m/s, φ_r(0) = 2°): the
    record target's amplitude equals lco_sweep's 1.52° to 5 %, and its PSD peak is the LCO's."""
    import math

    from blade_sim import load_blade
    from blade_tunnel.sweeps import lco_sweep

    spec = calibration_from_dict(
        {"blade": "model_II", "overrides": {"root.freeplay_half_width": math.radians(0.75)},
         "parameters": {"root.pitch_stiffness": {"bounds": [1.5, 3.5]}},
         "targets": [{"quantity": q, "value": 1.0, "sigma": 0.1, "airspeed": 10.5,
                      "initial_root_pitch_deg": 2.0, "stall": True, "duration": 10.0,
                      "settle": 4.0, "band_hz": [2.0, 40.0]}
                     for q in ("lco_amplitude", "psd_peak_frequency")]})
    amplitude, frequency = evaluate(spec, [2.10378], spec.targets)
    model = load_blade("model_II", {"root.freeplay_half_width": math.radians(0.75)})
    point, = lco_sweep(model, [10.5], initial_root_pitch=math.radians(2.0), duration=10.0,
                       settle=4.0, channel="root_pitch")
    assert amplitude == pytest.approx(math.degrees(point.amplitude), rel=0.05)
    assert frequency == pytest.approx(point.frequency, rel=0.02)


@pytest.mark.parametrize("change,message", [
    ({"bag": "missing_bag"}, "bag"),
    ({"value": 1.0, "bag": "missing_bag"}, "not both"),
    ({"channel": "no_such_channel", "value": 1.0}, "channel"),
    ({"settle": 9.0, "value": 1.0}, "settle < duration"),
    ({"band_hz": [5.0, 1.0], "value": 1.0}, "low < high"),
    ({"window_s": [0, 1], "value": 1.0}, "only with a bag"),
    ({"cam_amplitude_deg": 1.0, "value": 1.0}, "cam_frequency_hz"),
])
def test_bad_record_targets_are_refused_with_the_reason(change, message, tmp_path):
    target = {"quantity": "psd_peak_frequency", "sigma": 0.1, "airspeed": 10.0, **change}
    with pytest.raises(CalibrationError, match=message):
        calibration_from_dict({"blade": "model_II",
                               "parameters": {"root.pitch_stiffness": {"bounds": [1.5, 3.5]}},
                               "targets": [target]}, base_dir=tmp_path)


def test_record_keys_are_refused_on_other_quantities():
    with pytest.raises(CalibrationError, match="record quantities"):
        _spec(targets=[{"quantity": "flutter_speed", "value": 25.0, "sigma": 0.1,
                        "channel": "tip_twist"}])


@pytest.mark.parametrize("quantity,points,sigma", [("spectrum", 24, 0.05),
                                                   ("time_history", 80, 0.01)])
def test_a_whole_spectrum_or_time_history_of_a_bag_is_fitted(quantity, points, sigma, tmp_path):
    """Expanding bag targets: the bag's Welch spectrum (log₁₀ PSD at 24 lines in 5-40 Hz, σ 0.05
    decade) or its time history (80 samples of the first 0.8 s, σ 0.01°) of the tip twist, each
    point a target; the fit gives back K_φ = 2.4 N m/rad, and the model at the truth
    reproduces every point exactly."""
    _pluck_bag(tmp_path / "pluck20", 2.4, 20.0)
    entry = {"quantity": quantity, "bag": "pluck20", "channel": "tip_twist", "sigma": sigma,
             "points": points, "airspeed": 20.0, "initial_root_pitch_deg": 1.0,
             "duration": 4.0 if quantity == "spectrum" else 0.8, "settle": 0.0,
             "band_hz": [5.0, 40.0]}
    if quantity == "time_history":
        entry["window_s"] = [0.0, 0.8]
    spec = calibration_from_dict(
        {"blade": "model_II", "starts": 0,
         "parameters": {"root.pitch_stiffness": {"bounds": [1.8, 3.0]}},
         "targets": [entry]}, base_dir=tmp_path)
    assert len(spec.targets) == points
    each = {"spectrum": "psd_level", "time_history": "sample"}[quantity]
    assert {t.quantity for t in spec.targets} == {each}
    measured = [t.value for t in spec.targets]
    assert list(evaluate(spec, [2.4], spec.targets)) == measured
    result = calibrate(spec)
    fitted = result.as_dict()["parameters"][0]
    assert fitted["value"] == pytest.approx(2.4, rel=2e-3)
    assert fitted["interval_90"][0] <= 2.4 <= fitted["interval_90"][1]


def test_expanding_targets_need_a_bag_and_valid_points(tmp_path):
    for entry, message in (({"quantity": "spectrum", "sigma": 0.1}, "measured from a bag"),
                           ({"quantity": "time_history", "sigma": 0.1, "bag": "b",
                             "points": 1}, "points"),
                           ({"quantity": "psd_level", "sigma": 0.1, "value": 1.0,
                             "frequency_hz": 10.0, "points": 3}, "only for")):
        with pytest.raises(CalibrationError, match=message):
            calibration_from_dict({"blade": "model_II",
                                   "parameters": {"root.pitch_stiffness": {"bounds": [1.5, 3.5]}},
                                   "targets": [entry]}, base_dir=tmp_path)
