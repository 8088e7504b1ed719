"""Recording, replay and offline analysis: nothing lost, offline identical to live."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from blade_analysis.offline import analyze_bag
from blade_analysis.bag import BagWriter, bag_info, qos_record, read_measurements
from blade_analysis.ros.analyzer import AnalyzerNode
from blade_analysis.ros.recorder import RecorderNode
from blade_analysis.ros.replay import ReplayNode
from blade_sim.ros import interfaces as itf
from blade_sim.ros.simulator import SimulatorNode


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_recording_is_complete_and_offline_analysis_equals_live(ros, tmp_path, storage):
    bag = tmp_path / "run"
    # half real time: 500 per-sample messages a second through one Python process (simulator,
    # analyzer, recorder, probe); at 1 kHz a slow VM fell behind the recorder's 1000-deep queue
    sim = ros.add(SimulatorNode, airspeed=15.0, initial_root_pitch=math.radians(1.0),
                  wait_for_subscribers=2, rate_factor=0.5)
    analyzer = ros.add(AnalyzerNode, use_sim_time=True, window=1.0, update_period=0.5)
    recorder = ros.add(RecorderNode, use_sim_time=True, output=str(bag), storage=storage,
                       topics=[itf.MEASUREMENTS, itf.METRICS, itf.EVENTS],
                       blade_file="model_II", metadata='{"campaign": "test"}',
                       discovery_period=0.1)
    ros.wait_for(lambda: analyzer.stream.rolling.received > 4500, "4 500 samples analysed")
    ros.pause(sim, lambda: analyzer.received >= sim.samples_published,
              lambda: recorder.latest_sample_ns() >= sim.rig.stamp_ns,
              lambda: recorder.count(itf.METRICS) >= analyzer.updates_published)
    assert analyzer.stream.rolling.gaps == 0  # a precondition: the live analyzer lost nothing
    ros.remove(recorder)  # closes the bag (as on SIGINT)

    info = bag_info(bag)
    assert info["topics"]["/" + itf.MEASUREMENTS]["type"] == "sensor_msgs/msg/JointState"
    from rosbags.rosbag2 import Reader as BagReader

    with BagReader(bag) as reader:          # the publisher's offered QoS, as rosbag2 stores it
        offered = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    # (discovery carries reliability and durability, not the history depth: rosbag2 stores
    # the same)
    assert [q.reliability.name for q in offered["/" + itf.MEASUREMENTS]] == ["RELIABLE"]
    assert offered["/" + itf.MEASUREMENTS][0].durability.name == "VOLATILE"
    assert offered["/" + itf.EVENTS][0].durability.name == "TRANSIENT_LOCAL"
    assert "model II" in info["custom_data"]["blade_tunnel.blade_file"]
    assert info["custom_data"]["blade_tunnel.metadata"] == '{"campaign": "test"}'
    assert info["custom_data"]["blade_tunnel.git_commit"]
    import json

    stored = json.loads(info["custom_data"]["blade_tunnel.parameters"])
    assert stored["simulator"]["airspeed"] == 15.0 and stored["analyzer"]["window"] == 1.0
    data = read_measurements(bag)
    grid = np.round(data.stamps * 1000).astype(int)
    assert np.all(np.diff(grid) == 1)  # every sample from the first recorded one on
    assert data.stamps.size == sim.samples_published   # all of them (completed from blocks)

    offline = {u["stamp"]: u["channels"] for u in analyze_bag(bag, window=1.0,
                                                              update_period=0.5)["updates"]}
    from rosbags.rosbag2 import Reader

    from blade_analysis.bag import TYPESTORE

    compared = 0
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if itf.matches_topic(c.topic, itf.METRICS)]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            key = min(offline, key=lambda s: abs(s - stamp)) if offline else None
            if key is None or abs(key - stamp) > 1e-6:
                continue  # the bag began after this update's window
            for status in msg.status:
                channel = status.name.removeprefix("blade_analysis: ")
                if channel in offline[key]:
                    live = {kv.key: kv.value for kv in status.values}
                    assert live == offline[key][channel], (stamp, channel)
                    compared += 1
    assert compared >= 8


def test_replay_republishes_the_bag_with_clock(ros, tmp_path):
    bag = tmp_path / "small"
    with BagWriter(bag) as writer:
        writer.add_topic(itf.MEASUREMENTS, "sensor_msgs/msg/JointState", [qos_record()])
        for k in range(1, 301):
            msg = JointState(name=["root_pitch"], position=[math.sin(k / 10)], velocity=[0.0],
                             effort=[0.0])
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
            writer.write(itf.MEASUREMENTS, k * 1_000_000, serialize_message(msg))
    probe = ros.probe(sim_time=False)
    got, clocks = [], []
    probe.create_subscription(JointState, itf.MEASUREMENTS, got.append, itf.MEASUREMENT_QOS)
    probe.create_subscription(Clock, itf.CLOCK, clocks.append, itf.CLOCK_QOS)
    replay = ros.add(ReplayNode, bag=str(bag), rate_factor=1.0, start_offset=0.0)
    ros.wait_for(lambda: replay.finished and len(got) >= 300, "the 300 replayed messages",
                 progress=lambda: f"{len(got)} received")
    positions = [m.position[0] for m in got]
    assert positions == pytest.approx([math.sin(k / 10) for k in range(1, 301)])
    assert got[-1].header.stamp.nanosec == 300_000_000  # bytes unchanged, stamps included
    ros.wait_for(lambda: clocks and clocks[-1].clock.nanosec == 300_000_000,
                 "the replay's /clock at the last stamp")


@pytest.mark.timeout(900)
@pytest.mark.parametrize("rate, stream", [(0.5, "samples"), (5.0, "blocks")],
                         ids=["half_real_time_samples", "fast_5x_blocks"])
def test_nothing_lost_over_sixty_seconds(ros, tmp_path, rate, stream):
    """Every published sample is in the bag, in order, none duplicated (60 s at 1 kHz): per
    sample at half real time, and as blocks in fast mode (per-sample messages are lossless only
    to about 2-3x in one process on a quiet machine, and less beside another test worker; on a
    slow VM the recorder in the same process fell behind even at 1x; see RESULTS.md)."""
    bag = tmp_path / "bag"
    blocks = stream == "blocks"
    recorder = ros.add(RecorderNode, use_sim_time=True, output=str(bag),
                       topics=[itf.MEASUREMENT_BLOCKS if blocks else itf.MEASUREMENTS],
                       discovery_period=0.1)
    sim = ros.add(SimulatorNode, airspeed=14.0, rate_factor=rate, wait_for_subscribers=1,
                  initial_root_pitch=0.01, publish_samples=not blocks)
    ros.wait_for_sim_time(sim, 60.0, failsafe=60.0 / rate * 4 + 120.0)
    topic = itf.MEASUREMENT_BLOCKS if blocks else itf.MEASUREMENTS
    ros.pause(sim, (lambda: recorder.count(topic) >= sim.blocks_published) if blocks
              else (lambda: recorder.latest_sample_ns() >= sim.rig.stamp_ns))
    published = sim.samples_published
    ros.remove(recorder)
    data = read_measurements(bag)
    grid = np.round(data.stamps * 1000).astype(int)
    assert data.stamps.size == published >= 60_000
    assert grid[0] == 1 and np.all(np.diff(grid) == 1)  # in order, no gap, no duplicate


def test_replaying_a_bag_into_a_live_analyzer_reproduces_its_metrics(ros, tmp_path):
    from ros_harness import RosHarness
    from diagnostic_msgs.msg import DiagnosticArray

    bag = tmp_path / "run"
    sim = ros.add(SimulatorNode, airspeed=15.0, initial_root_pitch=math.radians(1.0),
                  wait_for_subscribers=2, rate_factor=0.5)   # half real time, as above
    ros.add(RecorderNode, use_sim_time=True, output=str(bag), topics=[itf.MEASUREMENTS],
            discovery_period=0.1)
    live = ros.add(AnalyzerNode, use_sim_time=True, window=1.0, update_period=0.5)
    live_metrics: list = []
    ros.probe().create_subscription(DiagnosticArray, itf.METRICS, live_metrics.append,
                                    itf.STATUS_QOS)
    ros.wait_for_sim_time(sim, 4.0)
    ros.pause(sim, lambda: live.received >= sim.samples_published,
              lambda: len(live_metrics) >= live.updates_published)
    assert live.stream.rolling.gaps == 0  # a precondition: the live analyzer lost nothing
    for node in list(ros.nodes):          # the recorder closes the bag; nothing of this rig
        ros.remove(node)                  # hears the replay

    second = RosHarness()
    try:
        replayed: list = []
        second.probe().create_subscription(DiagnosticArray, itf.METRICS, replayed.append,
                                           itf.STATUS_QOS)
        analyzer = second.add(AnalyzerNode, use_sim_time=True, window=1.0, update_period=0.5)
        second.wait_for(lambda: analyzer.pub_metrics.get_subscription_count() == 1,
                        "the probe's match with the analyzer's metrics")
        replay = second.add(ReplayNode, bag=str(bag), rate_factor=1.0, wait_for_subscribers=1)
        second.wait_for(lambda: replay.finished, "the replay to end")
        samples = read_measurements(bag).stamps.size
        second.wait_for(lambda: analyzer.received == samples,
                        f"the analyzer to take the bag's {samples} samples",
                        progress=lambda: f"{analyzer.received} taken")
        second.wait_for(lambda: len(replayed) == analyzer.updates_published,
                        "the probe to hear every update")
    finally:
        second.close()

    def table(arrays: list) -> dict:
        out = {}
        for a in arrays:
            stamp = round(a.header.stamp.sec + a.header.stamp.nanosec * 1e-9, 6)
            out[stamp] = {s.name: {kv.key: kv.value for kv in s.values} for s in a.status
                          if s.name != "blade_analysis: stream"}
        return out

    first, again = table(live_metrics), table(replayed)
    common = sorted(set(first) & set(again))
    assert len(common) >= 5
    for stamp in common:
        assert first[stamp] == again[stamp], stamp


def test_split_by_duration_gives_complete_consecutive_bags(ros, tmp_path):
    """Recorded as blocks, the lossless stream (per-sample messages at 3x beside another test
    worker may overflow the subscription's history, which is not what this test is about)."""
    bag = tmp_path / "split"
    recorder = ros.add(RecorderNode, use_sim_time=True, output=str(bag), split_duration=1.0,
                       topics=[itf.MEASUREMENT_BLOCKS], discovery_period=0.1)
    sim = ros.add(SimulatorNode, airspeed=12.0, rate_factor=3.0, wait_for_subscribers=1,
                  publish_samples=False)
    ros.wait_for_sim_time(sim, 3.5)
    ros.pause(sim, lambda: recorder.count(itf.MEASUREMENT_BLOCKS) >= sim.blocks_published)
    ros.remove(recorder)
    assert len(recorder.bags) >= 3
    stamps = np.concatenate([read_measurements(b).stamps for b in recorder.bags])
    grid = np.round(stamps * 1000).astype(int)
    assert grid[0] == 1 and np.all(np.diff(grid) == 1)
