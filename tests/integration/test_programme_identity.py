"""A rig obeys its own programme (issue 27): commands carry the programme they belong to
(``header.frame_id`` ``blade_root;programme=<id>``); a simulator bound to one
(``programme_id``) ignores and counts another programme's, and still takes an operator's
(which carry none). A programme that starts "now" waits for the rig's clock and sends no late
command; the ``airspeed`` parameter follows the setpoint in force."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from trajectory_msgs.msg import JointTrajectory

from blade_excitation.ros.excitation import ExcitationNode
from blade_sim import wire
from blade_sim.rig import Command
from blade_sim.ros import interfaces as itf
from blade_sim.ros.simulator import SimulatorNode

SECOND = 1_000_000_000


def test_a_rig_bound_to_its_programme_ignores_and_counts_another_programmes_commands(ros):
    sim = ros.add(SimulatorNode, airspeed=10.0, airspeed_ramp_rate=20.0, programme_id="mine")
    probe = ros.probe(sim_time=False)
    pub = probe.create_publisher(JointTrajectory, itf.EXCITATION_COMMAND, itf.COMMAND_QOS)
    ros.wait_for(lambda: pub.get_subscription_count() >= 1, "the simulator to subscribe")
    ros.wait_for_sim_time(sim, 0.2)

    def send(speed: float, programme: str) -> int:
        stamp = sim.rig.stamp_ns + SECOND // 2
        pub.publish(wire.command_message(Command(itf.AIRSPEED_JOINT, speed, stamp), programme))
        return stamp

    stamp = send(30.0, "theirs")
    ros.wait_for(lambda: sim.foreign_commands == 1, "the other programme's command")
    ros.wait_for(lambda: sim.rig.stamp_ns > stamp, "the rig past that command's stamp")
    assert sim.rig.tunnel.setpoint == 10.0                 # not obeyed
    send(14.0, "mine")
    ros.wait_for(lambda: sim.rig.tunnel.setpoint == 14.0, "its own programme's setpoint")
    assert sim.get_parameter("airspeed").value == 14.0     # the parameter tells the truth
    send(16.0, "")                                         # an operator's, by hand
    ros.wait_for(lambda: sim.rig.tunnel.setpoint == 16.0, "the operator's setpoint")
    assert sim.get_parameter("airspeed").value == 16.0
    assert sim.foreign_commands == 1 and sim.rejected_messages == 0
    assert sim.rig.late_commands == 0


def test_an_unbound_rig_obeys_every_programme(ros):
    sim = ros.add(SimulatorNode, airspeed=10.0, airspeed_ramp_rate=20.0)
    probe = ros.probe(sim_time=False)
    pub = probe.create_publisher(JointTrajectory, itf.EXCITATION_COMMAND, itf.COMMAND_QOS)
    ros.wait_for(lambda: pub.get_subscription_count() >= 1, "the simulator to subscribe")
    ros.wait_for_sim_time(sim, 0.2)
    stamp = sim.rig.stamp_ns + SECOND // 2
    pub.publish(wire.command_message(Command(itf.AIRSPEED_JOINT, 13.0, stamp), "anyone"))
    ros.wait_for(lambda: sim.rig.tunnel.setpoint == 13.0, "the setpoint")
    assert sim.foreign_commands == 0


def test_a_programme_that_starts_now_waits_for_the_rigs_clock_and_is_not_late(ros, tmp_path):
    """The excitation node starts while the rig already runs in real time: its programme
    starts a moment after the rig's time it has heard, and no command arrives late (it used to
    stamp its first setpoint at its own clock's 0 or at the reading itself: late)."""
    programme = tmp_path / "now.yaml"
    programme.write_text("points:\n  - {airspeed: 12.0, dwell: 1.0, excitation: "
                         "{type: pluck, amplitude: 0.01, start: 0.2}}\n")
    sim = ros.add(SimulatorNode, airspeed=10.0, airspeed_ramp_rate=20.0)
    probe = ros.probe(sim_time=False)
    commands: list[dict[str, str]] = []

    def on_event(msg: DiagnosticArray) -> None:
        commands.extend({kv.key: kv.value for kv in s.values} for s in msg.status
                        if s.name == itf.EVENT_NAMES["command"])

    probe.create_subscription(DiagnosticArray, itf.EVENTS, on_event, itf.EVENT_QOS)
    ros.wait_for_sim_time(sim, 0.5)
    excitation = ros.add(ExcitationNode, use_sim_time=True, programme_file=str(programme),
                         wait_for_subscribers=1)
    ros.wait_for(lambda: sim.rig.tunnel.setpoint == 12.0, "the programme's setpoint")
    ros.wait_for(lambda: any(c.get("command") == itf.PLUCK_JOINT for c in commands),
                 "the programme's pluck")
    assert sim.rig.late_commands == 0, commands
    assert all(c["late"] == "false" for c in commands), commands
    assert sim.get_parameter("airspeed").value == 12.0
    assert excitation.programme_id.startswith("now-")     # the file's name and hash
