"""Hostile messages kept out of the bag's meaning (issue 28): malformed measurement blocks
published over DDS into a running rig while the recorder records. The live analyzer drops and
counts them; the recorder records them (the bag keeps what was sent); offline, `bag analyze`
applies the live rule: it skips and counts the same messages and finds the same points, key
for key (it used to refuse the whole bag: "a malformed measurement block"). (A second /clock
source is not handled in the recorder: see the closing note of issue 28.)"""

from __future__ import annotations

import math

import numpy as np
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from blade_analysis.bag import bag_info, read_statuses
from blade_analysis.offline import analyze_offline
from blade_analysis.ros.analyzer import AnalyzerNode
from blade_analysis.ros.recorder import RecorderNode
from blade_excitation.ros.excitation import ExcitationNode
from blade_sim import wire
from blade_sim.ros import interfaces as itf
from blade_sim.ros.simulator import SimulatorNode

BAD_BLOCKS = 4     # of each kind


def _bad_blocks(channels: list[str], t: float) -> list[Float64MultiArray]:
    stamps = np.array([int((t + 1000.0) * 1e9)], dtype=np.int64)
    values = np.zeros((1, len(channels)))
    out = []
    for k in range(BAD_BLOCKS):
        mislabelled = wire.block_message(channels, stamps + k, values)
        mislabelled.layout.dim[1].label = "no such layout"
        out.append(mislabelled)
        nan = wire.block_message(channels, stamps + k, values + math.nan)
        out.append(nan)
    return out


def test_hostile_messages_in_the_bag_are_skipped_offline_as_live(ros, tmp_path):
    programme = tmp_path / "programme.yaml"
    programme.write_text("points:\n  - {airspeed: 15.0, dwell: 3.0, excitation: "
                         "{type: pluck, amplitude: 0.0175, start: 0.3}}\n")
    bag = tmp_path / "bag"
    recorder = ros.add(RecorderNode, use_sim_time=True, output=str(bag), discovery_period=0.1,
                       topics=[itf.MEASUREMENT_BLOCKS, itf.POINTS, itf.FLUTTER,
                               itf.PROGRAMME_STATUS, itf.EVENTS, itf.EXCITATION_COMMAND])
    analyzer = ros.add(AnalyzerNode, use_sim_time=True, input="blocks", min_dwell=1.0)
    sim = ros.add(SimulatorNode, airspeed=15.0, airspeed_ramp_rate=15.0, rate_factor=2.0,
                  wait_for_horizon=True, wait_for_subscribers=2, publish_samples=False)
    ros.add(ExcitationNode, use_sim_time=True, programme_file=str(programme), start_time=0.0,
            stop_at_end=True, wait_for_subscribers=2)
    hostile = ros.probe("hostile", sim_time=False)
    blocks = hostile.create_publisher(Float64MultiArray, itf.MEASUREMENT_BLOCKS,
                                      itf.MEASUREMENT_QOS)
    ros.wait_for_sim_time(sim, 1.0)
    sim.set_parameters([Parameter("rate_factor", value=1e-9)])   # (the rig stands still)
    for msg in _bad_blocks(sim.channels, sim.rig.time):
        blocks.publish(msg)
    ros.wait_for(lambda: analyzer.rejected >= 2 * BAD_BLOCKS, "the analyzer to drop the bad "
                 "blocks", progress=lambda: f"{analyzer.rejected} dropped")
    ros.wait_for(lambda: recorder.count(itf.MEASUREMENT_BLOCKS) >= sim.blocks_published
                 + 2 * BAD_BLOCKS, "the recorder to record the bad blocks")
    sim.set_parameters([Parameter("rate_factor", value=2.0)])
    ros.wait_for(lambda: sim.rig.finished, "the run to end")
    ros.wait_for(lambda: analyzer.points_published == 1, "the analyzer's point")
    ros.wait_for(lambda: recorder.count(itf.MEASUREMENT_BLOCKS) >= sim.blocks_published
                 + 2 * BAD_BLOCKS and recorder.count(itf.POINTS) >= 1
                 and recorder.count(itf.FLUTTER) >= 1, "the recorder to write everything")
    ros.remove(recorder)

    info = bag_info(bag)
    assert info["topics"]["/" + itf.MEASUREMENT_BLOCKS]["count"] == (sim.blocks_published
                                                                     + 2 * BAD_BLOCKS)
    offline = analyze_offline(bag, channels=analyzer.point_settings.channels,
                              point_settings=analyzer.point_settings,
                              window=analyzer.stream_settings.window,
                              update_period=analyzer.stream_settings.update_period)
    assert offline.skipped.count == analyzer.rejected == 2 * BAD_BLOCKS
    assert "malformed measurement block" in offline.skipped.first
    live = [keys for _message, keys in read_statuses(bag, itf.POINTS)]
    assert live and offline.points == live
    assert offline.flutter == [keys for _message, keys in read_statuses(bag, itf.FLUTTER)]
