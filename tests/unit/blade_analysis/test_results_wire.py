"""Round trips of the analyzer's result formats (blade_analysis.wire): a point result and a
flutter summary encoded on /analysis/points and /analysis/flutter read back (live message
and CDR bytes as a bag holds them) as the numbers they carry, to the digits the keys keep."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from blade_analysis.bag import TYPESTORE
from blade_analysis.lco import Growth, LCOMetrics, PeakBounds
from blade_analysis.modal import Mode
from blade_analysis.points import FlutterSummary, PointResult
from blade_analysis.prediction import Prediction
from blade_analysis.wire import (decode_flutter_status, decode_point_status, flutter_message,
                                 point_keys, point_message, prediction_keys)

DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"


def _both(msg):
    raw = bytes(serialize_message(msg))
    msgdef = TYPESTORE.get_msgdef(DIAGNOSTICS)      # rosbags' own decoding (see blade_sim's test)
    from_bag, _end = msgdef.deserialize_cdr_le(raw[4:], 0, msgdef.cls, TYPESTORE)
    return [msg, from_bag]


def _mode(f: float, zeta: float) -> Mode:
    return Mode(f, zeta, 0.01, 0.001, np.ones(2, dtype=complex), 5, "mp")


def _result(**changes) -> PointResult:
    base = dict(index=3, airspeed=17.5, start=12.001, duration=9.999, motion="decaying",
                growth=Growth(-0.8, 0.05, 15.2, "decaying"), dominant_frequency=15.234567,
                flatness=0.1, harmonics={}, modes=[_mode(11.8765432, 0.0212345),
                                                    _mode(15.2345678, 0.0043219)],
                programme_point=2, means={"tip_flap": 0.00123})
    base.update(changes)
    return PointResult(**base)


@pytest.mark.parametrize("result", [
    _result(),
    _result(motion="lco", modes=[], lco=LCOMetrics(
        4.3891234, "steady", bounds={"tip_twist": PeakBounds(0.0312, -0.0298, 0.03, -0.029, 0.01, 40)},
        reference="tip_twist")),
    _result(motion="incomplete", modes=[], missing_samples=1234)], ids=["modes", "lco", "holes"])
def test_point_results_round_trip(result):
    for msg in _both(point_message(result, 22.0)):
        (status,) = msg.status
        back = decode_point_status(status)
        assert back.index == result.index and back.airspeed == result.airspeed
        assert back.motion == result.motion and back.missing_samples == result.missing_samples
        assert len(back.modes) == len(result.modes)
        for (f, zeta), mode in zip(back.modes, result.modes):   # 6 and 5 significant digits
            assert f == pytest.approx(mode.frequency, rel=5e-6)   # half a unit of the last
            assert zeta == pytest.approx(mode.damping_ratio, rel=5e-5)   # digit kept
        if result.lco is None:
            assert back.lco_frequency is None
        else:
            assert back.lco_frequency == pytest.approx(result.lco.frequency, rel=5e-6)
        assert back.keys == point_keys(result)              # every key, as sent
        assert msg.header.stamp.sec == 22 and msg.header.stamp.nanosec == 0


def test_a_flutter_summary_round_trips():
    summary = FlutterSummary(4, [
        Prediction("damping extrapolation", 25.61234, 0.8, "medium", 4, "fit"),
        Prediction("Zimmerman-Weissenburger", 25.71234, 0.3, "high", 4, ""),
        Prediction("envelope function", None, None, "none", 4, "no crossing")],
        ["Z-W within 10 % of the current airspeed"], 1, None, 24.0)
    for msg in _both(flutter_message(summary, 30.5)):
        (status,) = msg.status
        back = decode_flutter_status(status)
        assert back.points == 4 and back.alarm == "Z-W within 10 % of the current airspeed"
        assert back.zimmerman_weissenburger == pytest.approx(25.71234, rel=5e-6)
        assert back.speeds["envelope"] is None and back.confidences["zw"] == "high"
        assert back.keys == prediction_keys(summary)


def test_a_result_without_its_keys_is_refused():
    msg = point_message(_result(), 1.0)
    msg.status[0].values = [kv for kv in msg.status[0].values if kv.key != "mode2_damping_ratio"]
    with pytest.raises(ValueError, match="mode2_damping_ratio"):
        decode_point_status(msg.status[0])
    with pytest.raises(ValueError, match="points"):
        decode_flutter_status(type("S", (), {"values": []})())
