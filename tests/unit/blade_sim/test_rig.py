"""The rig core (blade_sim.rig): the same commands give the same samples, bit for bit, however
they are delivered and however the run is cut; late commands are applied at the next sample
and counted; the interlock latches and releases; the noise of a sample depends on its index.

Bit-identity here compares one process with itself: the same operations in the same order on
both sides (the rig's samples do not depend on how the run is cut, by construction), so it
holds on any x86-64 CPU.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_excitation.programme import parse_programme
from blade_excitation.schedule import CommandSchedule
from blade_sim import DivergenceLimits
from blade_sim.errors import SimulationError
from blade_sim.interface import (AIRSPEED_JOINT, PLUCK_JOINT, SETTING_ANGLE_JOINT, STOP_JOINT,
                                 sample_stamp_ns)
from blade_sim.rig import NOISE_CHUNK, Command, NoiseLevels, Rig, RigConfig, Segment

S = 1_000_000_000  # ns per second

PROGRAMME = parse_programme([
    {"airspeed": 12.0, "dwell": 1.0, "excitation": {"type": "pluck", "amplitude": 0.02,
                                                    "start": 0.3}},
    {"airspeed": 15.0, "dwell": 1.2, "setting_angle": 0.05,
     "excitation": {"type": "sine", "amplitude": 0.01, "frequency": 6.0, "start": 0.2,
                    "ramp": 0.2}},
    {"airspeed": 14.0, "dwell": 0.8, "excitation": {"type": "sine", "channel": "table_lateral",
                                                    "amplitude": 0.002, "frequency": 9.0}},
])


def _config(model_ii, **extra) -> RigConfig:
    values = dict(model=model_ii, airspeed=10.0, ramp_rate=8.0, noise_seed=3,
                  noise=NoiseLevels(2e-4, 1e-4, 1e-6))
    values.update(extra)
    return RigConfig(**values)


def _schedule() -> CommandSchedule:
    return CommandSchedule.from_programme(PROGRAMME, 0, stop_at_end=True)


def _items(schedule: CommandSchedule, start: int, end: int) -> list:
    return [*schedule.segments(start, end), *schedule.commands(start, end)]


def _run_all_at_once(config: RigConfig) -> np.ndarray:
    rig = Rig(config)
    for item in _items(_schedule(), 0, 10 * S):
        rig.schedule(item)
    out = [rig.advance(100_000).values]
    assert rig.finished and rig.late_commands == 0
    return np.concatenate(out)


@pytest.fixture(scope="module")
def reference(model_ii):
    return _run_all_at_once(_config(model_ii))


def test_random_delivery_delays_and_order_give_the_same_samples(model_ii, reference, rng):
    """Commands sent ahead in windows, each window's items shuffled and delivered at random
    moments before the rig needs them (the rig never passes the horizon): identical samples."""
    schedule = _schedule()
    for trial in range(4):
        rig = Rig(_config(model_ii))
        horizon, out = 0, []
        pending: list = []
        while not rig.finished:
            # the command source tops up by a random number of segments (0.1 s each)
            new = horizon + int(rng.integers(1, 6)) * schedule.segment_ns
            if schedule.complete_ns is not None and new >= schedule.complete_ns:
                new = 10**15
            pending += _items(schedule, horizon, min(new, 10 * S))
            rng.shuffle(pending)
            # deliver a random part of what is pending now, the rest later (still before the
            # horizon that covers it is announced)
            cut = int(rng.integers(0, len(pending) + 1))
            for item in pending[:cut]:
                rig.schedule(item)
            pending = pending[cut:]
            while True:
                n = int(rng.integers(1, 400))
                chunk = rig.advance(n, horizon_ns=horizon)
                out.append(chunk.values)
                if len(chunk) < n or rig.finished:
                    break
            for item in pending:                       # the horizon moves: all delivered
                rig.schedule(item)
            pending = []
            horizon = new
        got = np.concatenate(out)
        assert got.shape == reference.shape, trial
        assert np.array_equal(got.view(np.uint64), reference.view(np.uint64)), trial
        assert rig.late_commands == 0


def test_how_the_run_is_cut_does_not_matter(model_ii, reference, rng):
    rig = Rig(_config(model_ii))
    for item in _items(_schedule(), 0, 10 * S):
        rig.schedule(item)
    pieces = []
    while not rig.finished:
        pieces.append(rig.advance(int(rng.integers(1, 50))).values)
    got = np.concatenate(pieces)
    assert np.array_equal(got.view(np.uint64), reference.view(np.uint64))


def test_random_cuts_do_not_matter_with_every_option_on(model_ii, rng):
    """Turbulence, freeplay, stall, geometric nonlinearity, sensor noise, plucks, a cam sine, a
    table sine and tunnel ramps, all at once: the run cut at random gives the samples of the
    run in one call, bit for bit (issue 25: with turbulence on, a cut at sample 174 changed
    sample 175)."""
    from blade_sim import load_blade
    from blade_sim.turbulence import Turbulence

    config = _config(load_blade("model_II", {"root.freeplay_half_width": math.radians(0.75)}),
                     setting_angle=math.radians(5.0), stall=True, geometric_nonlinearity=True,
                     turbulence=Turbulence(0.01, 0.2, seed=4))

    # the programme without its stop: ramped down to rest, the stalled, freeplay blade at
    # θ₀ = 5° diverges below 1 m/s (the ONERA states at a vanishing airspeed), which is not
    # what this test is about
    schedule = CommandSchedule.from_programme(PROGRAMME, 0, stop_at_end=False)
    samples = 3600

    def run(cuts: list[int] | None) -> np.ndarray:
        rig = Rig(config)
        for item in _items(schedule, 0, 10 * S):
            rig.schedule(item)
        pieces, k = [], 0
        while rig.index < samples:
            step = samples if cuts is None else cuts[k % len(cuts)]
            pieces.append(rig.advance(min(step, samples - rig.index)).values)
            k += 1
        assert rig.trips == 0 and rig.integrator.freeplay_crossings > 20
        return np.concatenate(pieces)

    whole = run(None)
    for _trial in range(3):
        cuts = [int(c) for c in rng.integers(1, 700, size=int(rng.integers(1, 6)))]
        got = run(cuts)
        assert got.shape == whole.shape, cuts
        differ = np.flatnonzero(np.any(got.view(np.uint64) != whole.view(np.uint64), axis=1))
        assert differ.size == 0, f"cuts {cuts}: first difference at sample {differ[0] + 1}"


def test_a_state_that_blows_up_inside_a_freeplay_event_search_is_a_divergence(model_ii):
    """The stalled freeplay blade at θ₀ = 5°, ramped down to rest at the end of the programme,
    blows up below 1 m/s inside the band-edge search of the Python event path: that is a
    divergence (the interlock trips, the run ends at rest, every sample finite), not a bare
    ValueError from brentq out of ``advance``."""
    from blade_sim import load_blade

    rig = Rig(_config(load_blade("model_II", {"root.freeplay_half_width": math.radians(0.75)}),
                      setting_angle=math.radians(5.0)))
    for item in _items(_schedule(), 0, 10 * S):
        rig.schedule(item)
    out = rig.advance(100_000)
    assert rig.finished and np.all(np.isfinite(out.values))


def test_a_late_command_is_applied_at_the_next_sample_and_counted(model_ii):
    rig = Rig(_config(model_ii))
    rig.advance(500)                                        # t = 0.5 s
    rig.schedule(Command(AIRSPEED_JOINT, 14.0, int(0.2 * S)))   # stamped in the past
    rig.schedule(Command(PLUCK_JOINT, 0.01, int(0.7 * S)))      # on time
    rig.advance(300)
    events = [e for e in rig.pop_events() if e.kind == "command"]
    assert [(e.values["command"], e.values["late"]) for e in events] == [
        (AIRSPEED_JOINT, "true"), (PLUCK_JOINT, "false")]
    assert events[0].stamp_ns == sample_stamp_ns(500, 1000.0) and events[0].level == "warn"
    assert events[1].stamp_ns == int(0.7 * S)
    assert rig.late_commands == 1
    late = Segment("cam_pitch", np.array([int(0.6 * S), int(0.9 * S)]), np.zeros(2),
                   np.zeros(2), np.zeros(2))
    rig.schedule(late)                                      # starts before t = 0.8 s
    assert rig.late_commands == 2
    assert rig.pop_events()[0].kind == "late_segment"


def test_the_noise_of_a_sample_depends_only_on_its_index(model_ii):
    quiet = _config(model_ii, noise=NoiseLevels())
    noisy = _config(model_ii)
    a, b = Rig(quiet), Rig(noisy)
    a.advance(1500)
    b.advance(1500)
    # the same rig from a later start of its noise stream: sample k's noise does not depend on
    # the samples before it
    clean, with_noise = a.advance(2000), b.advance(2000)
    noise = with_noise.values - clean.values
    c = Rig(noisy)
    first = 1501
    k = np.arange(first, first + 2000)
    rows = c._normals(first, 2000)
    angle = [i for i, n in enumerate(c.channels) if n == "root_pitch"][0]
    np.testing.assert_allclose(noise[:, angle], 2e-4 * rows[:, angle], rtol=0, atol=1e-15)
    chunks = {int(x) for x in k // NOISE_CHUNK}
    assert chunks == {1, 2, 3}
    rates = [i for i, n in enumerate(c.channels) if n.endswith("_rate") or n == "airspeed"]
    assert np.all(noise[:, rates] == 0.0)                    # noise-free channels


def test_the_interlock_latches_holds_the_excitation_at_zero_and_releases(model_ii):
    config = _config(model_ii, airspeed=12.0, noise=NoiseLevels(),
                     limits=DivergenceLimits(0.25, math.radians(0.5)))
    rig = Rig(config)
    times = np.arange(0, 3 * S + 1, 2_000_000)
    wave = 0.004 * np.sin(2 * np.pi * 5 * times * 1e-9)
    rig.schedule(Segment("cam_pitch", times, wave, np.zeros(times.size), np.zeros(times.size)))
    rig.schedule(Command(PLUCK_JOINT, 0.02, int(0.1 * S)))     # beyond the 0.5° limit: trips
    rig.schedule(Command(PLUCK_JOINT, 0.02, int(0.5 * S)))     # ignored while latched
    rig.schedule(Command(AIRSPEED_JOINT, 10.0, int(1.0 * S)))  # releases the latch
    out = rig.advance(1500)
    events = rig.pop_events()
    kinds = [e.kind for e in events]
    assert kinds.index("safety") < kinds.index("ignored") < kinds.index("released")
    assert rig.trips == 1 and not rig.latched and rig.ignored_commands == 1
    tripped = float(events[kinds.index("safety")].values["time"])
    assert 0.1 <= tripped < 0.2
    cam = out.values[:, rig.channels.index("cam_pitch")]
    t = out.times
    assert np.max(np.abs(cam[t < tripped])) > 0.001
    assert np.all(cam[(t > tripped) & (t < 1.0)] == 0.0)            # held at neutral
    assert np.max(np.abs(cam[t > 1.1])) > 0.003                      # following again
    assert np.all(np.isfinite(out.values))


def test_a_trip_with_on_trip_stop_ends_the_run_at_rest_and_a_stop_too(model_ii):
    config = _config(model_ii, airspeed=20.0, ramp_rate=10.0, on_trip="stop",
                     limits=DivergenceLimits(0.25, math.radians(0.5)))
    rig = Rig(config)
    rig.schedule(Command(PLUCK_JOINT, 0.02, int(0.1 * S)))
    rig.schedule(Command(AIRSPEED_JOINT, 22.0, int(0.5 * S)))   # refused: the run is stopping
    out = rig.advance(10_000)
    assert rig.finished and rig.airspeed == 0.0
    assert out.values[-1, -1] == 0.0 < out.values[-2, -1]        # the last sample at rest
    assert len(out) < 2200                                        # ramped from 20 at 10 m/s²
    rig.schedule(Command(SETTING_ANGLE_JOINT, 0.02))             # after the end: ignored
    assert rig.pop_events()[-1].kind == "ignored" and len(rig.advance(100)) == 0
    stopper = Rig(_config(model_ii, airspeed=5.0, ramp_rate=10.0))
    stopper.schedule(Command(STOP_JOINT, 0.0, int(0.2 * S)))
    stopper.schedule(Command(AIRSPEED_JOINT, 8.0, int(0.4 * S)))    # refused: stopping
    assert len(stopper.advance(10_000)) == 700 and stopper.finished   # 0.2 s + 5/10 s
    assert stopper.ignored_commands == 1


@pytest.mark.parametrize("command, match", [
    (Command("wing_flap", 1.0, 0), "unknown command"),
    (Command(AIRSPEED_JOINT, float("nan"), 0), "finite"),
    (Command(AIRSPEED_JOINT, 120.0, 0), "outside"),
    (Command(SETTING_ANGLE_JOINT, 0.9, 0), "within"),
    (Command(PLUCK_JOINT, 0.01, -5), "stamp"),
    (Command(PLUCK_JOINT, 0.01, 10**300), "stamp"),
])
def test_bad_commands_are_refused_and_nothing_is_queued(model_ii, command, match):
    rig = Rig(_config(model_ii))
    with pytest.raises(SimulationError, match=match):
        rig.schedule(command)
    assert rig.pending_commands == 0


def test_an_excitation_beyond_the_rigs_travel_is_refused_and_the_next_one_honoured(model_ii):
    """0.5 rad of cam is 5.7 times the cam's travel: refused (it used to latch the interlock
    313 times in 5 s); the next legal command drives the cam, and nothing trips."""
    from blade_sim.rig import CAM_LIMIT, TABLE_LIMIT

    rig = Rig(_config(model_ii, noise=NoiseLevels()))
    times = np.arange(0, S + 1, 2_000_000)
    zeros = np.zeros(times.size)
    with pytest.raises(SimulationError, match="beyond the rig's travel"):
        rig.schedule(Segment("cam_pitch", times, np.full(times.size, 0.5), zeros, zeros))
    with pytest.raises(SimulationError, match="beyond the rig's travel"):
        rig.schedule(Segment("table_lateral", times, np.full(times.size, 0.02), zeros, zeros))
    assert CAM_LIMIT == pytest.approx(math.radians(5.0)) and TABLE_LIMIT == 0.010
    wave = 0.01 * np.sin(2 * np.pi * 5 * times * 1e-9)
    rig.schedule(Segment("cam_pitch", times, wave, zeros, zeros))
    out = rig.advance(1000)
    assert rig.trips == 0 and np.max(np.abs(out.values[:, rig.channels.index("cam_pitch")])) \
        > 0.009


def test_command_floods_are_bounded(model_ii):
    """200 000 points in one segment, or more plucks than MAX_PENDING queued: refused with the
    bound named (an unbounded list once slowed the simulator to a third for good)."""
    from blade_sim.rig import MAX_PENDING, MAX_POINTS

    rig = Rig(_config(model_ii))
    times = np.arange(200_000, dtype=np.int64) * 1_000_000
    zeros = np.zeros(times.size)
    with pytest.raises(SimulationError, match=f"at most {MAX_POINTS}"):
        rig.schedule(Segment("cam_pitch", times, zeros, zeros, zeros))
    for k in range(MAX_PENDING):
        rig.schedule(Command(PLUCK_JOINT, 0.001, (k + 1) * 1_000_000_000))
    with pytest.raises(SimulationError, match=f"at most {MAX_PENDING}"):
        rig.schedule(Command(PLUCK_JOINT, 0.001, 10**15))
    assert rig.pending_commands == MAX_PENDING
