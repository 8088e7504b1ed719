"""The programme as stamped commands (blade_excitation.schedule): what is sent for a time does
not depend on when it is asked for, and every command comes before the horizon that covers it."""

from __future__ import annotations

import numpy as np

from blade_excitation.programme import ExcitationSpec, parse_programme
from blade_excitation.schedule import CommandSchedule, ScheduledPoint
from blade_excitation.waveforms import Sine
from blade_sim.interface import AIRSPEED_JOINT, PLUCK_JOINT, SETTING_ANGLE_JOINT, STOP_JOINT

S = 1_000_000_000
PROGRAMME = parse_programme([
    {"airspeed": 10.0, "dwell": 1.0, "excitation": {"type": "pluck", "amplitude": 0.01,
                                                    "start": 0.25}},
    {"airspeed": 12.0, "dwell": 0.55, "setting_angle": 0.05,
     "excitation": {"type": "sine", "amplitude": 0.01, "frequency": 4.0}},
])


def test_commands_are_stamped_at_their_point_and_the_programme_ends_with_a_stop():
    schedule = CommandSchedule.from_programme(PROGRAMME, 2 * S, stop_at_end=True)
    commands = schedule.commands(0, 10 * S)
    assert [(c.kind, c.stamp_ns) for c in commands] == [
        (AIRSPEED_JOINT, 2 * S), (PLUCK_JOINT, int(2.25 * S)), (AIRSPEED_JOINT, 3 * S),
        (SETTING_ANGLE_JOINT, 3 * S), (STOP_JOINT, int(3.55 * S))]
    marks = schedule.marks(0, 10 * S)
    assert [(m.stamp_ns, m.index) for m in marks] == [(2 * S, 0), (3 * S, 1),
                                                     (int(3.55 * S), 2)]
    assert schedule.complete_ns == int(3.7 * S)      # the segment boundary after the end


def test_segments_are_the_same_whatever_the_windows_they_are_asked_in():
    schedule = CommandSchedule.from_programme(PROGRAMME, 0)
    whole = schedule.segments(0, 10 * S)
    pieces = [s for a, b in ((0, 3 * 10**8), (3 * 10**8, 1_300_000_000), (1_300_000_000, 10 * S))
              for s in schedule.segments(a, b)]
    assert len(whole) == len(pieces) == 17            # to 1.7 s in 0.1 s segments, cam only
    for x, y in zip(whole, pieces):
        assert np.array_equal(x.times_ns, y.times_ns)
        assert np.array_equal(x.position, y.position)
    # consecutive segments share their end point, with one value
    for x, y in zip(whole[:-1], whole[1:]):
        assert x.times_ns[-1] == y.times_ns[0] and x.position[-1] == y.position[0]
    t = np.concatenate([s.times_ns for s in whole])
    x = np.concatenate([s.position for s in whole])
    sine = Sine(0.01, 4.0, start=1.0, stop=1.55).evaluate(t * 1e-9)[0]
    inside = (t >= S) & (t < int(1.55 * S))
    np.testing.assert_allclose(x[inside], sine[inside], atol=1e-15)
    assert np.all(x[~inside] == 0.0)                   # no waveform: the cam at 0


def test_a_schedule_can_send_zeros_on_a_channel_no_point_uses():
    off = CommandSchedule([ScheduledPoint(0, None, ExcitationSpec())], 0,
                          channels=["cam_pitch"])
    segments = off.segments(0, S)
    assert len(segments) == 10 and all(np.all(s.position == 0.0) for s in segments)
    assert off.commands(0, S) == [] and off.complete_ns is None
