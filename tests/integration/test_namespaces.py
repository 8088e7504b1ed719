"""Two complete rigs (simulator, excitation, analyzer, recorder) on one domain, in /rig1 and
/rig2: a namespace moves every topic of a rig and its clock (/rigN/clock, with no remapping by
hand), so each rig runs its own programme on its own time and records only its own data."""

from __future__ import annotations

import numpy as np

from blade_analysis.bag import bag_info, read_measurements, read_statuses
from blade_analysis.ros.analyzer import AnalyzerNode
from blade_analysis.ros.recorder import RecorderNode
from blade_excitation.ros.excitation import ExcitationNode
from blade_sim.ros import interfaces as itf
from blade_sim.ros.simulator import SimulatorNode

SPEEDS = {"rig1": 12.0, "rig2": 16.0}


def test_two_rigs_in_two_namespaces_record_only_their_own_data(ros, tmp_path):
    rigs = {}
    excitations = {}
    for rig, speed in SPEEDS.items():
        programme = tmp_path / f"{rig}.yaml"
        programme.write_text(f"points:\n  - {{airspeed: {speed}, dwell: 2.0, excitation: "
                             "{type: pluck, amplitude: 0.0175, start: 0.3}}\n")
        where = {"namespace": f"/{rig}"}          # (its clock follows: /rigN/clock)
        recorder = ros.add(RecorderNode, **where, use_sim_time=True,
                           output=str(tmp_path / f"{rig}_bag"), discovery_period=0.1,
                           topics=[itf.MEASUREMENT_BLOCKS, itf.POINTS, itf.EVENTS,
                                   itf.PROGRAMME_STATUS, itf.EXCITATION_COMMAND])
        analyzer = ros.add(AnalyzerNode, **where, use_sim_time=True, input="blocks",
                           min_dwell=0.5)
        sim = ros.add(SimulatorNode, **where, airspeed=speed, rate_factor=3.0,
                      wait_for_horizon=True, wait_for_subscribers=2, publish_samples=False)
        excitation = ros.add(ExcitationNode, **where, use_sim_time=True,
                             programme_file=str(programme), start_time=0.0, stop_at_end=True,
                             wait_for_subscribers=2)
        rigs[rig] = (sim, analyzer, recorder)
        excitations[rig] = excitation
    assert sim.pub_clock.topic_name == f"/{rig}/clock"
    ros.wait_for(lambda: all(s.rig.finished for s, _, _ in rigs.values()), "both runs to end")
    ros.wait_for(lambda: all(a.points_published == 1 for _, a, _ in rigs.values()),
                 "each analyzer's point")
    for sim, analyzer, recorder in rigs.values():
        ros.wait_for(lambda r=recorder, s=sim: r.count(itf.MEASUREMENT_BLOCKS)
                     >= s.blocks_published, "the recorder to write every block")
        # its own rig's time: the rigs end at different times (ramps from 12 and 16 m/s)
        ros.wait_for(lambda a=analyzer, s=sim: a.get_clock().now().nanoseconds
                     == s.rig.stamp_ns, "the analyzer's clock to read its own rig's last time")
        ros.remove(recorder)
    # each excitation heard one clock only: its own rig's (no "a second /clock source?")
    assert all(e.clock_readings > 0 and e.clock_readings_ignored == 0
               for e in excitations.values())
    assert rigs["rig1"][0].rig.time == 2.0 + 12.0 / 2.0 and rigs["rig2"][0].rig.time == 10.0
    for rig, speed in SPEEDS.items():
        bag = tmp_path / f"{rig}_bag"
        topics = set(bag_info(bag)["topics"])
        assert topics and all(t.startswith(f"/{rig}/") for t in topics), topics
        assert f"/{rig}/blade/measurements" in topics          # the blocks, one per sample
        data = read_measurements(bag)
        assert data.stamps.size == rigs[rig][0].samples_published
        assert np.all(data.channel("airspeed") <= speed) and data.channel("airspeed")[0] == speed
        points = [keys for _message, keys in read_statuses(bag, itf.POINTS)]
        assert [float(p["airspeed_m_s"]) for p in points] == [speed]
