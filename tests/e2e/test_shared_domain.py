"""A campaign owns its rig in a shared ROS domain (issue 27), as `blade-tunnel run` processes
beside other nodes, as a lab would have them:

* beside a stray simulator in the root namespace, a campaign is refused before anything starts
  (exit 2, one line naming the node and its process, no run folder);
* three campaigns in their own namespaces (``--namespace``; one with ``--processes``) run side
  by side in that domain, each on its own clock, and each bag's measurement data are bit for
  bit, its points and predictions key for key, those of the same campaign run alone;
* a foreign node that appears in a campaign's namespace mid-run stops the run cleanly, the
  reason in its report; a node that only listens (a ``ros2 topic echo``) does not.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader
from std_msgs.msg import Float64

from blade_analysis.bag import TYPESTORE, bag_info, read_statuses
from blade_sim.interface import FLUTTER, MEASUREMENT_BLOCKS, POINTS, matches_topic
from blade_sim.ros.harness import RosHarness
from waiting import FAILSAFE

pytestmark = pytest.mark.timeout(900)

CAMPAIGN = """\
campaign: Shared domain check
blade: model_II
aerodynamics: {stall: false}
rate_factor: 3.0
tunnel: {ramp_rate: 20.0}
theory: none
points:
  - airspeeds: [15, 18]
    dwell: 2.5
    excitation: {type: pluck, amplitude_deg: 1.0, start: 0.4}
"""

LONG = """\
campaign: Long enough to be interrupted
blade: model_II
aerodynamics: {stall: false}
mode: real_time
tunnel: {ramp_rate: 20.0}
theory: none
points:
  - airspeed: 15
    dwell: 600
"""


def _campaign(path: Path, out: Path, *options: str) -> subprocess.Popen:
    """`blade-tunnel run` as a process; what it prints goes to ``<out>.log``."""
    log = open(f"{out}.log", "w", encoding="utf-8")
    proc = subprocess.Popen([sys.executable, "-P", "-m", "blade_tunnel.cli", "run", str(path),
                             "--output", str(out), "--quiet", "--no-plots", *options],
                            stdout=log, stderr=subprocess.STDOUT, text=True)
    proc.log_path = f"{out}.log"             # type: ignore[attr-defined]
    log.close()
    return proc


def _finish(ros: RosHarness, *procs: subprocess.Popen) -> list[tuple[int, str]]:
    """Wait for the processes to end, spinning this test's nodes meanwhile (a node of the test
    that listens must take its messages, as any listener does)."""
    try:
        ros.wait_for(lambda: all(p.poll() is not None for p in procs), "the campaigns to end",
                     failsafe=FAILSAFE * 2, progress=lambda: "still running: " + ", ".join(
                         str(p.args[6]) for p in procs if p.poll() is None))
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=FAILSAFE)
    return [(p.returncode, Path(p.log_path).read_text(encoding="utf-8")) for p in procs]


def _stray(*ros_args: str) -> subprocess.Popen:
    """`ros2 run blade_sim simulator` as a colleague left it running (the installed package)."""
    return subprocess.Popen([sys.executable, "-P", "-m", "blade_sim.ros.simulator", "--ros-args",
                             *ros_args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=FAILSAFE)


def _records(bag: Path) -> dict[str, list[bytes]]:
    """The raw CDR of the measurement blocks (and of the points and predictions), by relative
    topic."""
    out: dict[str, list[bytes]] = {MEASUREMENT_BLOCKS: [], POINTS: [], FLUTTER: []}
    with Reader(bag) as reader:
        for conn, _t, raw in reader.messages():
            for name in out:
                if matches_topic(conn.topic, name):
                    out[name].append(bytes(raw))
    return out


def _blocks(records: dict[str, list[bytes]]) -> list[np.ndarray]:
    msgtype = "std_msgs/msg/Float64MultiArray"
    return [np.array(TYPESTORE.deserialize_cdr(raw, msgtype).data)
            for raw in records[MEASUREMENT_BLOCKS]]


@pytest.fixture()
def ros():
    harness = RosHarness()
    try:
        yield harness
    finally:
        harness.close()


def test_a_campaign_beside_a_stray_simulator_is_refused_and_records_nothing(ros, tmp_path):
    path = tmp_path / "shared.yaml"
    path.write_text(CAMPAIGN)
    stray = _stray("-p", "airspeed:=20.0")
    try:
        probe = ros.probe(sim_time=False)
        ros.wait_for(lambda: probe.count_publishers("/blade/measurement_blocks") >= 1,
                     "the stray simulator to be in the ROS graph")
        [(status, out)] = _finish(ros, _campaign(path, tmp_path / "refused"))
    finally:
        _stop(stray)
    assert status == 2, out
    assert f"pid {stray.pid}) publishes /" in out and "another node (" in out, out
    assert "use --namespace or another ROS_DOMAIN_ID" in out and "Traceback" not in out, out
    assert not (tmp_path / "refused").is_dir()


def test_three_namespaced_campaigns_share_a_domain_each_as_if_alone(ros, tmp_path):
    path = tmp_path / "shared.yaml"
    path.write_text(CAMPAIGN)
    [(status, out)] = _finish(ros, _campaign(path, tmp_path / "solo", "--fast", "0"))
    assert status == 0, out
    solo = _records(tmp_path / "solo" / "bag")
    assert len(solo[MEASUREMENT_BLOCKS]) > 40 and len(solo[POINTS]) == 2
    stray = _stray("-p", "airspeed:=20.0")        # the colleague's, in the root namespace
    try:
        probe = ros.probe(sim_time=False)
        ros.wait_for(lambda: probe.count_publishers("/clock") >= 1,
                     "the stray simulator to be in the ROS graph")
        # a node that only listens to one of the rigs (as `ros2 topic echo` would)
        probe.create_subscription(Float64, "/rig1/tunnel/airspeed", lambda _m: None, 10)
        # (rig3 with each node in its own process: the namespace and the fully qualified
        # sections of its parameters.yaml reach every node process)
        runs = {f"rig{k}": _campaign(path, tmp_path / f"rig{k}", "--fast", "0", "--namespace",
                                     f"rig{k}", *(["--processes"] if k == 3 else []))
                for k in (1, 2, 3)}
        results = dict(zip(runs, _finish(ros, *runs.values())))
    finally:
        _stop(stray)
    for name, (status, out) in results.items():
        assert status == 0, (name, out)
        assert "clock reading" not in out and "ignored a command" not in out, (name, out)
        bag = tmp_path / name / "bag"
        topics = set(bag_info(bag)["topics"])
        assert topics and all(t.startswith(f"/{name}/") for t in topics), topics
        records = _records(bag)
        blocks, reference = _blocks(records), _blocks(solo)
        assert len(blocks) == len(reference) and all(
            np.array_equal(a.view(np.uint64), b.view(np.uint64))
            for a, b in zip(blocks, reference)), name
        # the results, key for key (their header stamps are the analyzer's clock when it
        # published, which in another process can be a tick later)
        for topic in (POINTS, FLUTTER):
            assert read_statuses(bag, topic) == read_statuses(tmp_path / "solo" / "bag",
                                                              topic), (name, topic)
        summary = json.loads((tmp_path / name / "summary.json").read_text())
        assert summary["run"]["namespace"] == f"/{name}"
        assert summary["run"]["late_commands"] == 0
    watched = json.loads((tmp_path / "rig1" / "summary.json").read_text())["run"]["watchers"]
    assert any("/rig1/tunnel/airspeed" in line for line in watched), watched


def test_a_foreign_node_appearing_mid_run_stops_it_cleanly(ros, tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text(LONG)
    run = _campaign(path, tmp_path / "run", "--namespace", "rigM")
    stray = None
    try:
        # on the campaign's own clock (a listener: it does not stop the run)
        watch = ros.probe("watch", sim_time=True, namespace="/rigM")
        ros.wait_for(lambda: watch.get_clock().now().nanoseconds > 1_000_000_000
                     or run.poll() is not None, "the campaign's rig to run for 1 s")
        assert run.poll() is None, Path(run.log_path).read_text()  # type: ignore[attr-defined]
        stray = _stray("-r", "__ns:=/rigM")
        [(status, out)] = _finish(ros, run)
    finally:
        _stop(run)
        if stray is not None:
            _stop(stray)
    assert status == 1, out
    # (its name, /rigM/simulator, unless DDS listed the endpoint before the node's name)
    assert f"pid {stray.pid}) publishes /rigM/" in out and "another node (" in out, out
    assert "Traceback" not in out, out
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["run"]["stopped_by"] == "foreign node", summary["run"]
    assert f"pid {stray.pid}" in summary["run"]["stop_reason"]
    report = (tmp_path / "run" / "report.md").read_text()
    assert "**Stopped early** (foreign node)" in report
    assert os.path.isdir(tmp_path / "run" / "bag")
