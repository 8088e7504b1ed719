"""The per-point analysis live in the analyzer node, and offline on the recorded bag: same keys.

A short tunnel run (model II, plucks at 15, 18 and 21 m/s) through the real nodes: the live
analyzer publishes one ``/analysis/points`` status per plateau and a ``/analysis/flutter``
prediction after each; the recorder keeps them; the offline analysis of the bag reproduces every
key of every point and prediction exactly.
"""

from __future__ import annotations


from blade_analysis.offline import analyze_bag
from blade_analysis.bag import TYPESTORE
from blade_analysis.ros.analyzer import AnalyzerNode
from blade_analysis.ros.recorder import RecorderNode
from blade_excitation.ros.excitation import ExcitationNode
from blade_sim.ros import interfaces as itf
from blade_sim.ros.simulator import SimulatorNode

PROGRAMME = """\
points:
  - {airspeed: 15.0, dwell: 2.5, excitation: {type: pluck, amplitude: 0.0175, start: 0.3}}
  - {airspeed: 18.0, dwell: 2.5, excitation: {type: pluck, amplitude: 0.0175, start: 0.3}}
  - {airspeed: 21.0, dwell: 2.5, excitation: {type: pluck, amplitude: 0.0175, start: 0.3}}
"""


def _statuses(bag, topic):
    from rosbags.rosbag2 import Reader

    out = []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if itf.matches_topic(c.topic, topic)]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
            for status in msg.status:
                out.append({kv.key: kv.value for kv in status.values})
    return out


def test_live_point_analysis_equals_offline(ros, tmp_path):
    programme = tmp_path / "programme.yaml"
    programme.write_text(PROGRAMME)
    bag = tmp_path / "run"
    # measurement blocks, as a campaign streams them (per-sample messages at this pace lose
    # samples beside another test worker; RESULTS.md)
    sim = ros.add(SimulatorNode, airspeed=0.0, airspeed_ramp_rate=40.0, rate_factor=3.0,
                  wait_for_subscribers=2, publish_samples=False)
    analyzer = ros.add(AnalyzerNode, use_sim_time=True, input="blocks")
    recorder = ros.add(RecorderNode, use_sim_time=True, output=str(bag),
                       topics=[itf.MEASUREMENT_BLOCKS, itf.POINTS, itf.FLUTTER,
                               itf.PROGRAMME_STATUS],
                       discovery_period=0.1)
    ros.add(ExcitationNode, use_sim_time=True, programme_file=str(programme), stop_at_end=True)
    ros.wait_for(lambda: sim.rig.finished, "the end of the run")
    ros.wait_for(lambda: analyzer.points_published == 3, "the analyzer's three points")
    ros.wait_for(lambda: recorder.count(itf.POINTS) == 3 and recorder.count(itf.FLUTTER) == 3
                 and recorder.count(itf.MEASUREMENT_BLOCKS) >= sim.blocks_published,
                 "the recorder to write the points, predictions and blocks")
    assert analyzer.stream.rolling.gaps == 0
    ros.remove(recorder)

    live_points = _statuses(bag, itf.POINTS)
    live_flutter = _statuses(bag, itf.FLUTTER)
    assert [p["airspeed_m_s"] for p in live_points] == ["15", "18", "21"]
    assert all(p["motion"] == "decaying" and int(p["modes"]) >= 2 for p in live_points), live_points
    assert live_flutter[-1]["points"] == "3" and live_flutter[-1]["zw.speed_m_s"], (live_flutter[-1], live_points)
    assert 20.0 < float(live_flutter[-1]["zw.speed_m_s"]) < 32.0
    assert live_flutter[0]["zw.confidence"] == "none"     # one point: refuses to predict

    offline = analyze_bag(bag)
    assert offline["points"] == live_points
    assert offline["flutter"] == live_flutter
