"""The simulator node is the rig core: stamped commands delivered over DDS with random delays
and in random order give the samples the pure core gives with every command known at once, bit
for bit; and the analyzer starts afresh when simulated time jumps back (a bag replayed twice).
"""

from __future__ import annotations

import numpy as np
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from blade_analysis.ros.analyzer import AnalyzerNode
from blade_excitation.programme import parse_programme
from blade_sim.wire import command_message, horizon_message, segment_message
from blade_excitation.schedule import CommandSchedule
from blade_sim.rig import MAX_STAMP_NS, Rig, Segment, rig_config_from_parameters
from blade_sim.ros import interfaces as itf
from blade_sim import wire
from blade_sim.ros.simulator import SimulatorNode

PROGRAMME = parse_programme([
    {"airspeed": 14.0, "dwell": 1.0, "excitation": {"type": "pluck", "amplitude": 0.02,
                                                    "start": 0.25}},
    {"airspeed": 16.0, "dwell": 1.5, "setting_angle": 0.04,
     "excitation": {"type": "sine", "amplitude": 0.01, "frequency": 7.0, "ramp": 0.3}},
])
SIMULATOR = dict(airspeed=12.0, airspeed_ramp_rate=10.0, noise_angle=1e-4, noise_seed=11,
                 rate_factor=0.0, wait_for_horizon=True, publish_samples=False,
                 block_samples=50)


def _reference() -> np.ndarray:
    """The pure core with the whole schedule known before the first sample."""
    rig = Rig(rig_config_from_parameters(SIMULATOR))
    schedule = CommandSchedule.from_programme(PROGRAMME, 0, stop_at_end=True)
    for item in [*schedule.segments(0, MAX_STAMP_NS), *schedule.commands(0, MAX_STAMP_NS)]:
        rig.schedule(item)
    out = rig.advance(1_000_000)
    assert rig.finished
    return np.column_stack([out.times, out.values])


def _message(item: object) -> JointTrajectory:
    return segment_message(item) if isinstance(item, Segment) else command_message(item)


def test_random_delivery_over_dds_gives_the_cores_samples_bit_for_bit(ros, rng):
    sim = ros.add(SimulatorNode, **SIMULATOR)
    probe = ros.probe(sim_time=False)
    blocks: list = []
    probe.create_subscription(Float64MultiArray, itf.MEASUREMENT_BLOCKS, blocks.append,
                              itf.BLOCK_QOS)
    pub = probe.create_publisher(JointTrajectory, itf.EXCITATION_COMMAND, itf.COMMAND_QOS)
    ros.wait_for(lambda: pub.get_subscription_count() == 1, "the simulator's command subscription")
    schedule = CommandSchedule.from_programme(PROGRAMME, 0, stop_at_end=True)
    horizon = 0
    while horizon < MAX_STAMP_NS:
        new = horizon + int(rng.integers(1, 8)) * schedule.segment_ns
        if new >= schedule.complete_ns:
            new = MAX_STAMP_NS
        items = [*schedule.segments(horizon, new), *schedule.commands(horizon, new)]
        rng.shuffle(items)                                 # any order within a window
        for item in items:
            pub.publish(_message(item))
            ros.jitter(float(rng.uniform(0.0, 0.02)))    # random delivery delays
        pub.publish(horizon_message(new))
        ros.jitter(float(rng.uniform(0.0, 0.2)))
        horizon = new
    ros.wait_for(lambda: sim.rig.finished, "the end of the run")
    ros.wait_for(lambda: sum(wire.block_rows(b)[1].shape[0] for b in blocks)
                 >= sim.block_samples_published, "every published block")
    got = np.vstack([wire.block_rows(b)[1] for b in blocks])
    reference = _reference()
    assert sim.rig.late_commands == 0 and sim.horizon_waits > 0   # it did wait, never ran ahead
    assert got.shape == reference.shape
    assert np.array_equal(got.view(np.uint64), reference.view(np.uint64))
    assert [wire.block_rows(b)[1].shape[0] for b in blocks[:-1]] == [50] * (len(blocks) - 1)


def test_the_analyzer_starts_afresh_when_time_jumps_back(ros, tmp_path):
    """A bag replayed twice into one analyzer: the second pass gives the first pass's metrics
    (the windows of the two passes are not mixed)."""
    from blade_analysis.bag import read_measurements
    from blade_analysis.ros.recorder import RecorderNode
    from blade_analysis.ros.replay import ReplayNode
    from diagnostic_msgs.msg import DiagnosticArray
    from ros_harness import RosHarness

    bag = tmp_path / "run"
    # per-sample messages are lossless in real time only, on a busy two-core machine
    sim = ros.add(SimulatorNode, airspeed=15.0, initial_root_pitch=0.0175,
                  wait_for_subscribers=1, rate_factor=0.5)   # per-sample recording: half pace
    recorder = ros.add(RecorderNode, use_sim_time=True, output=str(bag),
                       topics=[itf.MEASUREMENTS], discovery_period=0.1)
    ros.wait_for_sim_time(sim, 3.0)
    ros.pause(sim, lambda: recorder.latest_sample_ns() >= sim.rig.stamp_ns)
    ros.remove(recorder)
    assert read_measurements(bag).stamps.size == sim.samples_published   # a complete bag

    second = RosHarness()
    try:
        updates: list = []
        second.probe().create_subscription(DiagnosticArray, itf.METRICS, updates.append,
                                           itf.STATUS_QOS)
        analyzer = second.add(AnalyzerNode, use_sim_time=True, window=1.0, update_period=0.5,
                              point_analysis=False)
        # the probe must hear the first update (volatile QoS): wait for the match
        second.wait_for(lambda: analyzer.pub_metrics.get_subscription_count() == 1,
                        "the probe's match with the analyzer's metrics")
        samples = read_measurements(bag).stamps.size
        for _ in range(2):
            replay = second.add(ReplayNode, bag=str(bag), rate_factor=1.0,
                                wait_for_subscribers=1)
            second.wait_for(lambda r=replay: r.finished, "the replay to end")
            second.wait_for(lambda: analyzer.received == samples,
                            f"the analyzer to take the pass's {samples} samples",
                            progress=lambda: f"{analyzer.received} taken")
            second.wait_for(lambda: len(updates) == analyzer.updates_published,
                            "the probe to hear every update of the pass",
                            progress=lambda: f"{len(updates)} of {analyzer.updates_published}")
            second.remove(replay)
            assert analyzer.stream.rolling.gaps == 0      # a precondition: nothing lost in the replay
        assert analyzer.resets == 1
    finally:
        second.close()

    def table(arrays: list) -> list:
        return [(a.header.stamp.sec, a.header.stamp.nanosec,
                 {s.name: {kv.key: kv.value for kv in s.values} for s in a.status
                  if s.name != "blade_analysis: stream"}) for a in arrays]

    passes = table(updates)
    half = len(passes) // 2
    assert half >= 4 and len(passes) == 2 * half
    assert passes[:half] == passes[half:]


def test_real_time_keeps_pace_and_reports_a_late_command(ros):
    """At 1x the simulator does not wait for a stale horizon; a command stamped in the past is
    applied at the next sample and reported as late."""
    from diagnostic_msgs.msg import DiagnosticArray

    from blade_sim.rig import Command

    sim = ros.add(SimulatorNode, airspeed=12.0, rate_factor=1.0, wait_for_horizon=True,
                  initial_root_pitch=0.0)
    probe = ros.probe(sim_time=False)
    events: list = []
    probe.create_subscription(DiagnosticArray, itf.EVENTS, events.append, itf.EVENT_QOS)
    pub = probe.create_publisher(JointTrajectory, itf.EXCITATION_COMMAND, itf.COMMAND_QOS)
    ros.wait_for(lambda: pub.get_subscription_count() == 1, "the simulator's command subscription")
    ticks = sim.ticks
    ros.wait_for(lambda: sim.ticks >= ticks + 20, "20 ticks of the simulator's timer")
    assert sim.rig.time == 0.0                           # waits for the first horizon
    pub.publish(horizon_message(200_000_000))            # a horizon at 0.2 s, never moved on
    ros.wait_for_sim_time(sim, 0.8)                      # real time: keeps pace past it
    pub.publish(command_message(Command(itf.PLUCK_JOINT, 0.01, 300_000_000)))   # t = 0.3 s
    ros.wait_for(lambda: sim.rig.late_commands == 1, "the late command to be applied")

    def late() -> list:
        return [s for m in events for s in m.status if s.name == itf.EVENT_NAMES["command"]
                and {kv.key: kv.value for kv in s.values}.get("late") == "true"]

    ros.wait_for(late, "the late command's event")
    keys = {kv.key: kv.value for kv in late()[0].values}
    assert keys["command"] == itf.PLUCK_JOINT and keys["stamp_ns"] == "300000000"
    assert int(keys["applied_ns"]) >= 800_000_000 and late()[0].level == late()[0].WARN
