"""Model updating (issue 19, part 1): a calibration recovers a parameter whose truth is known,
with an interval that holds it, and predicts a held-out target; bad files are refused."""

from __future__ import annotations

import pytest

from blade_sim.calibrate import (CalibrationError, calibrate, calibration_from_dict, evaluate,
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
])
def test_bad_calibration_files_are_refused(change, message):
    with pytest.raises(CalibrationError, match=message):
        _spec(**change)
