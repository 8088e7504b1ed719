"""The three nodes in one process (fresh context and domain id per test)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from blade_analysis.ros.analyzer import AnalyzerNode
from blade_excitation.ros.excitation import ExcitationNode
from blade_sim import BladeSystem, OperatingPoint, load_blade
from blade_sim.rig import Command
from blade_sim.ros import interfaces as itf
from blade_sim import wire
from blade_sim.ros.simulator import SimulatorNode
from blade_sim.stability import linear_modes



def _collect(probe, topic, msg_type, qos, store):
    probe.create_subscription(msg_type, topic, store.append, qos)
    return store


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_pluck_decays_at_the_linear_model_frequency(ros):
    """U = 15 m/s, φ_r(0) = 1°: 'decaying', at the linear torsion frequency within 2 %."""
    ros.add(SimulatorNode, airspeed=15.0, initial_root_pitch=math.radians(1.0))
    analyzer = ros.add(AnalyzerNode, use_sim_time=True)
    ros.wait_for(lambda: "root_pitch" in analyzer.latest, "the analyzer's first root_pitch metrics")
    metrics = analyzer.latest["root_pitch"]
    assert metrics["state"] == "decaying"
    modes = linear_modes(BladeSystem(load_blade("model_II"), OperatingPoint(airspeed=15.0, stall=False)))
    frequencies = modes.frequency[modes.oscillatory]
    measured = float(metrics["dominant_frequency_hz"])
    nearest = frequencies[np.argmin(np.abs(frequencies - measured))]
    assert measured == pytest.approx(nearest, rel=0.02)
    assert 17.0 < nearest < 20.0  # the first torsion mode dominates the root pitch


@pytest.mark.parametrize("root", ["linear", "freeplay"])
def test_above_flutter_growing_then_safety_event_without_nan(ros, root):
    """U = 27 m/s: the analyzer reports 'growing'; the simulator's interlock fires, no NaN —
    with the linear root spring and with a freeplay root (0.75° half-width)."""
    extra = {"freeplay_half_width": math.radians(0.75)} if root == "freeplay" else {}
    sim = ros.add(SimulatorNode, airspeed=27.0, initial_root_pitch=math.radians(0.05),
                  stall=False, **extra)
    ros.add(AnalyzerNode, use_sim_time=True, window=0.6, update_period=0.2)
    probe = ros.probe()
    samples, events, metrics = [], [], []
    _collect(probe, itf.MEASUREMENTS, JointState, itf.MEASUREMENT_QOS, samples)
    _collect(probe, itf.EVENTS, DiagnosticArray, itf.EVENT_QOS, events)
    _collect(probe, itf.METRICS, DiagnosticArray, itf.STATUS_QOS, metrics)

    def safety() -> list:
        return [s for m in events for s in m.status if s.name == itf.EVENT_NAMES["safety"]]

    def states() -> list:
        return [s.message for m in metrics for s in m.status
                if s.name == "blade_analysis: root_pitch"]

    ros.wait_for(safety, "the simulator's safety event")
    # the first window (0-0.6 s of sample time) holds the growth; with freeplay the rig trips
    # at 0.53 s, so later windows decay. Wait for that update, however late it arrives on a
    # busy machine (the analysis is driven by the stamps, not by when it runs).
    ros.wait_for(lambda: any(_stamp_ns(m) >= 600_000_000 for m in metrics),
                 "the analyzer's metrics of the window ending at t = 0.6 s")
    assert "growing" in states()
    event = safety()[0]
    assert event.level == event.ERROR and "divergence" in event.message
    assert sim.rig.trips == 1 and sim.rig.tunnel.setpoint == 0.0 and sim.rig.latched
    values = np.array([m.position for m in samples])
    assert np.all(np.isfinite(values))
    stamps = np.array([_stamp_ns(m) for m in samples])
    assert set(np.diff(stamps).tolist()) == {1_000_000}  # the grid survives the interlock


def test_sample_grid_is_exact_over_ten_seconds(ros):
    # at half real time, as every per-sample reader in the simulator's own process is tested:
    # at 2x one worker's quarter of a core (tools/slow_machine.sh) could not take 2000
    # messages a second and dropped some from its queue (the rig's grid was whole; the blocks
    # carry it at any pace: test_blocks.py)
    ros.add(SimulatorNode, airspeed=12.0, rate_factor=0.5)
    probe = ros.probe(sim_time=False)
    samples: list = []
    _collect(probe, itf.MEASUREMENTS, JointState, itf.MEASUREMENT_QOS, samples)
    ros.wait_for(lambda: len(samples) >= 10_000, "10 000 samples",
                 progress=lambda: f"{len(samples)} received; {ros.status()}")
    stamps = np.array([_stamp_ns(m) for m in samples[:10_000]])
    assert stamps[0] == 1_000_000  # the first sample after t = 0
    assert set(np.diff(stamps).tolist()) == {1_000_000}
    assert samples[0].header.frame_id == "blade_root"


def test_live_airspeed_parameter_and_rejection(ros):
    sim = ros.add(SimulatorNode, airspeed=10.0, airspeed_ramp_rate=4.0)
    probe = ros.probe(sim_time=False)
    speeds: list = []
    _collect(probe, itf.AIRSPEED, Float64, itf.STATUS_QOS, speeds)
    client = AsyncParameterClient(probe, "simulator")
    ros.wait_for(client.services_are_ready, "the simulator's parameter services")
    future = client.set_parameters([Parameter("airspeed", value=12.0)])
    ros.wait_for(future.done, "the answer to airspeed := 12")
    assert future.result().results[0].successful
    ros.wait_for(lambda: speeds and speeds[-1].data == 12.0, "the tunnel at 12 m/s")
    for bad in (100.0, 89.4, -1.0, float("nan"), float("inf")):
        future = client.set_parameters([Parameter("airspeed", value=bad)])
        ros.wait_for(future.done, f"the answer to airspeed := {bad}")
        result = future.result().results[0]
        assert not result.successful and result.reason, bad
    future = client.set_parameters([Parameter("air_speed", value=12.0)])   # a typo
    ros.wait_for(future.done, "the answer to air_speed := 12")
    result = future.result().results[0]
    assert not result.successful and "undeclared" in result.reason   # (rclpy does not name it)
    t = sim.rig.time
    ros.wait_for_sim_time(sim, t + 0.3)            # still running, state kept
    assert sim.rig.tunnel.setpoint == 12.0
    ros.wait_for(lambda: speeds[-1].data == 12.0 and len(speeds) > 3, "more airspeed readings")


def test_other_nodes_follow_the_clock_in_fast_mode(ros):
    """At 3x the other nodes' clocks follow /clock: once the rig stands still (paused), every
    node reads the rig's time. (How fast the rig runs is a benchmark's question.)"""
    sim = ros.add(SimulatorNode, airspeed=10.0, rate_factor=3.0)
    excitation = ros.add(ExcitationNode, use_sim_time=True)
    analyzer = ros.add(AnalyzerNode, use_sim_time=True)
    ros.wait_for_sim_time(sim, 1.5)
    sim.set_parameters([Parameter("rate_factor", value=1e-9)])   # the rig stands still

    def clocks() -> list[int]:
        return [node.get_clock().now().nanoseconds for node in (excitation, analyzer)]

    ros.wait_for(lambda: clocks() == [sim.rig.stamp_ns] * 2,
                 "the excitation's and the analyzer's clocks to read the rig's time",
                 progress=lambda: f"clocks {clocks()} ns, rig at {sim.rig.stamp_ns} ns")
    assert sim.rig.time >= 1.5


def test_real_time_pacing_catches_up_after_a_stall_and_reports_its_lag(ros):
    """The process stalls for 1.5 s (nothing runs): the real-time rig falls 1.5 s behind its
    pace, catches up to it afterwards (it does not start its pace afresh) and reports how far
    behind it was, in its pace and in the finished event; no sample is lost on the grid."""
    from diagnostic_msgs.msg import DiagnosticArray

    sim = ros.add(SimulatorNode, airspeed=12.0, rate_factor=1.0)
    probe = ros.probe(sim_time=False)
    samples: list = []
    events: list = []
    _collect(probe, itf.MEASUREMENT_BLOCKS, Float64MultiArray, itf.BLOCK_QOS, samples)
    _collect(probe, itf.EVENTS, DiagnosticArray, itf.EVENT_QOS, events)
    ros.wait_for_sim_time(sim, 0.5)
    ros.stall(1.5)
    ros.wait_for(lambda: sim.worst_lag >= 1.0, "the simulator to count its lag",
                 progress=lambda: f"pace {sim.pace()}")
    ros.wait_for(lambda: sim.lag < 0.05, "the simulator to catch up with its pace",
                 progress=lambda: f"pace {sim.pace()}")
    assert sim.pace()["worst_lag_s"] >= 1.0 and sim.pace()["requested"] == 1.0
    sim.rig.schedule(Command(itf.STOP_JOINT, 0.0))
    ros.wait_for(lambda: sim.rig.finished, "the end of the run")

    def finished() -> dict:
        return next(({kv.key: kv.value for kv in s.values} for m in events for s in m.status
                     if s.name == itf.EVENT_NAMES["finished"]), {})

    ros.wait_for(lambda: finished(), "the finished event")
    assert float(finished()["pace_worst_lag_s"]) >= 1.0
    assert float(finished()["pace_requested"]) == 1.0
    ros.wait_for(lambda: sum(wire.block_rows(b)[1].shape[0] for b in samples)
                 >= sim.samples_published, "every block")
    stamps = np.concatenate([wire.block_rows(b)[1][:, 0] for b in samples])
    assert np.all(np.diff(np.round(stamps * 1000).astype(int)) == 1)


def test_excitation_segments_drive_the_cam_exactly(ros):
    """A 4.3 Hz, 1° cam sine from the excitation node arrives in the RVDT channel."""
    ros.add(SimulatorNode, airspeed=10.0)
    ros.add(ExcitationNode, use_sim_time=True, type="sine", amplitude=math.radians(1.0),
            frequency=4.3, start=0.5)
    probe = ros.probe()
    samples: list = []
    _collect(probe, itf.MEASUREMENTS, JointState, itf.MEASUREMENT_QOS, samples)
    ros.wait_for(lambda: len(samples) >= 2500, "2 500 samples",
                 progress=lambda: f"{len(samples)} received; {ros.status()}")
    index = list(samples[0].name).index("cam_pitch")
    t = np.array([_stamp_ns(m) for m in samples]) * 1e-9
    cam = np.array([m.position[index] for m in samples])
    late = t > 1.2  # after the excitation node's first segment has arrived
    fitted = np.linalg.lstsq(np.column_stack([np.sin(2 * np.pi * 4.3 * t[late]),
                                              np.cos(2 * np.pi * 4.3 * t[late])]),
                             cam[late], rcond=None)
    amplitude = math.hypot(*fitted[0])
    assert amplitude == pytest.approx(math.radians(1.0), rel=1e-4)
    assert np.sqrt(fitted[1][0] / late.sum()) < 1e-7  # a pure sine: interpolation is exact


def test_programme_drives_the_tunnel(ros, tmp_path):
    programme = tmp_path / "programme.yaml"
    programme.write_text("points:\n"
                         "  - {airspeed: 8.0, dwell: 0.5}\n"
                         "  - {airspeed: 9.0, dwell: 0.5, excitation: {type: pluck, amplitude: 0.01}}\n")
    sim = ros.add(SimulatorNode, airspeed=0.0, airspeed_ramp_rate=40.0, rate_factor=2.0)
    excitation = ros.add(ExcitationNode, use_sim_time=True, programme_file=str(programme))
    ros.wait_for(lambda: sim.rig.tunnel.setpoint == 9.0, "the second point's setpoint")
    ros.wait_for(lambda: excitation.finished and sim.rig.tunnel.setpoint == 0.0,
                 "the end of the programme")


def test_malformed_commands_are_rejected_and_the_node_keeps_running(ros):
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    sim = ros.add(SimulatorNode, airspeed=10.0)
    probe = ros.probe()
    pub = probe.create_publisher(JointTrajectory, itf.EXCITATION_COMMAND, itf.COMMAND_QOS)
    ros.wait_for(lambda: pub.get_subscription_count() >= 1, "the simulator's command subscription")
    from builtin_interfaces.msg import Duration

    for names, positions in ((["cam_pitch"], [float("nan")]), (["wing_flap"], [0.1]),
                             (["root_pluck"], [float("inf")])):
        msg = JointTrajectory(joint_names=names,
                              points=[JointTrajectoryPoint(positions=positions)])
        pub.publish(msg)
    # points not increasing in time
    same_time = [JointTrajectoryPoint(positions=[0.01], time_from_start=Duration(sec=1)),
                 JointTrajectoryPoint(positions=[0.02], time_from_start=Duration(sec=1))]
    pub.publish(JointTrajectory(joint_names=["cam_pitch"], points=same_time))
    before = sim.samples_published
    ros.wait_for(lambda: sim.rejected_messages >= 4, "the simulator to refuse four messages")
    ros.wait_for_sim_time(sim, sim.rig.time + 0.3)
    assert sim.rig.trajectory(itf.CAM_JOINT).size == 0 and sim.rig.pending_commands == 0
    assert sim.samples_published > before


def test_excitation_rejects_out_of_limit_parameters_and_keeps_its_spec(ros):
    excitation = ros.add(ExcitationNode, use_sim_time=False, type="sine", amplitude=0.01,
                         frequency=4.3)
    probe = ros.probe(sim_time=False)
    client = AsyncParameterClient(probe, "excitation")
    ros.wait_for(client.services_are_ready, "the excitation's parameter services")
    for name, value, reason in (("amplitude", 0.2, "rig limit"), ("frequency", 600.0, "Nyquist"),
                                ("amplitude", float("nan"), "out of range"),
                                ("frequency", -1.0, "out of range")):
        future = client.set_parameters([Parameter(name, value=value)])
        ros.wait_for(future.done, f"the answer to {name} := {value}")
        result = future.result().results[0]
        assert not result.successful and reason in result.reason, (name, value, result.reason)
    assert (excitation.spec.amplitude, excitation.spec.frequency) == (0.01, 4.3)


def test_params_file_configures_the_nodes(tmp_path):
    from ros_harness import RosHarness

    params = tmp_path / "params.yaml"
    params.write_text("simulator:\n  ros__parameters:\n    airspeed: 17.5\n    modes: 3\n"
                      "    noise_angle: 1.0e-4\n    noise_seed: 7\n"
                      "analyzer:\n  ros__parameters:\n    window: 1.5\n")
    harness = RosHarness(["prog", "--ros-args", "--params-file", str(params)])
    try:
        sim = harness.add(SimulatorNode)
        analyzer = harness.add(AnalyzerNode)
        assert sim.rig.airspeed == 17.5 and sim.model.discretisation.modes == 3
        assert sim.get_parameter("noise_seed").value == 7
        assert analyzer.stream.rolling.capacity == 1500
    finally:
        harness.close()
