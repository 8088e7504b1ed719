"""The nodes driven by the upstream ROS 2 Jazzy command line, as a ROS 2 user drives them.

A scratch venv holds a normal (non-editable) install of the project and the `ros2` tools from
``../shared/ros2cli-jazzy``; every command runs from the repository root, where a checkout must
not shadow the install. This is the README's "ROS 2 nodes" section, command for command.
"""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess

import pytest

from procs import alive, children
from waiting import FAILSAFE, wait_until
from ros2cli import REPO, ROS2CLI, Ros2, make_ros2_venv

pytestmark = [pytest.mark.timeout(1200),
              pytest.mark.xdist_group("ros2cli"),   # one worker builds the scratch venv, once
              pytest.mark.skipif(not ROS2CLI.is_dir(), reason=f"the upstream ros2 command line "
                                 f"is not here ({ROS2CLI} is absent: a user's clone has no "
                                 "../shared); these tests need it")]


@pytest.fixture(scope="module")
def ros2(tmp_path_factory) -> Ros2:
    tools = make_ros2_venv(tmp_path_factory.mktemp("ros2cli"))
    try:
        yield tools
    finally:
        tools.run("daemon", "stop", timeout=30)


def _numba_caches() -> dict[str, float]:
    """The compiled-kernel caches inside the checkout (a node that imported the checkout would
    write them there)."""
    return {str(p): p.stat().st_mtime for p in REPO.glob("blade_*/**/*.nbi")}


def _read_available(proc, lines: list[str]) -> str:
    """What ``proc`` has printed so far (read without blocking), appended to ``lines``."""
    import fcntl

    stream = proc.stdout
    flags = fcntl.fcntl(stream, fcntl.F_GETFL)
    fcntl.fcntl(stream, fcntl.F_SETFL, flags | os.O_NONBLOCK)
    try:
        chunk = stream.read()
    except (BlockingIOError, TypeError):
        chunk = None
    if chunk:
        lines.append(chunk)
    return "".join(lines)


def _stderr_line(result) -> str:
    lines = [line for line in (result.stderr + result.stdout).splitlines()
             if "error:" in line]
    return lines[0] if lines else ""


def test_packages_and_executables(ros2):
    assert ros2.run("pkg", "executables", "blade_sim", check=True).stdout.split() == [
        "blade_sim", "simulator"]
    listed = ros2.run("pkg", "executables", "blade_analysis", check=True).stdout
    assert {"analyzer", "recorder", "replay"} <= set(listed.split())
    assert "blade_excitation excitation" in ros2.run("pkg", "executables", "blade_excitation",
                                                     check=True).stdout


@pytest.mark.parametrize("argument, why", [
    ("airspeed:=200.0", "out of range"),
    ("airspeed:=15", "of type 'INTEGER', expecting type 'DOUBLE'"),
    ("airspeed:=nan", "out of range"),
    ("air_speed:=15.0", "unknown parameter air_speed"),
    ("use_sim_time:=true", "the simulator owns time"),
    ("blade_file:=no_such_blade.yaml", "cannot read"),
])
def test_bad_startup_parameters_give_one_line_and_status_2(ros2, argument, why):
    result = ros2.run("run", "blade_sim", "simulator", "--ros-args", "-p", argument)
    assert result.returncode == 2, result
    assert "Traceback" not in result.stderr + result.stdout
    line = _stderr_line(result)
    assert line.startswith("simulator: error:") and why in line, (line, result.stderr)


def test_help_and_bad_arguments(ros2):
    for package, executable in (("blade_sim", "simulator"), ("blade_excitation", "excitation"),
                                ("blade_analysis", "analyzer"), ("blade_analysis", "recorder"),
                                ("blade_analysis", "replay")):
        result = ros2.run("run", package, executable, "--help")
        assert result.returncode == 0 and "Traceback" not in result.stderr, result
        assert f"usage: ros2 run {package} {executable}" in result.stdout
        assert "parameters:" in result.stdout
    assert "airspeed = 0.0 (float, 0 … 89.3064, live)" in ros2.run(
        "run", "blade_sim", "simulator", "--help").stdout
    excitation = ros2.run("run", "blade_excitation", "excitation", "--ros-args", "-p",
                          "frequencies:=[]")
    assert excitation.returncode == 2 and _stderr_line(excitation).startswith("excitation: error:")


def test_a_running_rig_through_the_ros2_command_line(ros2, tmp_path):
    before = _numba_caches()
    sim = ros2.start("run", "blade_sim", "simulator", "--ros-args", "-p", "airspeed:=12.0")
    try:
        wait_until(lambda: "/simulator" in ros2.run("node", "list").stdout,
                   "the simulator in `ros2 node list`", period=0.3)
        info = ros2.run("node", "info", "/simulator", check=True).stdout
        for topic in ("/blade/measurements: sensor_msgs/msg/JointState",
                      "/blade/measurement_blocks: std_msgs/msg/Float64MultiArray",
                      "/blade/events: diagnostic_msgs/msg/DiagnosticArray",
                      "/clock: rosgraph_msgs/msg/Clock",
                      "/excitation/command: trajectory_msgs/msg/JointTrajectory",
                      "/tunnel/airspeed_setpoint: std_msgs/msg/Float64"):
            assert topic in info, info
        # `ros2 topic hz` with its default (sensor-data) QoS receives the samples and reports
        # a rate (what rate: benchmarks/bench_ros2_cli.py measures it; a test asserts no rate)
        hz = ros2.start("topic", "hz", "/blade/measurements", "--window", "200")
        hz_lines: list[str] = []
        try:
            wait_until(lambda: "average rate" in _read_available(hz, hz_lines),
                       "`ros2 topic hz` to report a rate", progress=lambda: "".join(hz_lines))
        finally:
            Ros2.stop(hz)
        echo = ros2.run("topic", "echo", "--once", "/tunnel/airspeed", check=True).stdout
        assert "data: 12.0" in echo
        # an operator's setpoint with `ros2 topic pub`'s default QoS, and the parameter follows
        ros2.run("topic", "pub", "--once", "/tunnel/airspeed_setpoint", "std_msgs/msg/Float64",
                 "{data: 14.0}", check=True)
        wait_until(lambda: "14.0" in ros2.run("param", "get", "/simulator", "airspeed").stdout,
                   "the airspeed parameter to follow the setpoint", period=0.3)
        refused = ros2.run("param", "set", "/simulator", "airspeed", "100.0")
        refused = refused.stdout + refused.stderr
        assert "Setting parameter failed" in refused and "out of range" in refused
        typo = ros2.run("param", "set", "/simulator", "air_speed", "10.0")
        assert "Setting parameter failed" in typo.stdout + typo.stderr
        described = ros2.run("param", "describe", "/simulator", "airspeed", check=True).stdout
        assert "Min value: 0.0" in described and "Max value: 89.3064" in described
        dumped = ros2.run("param", "dump", "/simulator", check=True).stdout
        assert "airspeed: 14.0" in dumped and "rate_factor: 1.0" in dumped
        loaded = tmp_path / "live.yaml"
        loaded.write_text("/simulator:\n  ros__parameters:\n    setting_angle: 0.05\n")
        ros2.run("param", "load", "/simulator", str(loaded), check=True)
        assert "0.05" in ros2.run("param", "get", "/simulator", "setting_angle").stdout
        services = ros2.run("service", "list", check=True).stdout
        assert "/simulator/set_parameters" in services
        # a stamped command by hand (a pluck at t = 0: late, so applied at once and reported),
        # and the rig's events with their history
        ros2.run("topic", "pub", "--once", "--qos-durability", "transient_local",
                 "/excitation/command", "trajectory_msgs/msg/JointTrajectory",
                 "{joint_names: [root_pluck], points: [{positions: [0.0175]}]}", check=True)
        events = ros2.start("topic", "echo", "/blade/events")
        lines: list[str] = []
        try:
            wait_until(lambda: "value: root_pluck" in _read_available(events, lines)
                       and "blade_sim: configuration" in "".join(lines),
                       "the configuration and the pluck on /blade/events",
                       progress=lambda: "".join(lines)[-2000:])
        finally:
            Ros2.stop(events)
    finally:
        assert Ros2.stop(sim) == 0
    assert _numba_caches() == before     # nothing of the checkout was imported or compiled


@pytest.mark.parametrize("when", ["up", "still importing"])
def test_sigterm_to_ros2_run_does_not_orphan_the_node(ros2, when):
    """Also when `ros2 run` dies before the node has asked for a parent-death signal (it is
    still importing): the launcher names `ros2 run` as the parent at once, and the node ends
    itself when it finds that parent gone. (An orphan here once fed the next tests of its
    worker's domain: a graph listing from the daemon said "up" for a node still importing.)"""
    run = ros2.start("run", "blade_sim", "simulator")
    try:
        wait_until(lambda: children(run.pid), "the node under `ros2 run`")
        node = children(run.pid)[0]
        if when == "up":
            wait_until(lambda: "/simulator" in ros2.run("node", "list").stdout,
                       "the node to be up", period=0.3)
        os.kill(run.pid, signal.SIGTERM)           # to ros2 run only, not its process group
        wait_until(lambda: not alive(node), "the node to follow its parent")
    finally:
        Ros2.stop(run, signal.SIGKILL)


def test_a_namespace_moves_the_whole_rig_and_late_subscribers_get_the_results(ros2, tmp_path):
    programme = tmp_path / "programme.yaml"
    programme.write_text("points:\n"
                         "  - {airspeed: 15.0, dwell: 1.5, excitation: {type: pluck, "
                         "amplitude: 0.0175, start: 0.3}}\n")
    ns = ["-r", "__ns:=/rig7"]                 # the rig's clock follows: /rig7/clock
    nodes = [ros2.start("run", "blade_sim", "simulator", "--ros-args", *ns, "-p",
                        "airspeed:=15.0", "-p", "airspeed_ramp_rate:=10.0", "-p",
                        "rate_factor:=3.0", "-p", "wait_for_horizon:=true", "-p",
                        "wait_for_subscribers:=1", "-p", "publish_samples:=false"),
             ros2.start("run", "blade_analysis", "analyzer", "--ros-args", *ns, "-p",
                        "input:=blocks", "-p", "min_dwell:=0.5"),
             ros2.start("run", "blade_excitation", "excitation", "--ros-args", *ns, "-p",
                        f"programme_file:={programme}", "-p", "stop_at_end:=true", "-p",
                        "start_time:=0.0", "-p", "wait_for_subscribers:=1")]
    try:
        wait_until(lambda: {"/rig7/blade/measurement_blocks", "/rig7/analysis/points",
                            "/rig7/excitation/command"} <= set(ros2.run(
                                "topic", "list").stdout.split()), "the rig's topics", period=0.3)
        topics = ros2.run("topic", "list").stdout.split()
        assert "/blade/measurement_blocks" not in topics and "/rig7/clock" in topics
        assert "/clock" not in topics, topics
        # the point, once published (an echo --once waits for it); and a subscriber that
        # starts after that still gets it (transient local)
        first = ros2.run("topic", "echo", "--once", "/rig7/analysis/points", timeout=FAILSAFE)
        assert first.returncode == 0, first
        point = ros2.run("topic", "echo", "--once", "/rig7/analysis/points", timeout=FAILSAFE)
        assert point.returncode == 0 and "airspeed_m_s" in point.stdout, point
        # the 15 m/s point (its mean airspeed over the plateau: a few samples of the final
        # ramp-down within the airspeed tolerance can move it by 0.01 m/s)
        found = re.search(r"key: airspeed_m_s\s+value: '([0-9.]+)'", point.stdout)
        assert found and abs(float(found.group(1)) - 15.0) <= 0.05, point.stdout
        assert "decaying" in point.stdout
    finally:
        for node in nodes:
            Ros2.stop(node)


def test_replay_exits_when_the_bag_is_played(ros2, tmp_path):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from blade_analysis.bag import BagWriter, qos_record

    bag = tmp_path / "small"
    with BagWriter(bag) as writer:
        writer.add_topic("blade/measurements", "sensor_msgs/msg/JointState", [qos_record()])
        for k in range(1, 501):
            msg = JointState(name=["root_pitch"], position=[math.sin(k / 10)], velocity=[0.0],
                             effort=[0.0])
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 10**9)
            writer.write("blade/measurements", k * 1_000_000, serialize_message(msg))
    result = ros2.run("run", "blade_analysis", "replay", "--ros-args", "-p", f"bag:={bag}",
                      timeout=FAILSAFE)         # (a failsafe: it exits by itself, in seconds)
    assert result.returncode == 0, result
    assert "replay finished: 500 messages" in result.stdout + result.stderr


def test_a_campaign_is_refused_beside_a_simulator_a_colleague_left_running(ros2, tmp_path):
    """Issue 27's case: `ros2 run blade_sim simulator -p airspeed:=20.0` in the root namespace
    of the domain; `blade-tunnel run` refuses to start beside it, naming it (it used to obey
    the campaign's commands and corrupt the run), and runs with --namespace."""
    campaign = tmp_path / "beside.yaml"
    campaign.write_text("campaign: Beside a stray\nblade: model_II\naerodynamics: {stall: false}\n"
                        "rate_factor: 3.0\ntunnel: {ramp_rate: 20.0}\ntheory: none\n"
                        "points:\n  - airspeed: 15\n    dwell: 1.0\n")
    stray = ros2.start("run", "blade_sim", "simulator", "--ros-args", "-p", "airspeed:=20.0")
    tool = str(ros2.venv / "bin" / "blade-tunnel")
    try:
        wait_until(lambda: "/blade/measurement_blocks" in ros2.run("topic", "list").stdout,
                   "the stray simulator's topics", period=0.3)
        refused = subprocess.run([tool, "run", str(campaign), "--output", str(tmp_path / "a"),
                                  "--quiet", "--no-plots"], env=ros2.env, cwd=tmp_path,
                                 capture_output=True, text=True, timeout=FAILSAFE)
        pids = children(stray.pid)
        isolated = subprocess.run([tool, "run", str(campaign), "--output", str(tmp_path / "b"),
                                   "--quiet", "--no-plots", "--namespace", "bench2"],
                                  env=ros2.env, cwd=tmp_path, capture_output=True, text=True,
                                  timeout=FAILSAFE)
    finally:
        Ros2.stop(stray)
    assert refused.returncode == 2, refused
    line = _stderr_line(refused)
    assert "another node (/simulator, pid " in line and "in ROS domain" in line, refused
    assert any(f"pid {pid})" in line for pid in pids), (line, pids)
    assert not (tmp_path / "a").exists()
    assert isolated.returncode == 0, isolated
