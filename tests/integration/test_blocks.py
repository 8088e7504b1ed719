"""Blocks of samples (`/blade/measurement_blocks`): the same samples as the per-sample topic,
bit for bit; an analyzer fed by blocks gives the same numbers; a fast run records losslessly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from blade_analysis.offline import analyze_bag
from blade_analysis.bag import read_measurements
from blade_analysis.ros.analyzer import AnalyzerNode
from blade_analysis.ros.recorder import RecorderNode
from blade_sim.ros import interfaces as itf
from blade_sim import wire
from blade_sim.ros.simulator import SimulatorNode


def test_blocks_carry_the_same_samples_as_the_per_sample_topic(ros):
    sim = ros.add(SimulatorNode, airspeed=15.0, initial_root_pitch=math.radians(1.0),
                  wait_for_subscribers=2, noise_angle=1e-4, rate_factor=0.5, block_samples=20)
    # half real time: the per-sample topic at 1 kHz through one Python process lost messages
    # on a slow VM (the blocks are what make a fast run lossless, tested below)
    probe = ros.probe()
    samples, blocks = [], []
    probe.create_subscription(JointState, itf.MEASUREMENTS, samples.append, itf.MEASUREMENT_QOS)
    probe.create_subscription(Float64MultiArray, itf.MEASUREMENT_BLOCKS, blocks.append,
                              itf.BLOCK_QOS)
    ros.wait_for_sim_time(sim, 2.0)
    ros.pause(sim, lambda: len(samples) >= sim.samples_published,
              lambda: len(blocks) >= sim.blocks_published)
    per_sample = {itf.stamp_to_seconds(m.header.stamp): list(m.position) for m in samples}
    rows = np.vstack([wire.block_rows(b)[1] for b in blocks])
    assert wire.block_rows(blocks[0])[0] == list(samples[0].name)
    assert len(per_sample) == sim.samples_published
    # blocks hold the samples 20k+1 … 20(k+1): all but the partial block in progress
    assert rows.shape[0] == sim.block_samples_published == 20 * len(blocks)
    assert 0 <= len(per_sample) - rows.shape[0] < 20
    assert [wire.block_rows(b)[1].shape[0] for b in blocks] == [20] * len(blocks)
    for row in rows:
        assert per_sample[row[0]] == row[1:].tolist()     # same stamp, same values, exactly


@pytest.mark.parametrize("rate", [8.0])
def test_a_fast_run_on_blocks_is_lossless_and_offline_equals_live(ros, tmp_path, rate):
    bag = tmp_path / "bag"
    recorder = ros.add(RecorderNode, use_sim_time=True, output=str(bag),
                       topics=[itf.MEASUREMENT_BLOCKS, itf.METRICS], discovery_period=0.1)
    analyzer = ros.add(AnalyzerNode, use_sim_time=True, input="blocks", window=1.0,
                       update_period=0.5, point_analysis=False)
    sim = ros.add(SimulatorNode, airspeed=15.0, initial_root_pitch=math.radians(1.0),
                  wait_for_subscribers=2, rate_factor=rate, publish_samples=False)
    ros.wait_for_sim_time(sim, 20.0)
    ros.pause(sim, lambda: analyzer.received >= sim.samples_published,
              lambda: recorder.count(itf.MEASUREMENT_BLOCKS) >= sim.blocks_published)
    assert analyzer.stream.rolling.gaps == 0 and analyzer.stream.rolling.received == sim.samples_published
    ros.remove(recorder)
    data = read_measurements(bag)
    grid = np.round(data.stamps * 1000).astype(int)
    assert data.stamps.size == sim.samples_published and np.all(np.diff(grid) == 1)
    offline = {u["stamp"]: u["channels"] for u in analyze_bag(bag, window=1.0,
                                                              update_period=0.5)["updates"]}
    assert len(offline) >= 30
    last = max(offline)
    assert offline[last]["root_pitch"] == analyzer.latest["root_pitch"]
