"""The nodes as real processes talking over DDS on loopback; clean exit on SIGINT/SIGTERM.

Also checks what a normal install puts where `ros2 run` looks, in a scratch venv.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from blade_sim.ros import interfaces as itf
from waiting import FAILSAFE, wait_until

pytestmark = pytest.mark.timeout(600)
REPO = Path(__file__).resolve().parents[2]


def _start(module: str, *ros_args: str, executable: list[str] | None = None) -> subprocess.Popen:
    cmd = executable or [sys.executable, "-P", "-m", module]   # -P: the installed package
    return subprocess.Popen([*cmd, "--ros-args", "--log-level", "warn", *ros_args],
                            env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


def _stop(procs: list[subprocess.Popen], sig: int) -> list[int]:
    for p in procs:
        if p.poll() is None:
            p.send_signal(sig)
    codes = []
    for p in procs:
        try:
            codes.append(p.wait(timeout=FAILSAFE))   # a failsafe: a clean exit takes ~1 s
        except subprocess.TimeoutExpired:
            p.kill()
            codes.append(-9)
    return codes


#: What faulthandler prints when run_node's teardown watchdog fires (rclpy's destroy_node
#: blocked; the process then exits with 1 after 60 s instead of hanging).
WATCHDOG_BANNER = "Timeout (0:01:00)!"


def _clean_exits(codes: list[int], outputs: list[str]) -> bool:
    """All 0, except a documented watchdog exit (status 1 with its banner), which only warns."""
    import warnings

    for code, out in zip(codes, outputs):
        if code == 1 and WATCHDOG_BANNER in out:
            warnings.warn("a node's teardown blocked inside rclpy; the watchdog ended it",
                          stacklevel=2)
        elif code != 0:
            return False
    return True


def _listen(predicate, what: str, procs: list[subprocess.Popen],
            failsafe: float | None = None) -> tuple[list, list]:
    """A probe's samples and metrics, spun until ``predicate(samples, metrics)`` holds; after
    the failsafe, fail naming ``what`` and the processes' states."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(os.environ["ROS_DOMAIN_ID"]),
               signal_handler_options=SignalHandlerOptions.NO)
    ex = SingleThreadedExecutor(context=ctx)
    node = Node("e2e_probe", context=ctx)
    samples, metrics = [], []
    node.create_subscription(JointState, itf.MEASUREMENTS, samples.append, itf.MEASUREMENT_QOS)
    node.create_subscription(DiagnosticArray, itf.METRICS, metrics.append, itf.STATUS_QOS)
    ex.add_node(node)

    def heard() -> bool:
        ex.spin_once(timeout_sec=0.05)
        return bool(predicate(samples, metrics))

    try:
        wait_until(heard, what, failsafe=failsafe, period=0.0,
                   progress=lambda: f"{len(samples)} samples, {len(metrics)} metrics; "
                                    f"processes' status {[p.poll() for p in procs]}")
    finally:
        ex.shutdown(timeout_sec=2.0)  # first: releases the handles its iterator holds
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return samples, metrics


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_three_node_processes_over_dds(sig):
    procs = [
        _start("blade_sim.ros.simulator", "-p", "airspeed:=15.0", "-p",
               "initial_root_pitch:=0.0175"),
        _start("blade_excitation.ros.excitation", "-p", "type:=sine", "-p", "amplitude:=0.005",
               "-p", "frequency:=4.3"),
        _start("blade_analysis.ros.analyzer", "-p", "window:=1.0", "-p", "update_period:=0.5"),
    ]
    try:
        samples, metrics = _listen(lambda s, m: len(m) >= 2 and len(s) > 500,
                                   "500 samples and two analyzer updates", procs)
        names = {s.name for s in metrics[-1].status}
        assert "blade_analysis: root_pitch" in names
    finally:
        codes = _stop(procs, sig)
    outputs = [p.stdout.read() for p in procs]
    assert _clean_exits(codes, outputs), (codes, outputs)


def test_install_layout_and_ros2_run_launcher(tmp_path):
    """A normal install into a scratch venv puts the marker, package.xml and launchers in place;
    the launcher (what `ros2 run` executes) runs the node without an activated venv."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    site = next((venv / "lib").glob("python3*/site-packages"))
    # reuse this environment's dependencies (rclpy ...) through a site hook
    here = next(p for p in map(Path, sys.path) if (p / "rclpy").is_dir())
    (site / "_outer_site.pth").write_text(f"import site; site.addsitedir({str(here)!r})\n")
    # --ignore-installed: without it pip uninstalls this environment's copy first
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--ignore-installed", "--prefix", str(venv), str(REPO)], check=True,
                   env={**os.environ, "PIP_NO_WARN_SCRIPT_LOCATION": "1"})
    for pkg, exe in (("blade_sim", "simulator"), ("blade_excitation", "excitation"),
                     ("blade_analysis", "analyzer")):
        assert (venv / "share/ament_index/resource_index/packages" / pkg).is_file()
        assert (venv / "share" / pkg / "package.xml").read_text().count(f"<name>{pkg}</name>") == 1
        launcher = venv / "lib" / pkg / exe
        assert os.access(launcher, os.X_OK), launcher
        assert (venv / "bin" / f"blade-{exe}").is_file()
    env = {k: v for k, v in os.environ.items()
           if k not in ("VIRTUAL_ENV", "_ROS_WHEELS_BOOTSTRAP_COMPLETE")}
    env["PATH"] = "/usr/bin:/bin"
    proc = subprocess.Popen([str(venv / "lib/blade_sim/simulator"), "--ros-args", "-p",
                             "airspeed:=10.0"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:   # (the first start in a new install compiles the kernel: ~25 s, more under load)
        _listen(lambda s, m: len(s) > 100, "100 samples from the launcher's simulator",
                [proc], failsafe=3 * FAILSAFE)
    finally:
        code = _stop([proc], signal.SIGINT)[0]
    output = proc.stdout.read()
    assert "compiling the single-trajectory kernel" in output, output   # it said so
    assert _clean_exits([code], [output]), (code, output)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL],
                         ids=["SIGINT", "SIGTERM", "SIGKILL"])
def test_recorder_process_keeps_the_data(tmp_path, sig):
    """SIGINT/SIGTERM: a complete bag. SIGKILL: `blade-tunnel bag recover` gives back what hit
    the disk, on an unbroken sample grid."""
    import numpy as np

    from blade_analysis.bag import BagError, bag_info, read_measurements
    from blade_tunnel.cli import main as cli

    bag = tmp_path / "bag"
    sim = _start("blade_sim.ros.simulator", "-p", "airspeed:=12.0", "-p", "rate_factor:=2.0")
    rec = _start("blade_analysis.ros.recorder", "-p", f"output:={bag}", "-p",
                 "topics:=['/blade/measurements']")
    def written() -> int:
        files = list(bag.glob("*.mcap"))
        return files[0].stat().st_size if files else 0

    try:     # until some chunks are on disk (> 1 MiB)
        wait_until(lambda: written() > 2_500_000 or rec.poll() is not None,
                   "2.5 MB of bag on disk", progress=lambda: f"{written()} bytes")
        assert rec.poll() is None, rec.stdout.read()
        code = _stop([rec], sig)[0]
    finally:
        _stop([sim], signal.SIGINT)
    if sig == signal.SIGKILL:
        assert code == -9
        with pytest.raises(BagError):
            bag_info(bag)
        assert cli(["bag", "recover", str(bag), "--output", str(tmp_path / "recovered")]) == 0
        bag = tmp_path / "recovered"
    else:
        assert _clean_exits([code], [rec.stdout.read()]), code
        assert (bag / "metadata.yaml").is_file()
    data = read_measurements(bag)
    assert data.stamps.size > 2000
    assert np.all(np.diff(np.round(data.stamps * 1000).astype(int)) == 1)


INDEPENDENT_READER = r"""
import json, sqlite3, sys
from pathlib import Path
bag = Path(sys.argv[1])
out = {}
for f in bag.glob("*.mcap"):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(f, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        n, last, hashes = 0, None, {}
        for schema, channel, message, decoded in reader.iter_decoded_messages(topics=["/blade/measurements"]):
            n += 1
            last = [decoded.header.stamp.sec, decoded.header.stamp.nanosec, list(decoded.name)[:2]]
            hashes[channel.topic] = channel.metadata.get("topic_type_hash", "")
        out = {"count": n, "last": last, "hashes": hashes}
for f in bag.glob("*.db3"):
    con = sqlite3.connect(f)
    (n,) = con.execute("select count(*) from messages m join topics t on m.topic_id = t.id "
                       "where t.name = '/blade/measurements'").fetchone()
    out = {"count": n}
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def rosless_venv(tmp_path_factory):
    """A venv without ROS holding the independent reader mcap + mcap-ros2-support."""
    venv = tmp_path_factory.mktemp("rosless") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True,
                   env={k: v for k, v in os.environ.items()
                        if k not in ("LD_LIBRARY_PATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE")})
    clean = {k: v for k, v in os.environ.items()
             if k not in ("LD_LIBRARY_PATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE", "VIRTUAL_ENV")}
    subprocess.run([str(venv / "bin/python"), "-m", "pip", "install", "--quiet",
                    "mcap==1.6.0", "mcap-ros2-support==0.6.0"], check=True, env=clean)
    return venv, clean


@pytest.mark.parametrize("storage, stream", [("mcap", "samples"), ("sqlite3", "samples"),
                                             ("mcap", "blocks")])
def test_independent_readers_read_the_recorder_bag(tmp_path, rosless_venv, storage, stream):
    """Per-sample messages as recorded, or expanded by the recorder from the blocks (a fast
    campaign's stream): an independent mcap reader without ROS sees every sample as a stamped
    JointState on /blade/measurements, and the channel carries the rosbag2 type hash."""
    sys.path.insert(0, str(REPO / "tests" / "integration"))
    from ros_harness import RosHarness

    from blade_analysis.bag import read_measurements
    from blade_analysis.ros.recorder import RecorderNode
    from blade_sim.ros.simulator import SimulatorNode

    bag = tmp_path / "bag"
    h = RosHarness()
    try:
        blocks = stream == "blocks"
        sim = h.add(SimulatorNode, airspeed=12.0, rate_factor=2.0, wait_for_subscribers=1,
                    publish_samples=not blocks)
        rec = h.add(RecorderNode, use_sim_time=True, output=str(bag), storage=storage,
                    topics=[itf.MEASUREMENT_BLOCKS if blocks else itf.MEASUREMENTS],
                    discovery_period=0.1)
        h.wait_for_sim_time(sim, 2.0)
        h.pause(sim, (lambda: rec.count(itf.MEASUREMENT_BLOCKS) >= sim.blocks_published)
                if blocks else (lambda: rec.latest_sample_ns() >= sim.rig.stamp_ns))
        h.remove(rec)
    finally:
        h.close()
    ours = read_measurements(bag)
    venv, env = rosless_venv
    result = subprocess.run([str(venv / "bin/python"), "-c", INDEPENDENT_READER, str(bag)],
                            capture_output=True, text=True, env=env, check=True)
    theirs = __import__("json").loads(result.stdout)
    # (> 1000: of the 2000 samples published at 2x, a busy machine loses some in per-sample
    # mode, the documented limit; what this test checks is that both readers agree)
    assert theirs["count"] == ours.stamps.size > 1000
    if storage == "mcap":
        last = ours.stamps[-1]
        assert theirs["last"][0] + theirs["last"][1] * 1e-9 == pytest.approx(last, abs=1e-9)
        assert theirs["last"][2] == ours.channels[:2]
        assert theirs["hashes"]["/blade/measurements"].startswith("RIHS01_")


def test_bad_bags_give_a_clear_error_and_a_nonzero_exit(tmp_path):
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "metadata.yaml").write_text("not: [a bag")
    for cmd in ([sys.executable, "-P", "-m", "blade_tunnel.cli", "bag", "analyze", str(junk)],
                [sys.executable, "-P", "-m", "blade_tunnel.cli", "bag", "info",
                 str(tmp_path / "missing")],
                [sys.executable, "-P", "-m", "blade_analysis.ros.replay", "--ros-args", "-p",
                 f"bag:={junk}"]):
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=FAILSAFE)
        assert result.returncode == 2, result
        assert "error:" in result.stderr and "Traceback" not in result.stderr
