"""Round trips of the rig's wire formats (blade_sim.wire): what an encoder writes, its decoder
reads back unchanged, from the rclpy message as a node receives it and from the CDR bytes as a
bag holds them (rosbags); and what a decoder must refuse, it refuses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message

from blade_analysis.bag import TYPESTORE
from blade_sim import wire
from blade_sim.errors import SimulationError
from blade_sim.interface import (AIRSPEED_JOINT, CAM_JOINT, PLUCK_JOINT, SETTING_ANGLE_JOINT,
                                 STOP_JOINT, TABLE_JOINT, ns_to_seconds)
from blade_sim.rig import MAX_STAMP_NS, Command, Segment


def _as_in_a_bag(msg, type_name: str):
    """The message's CDR bytes read back by rosbags, as a bag reader gets a recorded message.
    (rmw's ``serialize_message`` may pad the end by a few bytes, which the recorder's raw
    subscription does not deliver and rosbags' size check refuses: the decoding is rosbags'
    own, without that check.)"""
    raw = bytes(serialize_message(msg))
    msgdef = TYPESTORE.get_msgdef(type_name)
    message, _end = msgdef.deserialize_cdr_le(raw[4:], 0, msgdef.cls, TYPESTORE)
    return message


def _both(msg, type_name: str):
    return [msg, _as_in_a_bag(msg, type_name)]


TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"
BLOCK = "std_msgs/msg/Float64MultiArray"

stamps = st.integers(min_value=0, max_value=10**15)
finite = st.floats(min_value=-0.2, max_value=0.2, allow_nan=False, allow_infinity=False)


@pytest.mark.parametrize("command", [Command(AIRSPEED_JOINT, 12.5, 3_000_000_001),
                                     Command(SETTING_ANGLE_JOINT, math.radians(5), 0),
                                     Command(PLUCK_JOINT, 0.0123, 7),
                                     Command(STOP_JOINT, 0.0, 999_999_999_999)])
def test_event_commands_round_trip(command):
    for msg in _both(wire.command_message(command), TRAJECTORY):
        items, horizon = wire.commands_from_trajectory(msg)
        assert items == [command] and horizon is None


@settings(max_examples=40, deadline=None)
@given(joint=st.sampled_from([CAM_JOINT, TABLE_JOINT]),
       start=st.integers(min_value=0, max_value=MAX_STAMP_NS - 30 * 10**9),   # all in range
       gaps=st.lists(st.integers(min_value=1, max_value=10**9), min_size=0, max_size=30),
       data=st.data())
def test_trajectory_segments_round_trip(joint, start, gaps, data):
    times = start + np.concatenate([[0], np.cumsum(gaps)]).astype(np.int64)
    n = times.size
    values = [np.array(data.draw(st.lists(finite, min_size=n, max_size=n))) for _ in range(3)]
    segment = Segment(joint, times, *values)
    for msg in _both(wire.segment_message(segment), TRAJECTORY):
        (back,), horizon = wire.commands_from_trajectory(msg)
        assert horizon is None and back.joint == joint
        np.testing.assert_array_equal(back.times_ns, times)
        for got, sent in zip((back.position, back.velocity, back.acceleration), values):
            np.testing.assert_array_equal(got, sent)      # bit for bit, no rounding


@given(horizon=stamps)
def test_the_schedule_horizon_round_trips(horizon):
    for msg in _both(wire.horizon_message(horizon), TRAJECTORY):
        assert wire.commands_from_trajectory(msg) == ([], horizon)


def test_a_bad_trajectory_is_refused_whole():
    msg = wire.command_message(Command(AIRSPEED_JOINT, 12.0, 0))
    msg.joint_names = ["tunnel_airsped"]
    with pytest.raises(SimulationError, match="unknown joint names"):
        wire.commands_from_trajectory(msg)
    msg = wire.segment_message(Segment(CAM_JOINT, np.array([0, 10]), np.zeros(2), np.zeros(2),
                                       np.zeros(2)))
    msg.points[1].positions = [math.nan]
    with pytest.raises(SimulationError, match="NaN"):
        wire.commands_from_trajectory(msg)
    with pytest.raises(SimulationError, match="needs a stamp"):
        wire.command_message(Command(AIRSPEED_JOINT, 12.0))


@given(stamp=st.integers(min_value=0, max_value=10**15),
       index=st.one_of(st.none(), st.integers(min_value=0, max_value=10**6)),
       text=st.text(st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)),
                    max_size=40))  # C strings of UTF-8: no NUL, no lone surrogate
def test_programme_marks_round_trip(stamp, index, text):
    mark = wire.ProgrammeMark(stamp, index, text)
    for msg in _both(wire.programme_mark_message(mark), DIAGNOSTICS):
        (status,) = msg.status
        assert wire.decode_programme_status(status) == mark
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamp
    assert mark.time == ns_to_seconds(stamp)


@given(horizon=st.integers(min_value=0, max_value=2**62))
def test_the_programme_horizon_round_trips(horizon):
    for msg in _both(wire.programme_horizon_message(horizon), DIAGNOSTICS):
        (status,) = msg.status
        assert wire.decode_programme_status(status) == wire.ProgrammeHorizon(horizon)


@pytest.mark.parametrize("keys, why", [({}, "no 'time' key"),
                                       ({"time": "nan"}, "not a time"),
                                       ({"time": "2e6"}, "not a time"),
                                       ({"time": "1.0", "point": "-1"}, "negative"),
                                       ({"time": "1.0", "point": "one"}, "invalid literal"),
                                       ({"horizon_ns": "soon"}, "invalid literal")])
def test_a_bad_programme_status_is_refused(keys, why):
    with pytest.raises(SimulationError, match=why):
        wire.decode_programme_keys(keys)


def test_a_mark_without_its_stamp_key_takes_the_time():
    mark = wire.decode_programme_keys({"time": "1.25", "point": "3"}, "point 4/5")
    assert mark == wire.ProgrammeMark(1_250_000_000, 3, "point 4/5")


@settings(max_examples=40, deadline=None)
@given(first=st.integers(min_value=0, max_value=10**14),
       count=st.integers(min_value=1, max_value=50),
       channels=st.lists(st.text(alphabet="abcdefghij_", min_size=1, max_size=8), min_size=1,
                         max_size=6, unique=True),
       seed=st.integers(min_value=0, max_value=2**32 - 1))
def test_measurement_blocks_round_trip(first, count, channels, seed):
    stamps_ns = first + 1_000_000 * np.arange(count, dtype=np.int64)
    values = np.random.default_rng(seed).normal(size=(count, len(channels)))
    for msg in _both(wire.block_message(channels, stamps_ns, values), BLOCK):
        names, rows = wire.block_rows(msg)
        assert names == channels
        np.testing.assert_array_equal(rows[:, 1:], values)
        np.testing.assert_array_equal(rows[:, 0], [ns_to_seconds(s) for s in stamps_ns])
        wire.check_samples(names, rows)


def test_a_malformed_block_is_refused():
    msg = wire.block_message(["a", "b"], np.array([0, 1000]), np.zeros((2, 2)))
    msg.layout.dim[1].label = "t|a|b"
    with pytest.raises(ValueError, match="bad block columns"):
        wire.block_rows(msg)
    msg = wire.block_message(["a"], np.array([5, 5]), np.zeros((2, 1)))
    with pytest.raises(ValueError, match="stamps must increase"):
        wire.check_samples(*wire.block_rows(msg))


# ------------------------------------------------- the programme a command belongs to
@pytest.mark.parametrize("programme", ["", "short-check-1a2b3c4d", "x"])
def test_a_command_carries_its_programme_and_keeps_its_frame(programme):
    messages = [wire.command_message(Command(AIRSPEED_JOINT, 12.0, 3_000_000_000), programme),
                wire.horizon_message(5_000_000_000, programme),
                wire.segment_message(Segment(CAM_JOINT, np.array([0, 2_000_000], np.int64),
                                             np.zeros(2), np.zeros(2), np.zeros(2)), programme)]
    for msg in messages:
        for received in _both(msg, TRAJECTORY):
            assert wire.programme_of(received) == programme
            assert received.header.frame_id.split(";")[0] == "blade_root"
            commands, _horizon = wire.commands_from_trajectory(received)   # still decodes


def test_a_command_by_hand_belongs_to_no_programme():
    from trajectory_msgs.msg import JointTrajectory

    assert wire.programme_of(JointTrajectory()) == ""
    msg = JointTrajectory()
    msg.header.frame_id = "blade_root"
    assert wire.programme_of(msg) == ""
