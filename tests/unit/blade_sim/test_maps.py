"""Maps on Dask (issue 18): the same table serially, on a local cluster of 2 workers and on a
cluster started by hand with `dask scheduler` / `dask worker`; a killed map resumes to the same
table; a failing batch is retried and reported, never dropped; bad map files are refused."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from blade_tunnel.maps import MapFileError, load_map, map_from_dict, read_results, run_map
from waiting import wait_until

pytestmark = pytest.mark.xdist_group("ros2cli")   # worker processes: not beside timing tests

ROOT = Path(__file__).resolve().parents[3]
SMALL = ROOT / "maps" / "test_small.yaml"
BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def serial_table(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    run = run_map(load_map(SMALL), out, workers=0, plots=False)
    assert run.complete and run.skipped == 0
    return read_results(out)


def test_the_small_map_has_the_freeplay_observation(serial_table):
    """φ_a = 1.5° read as the full gap, 10.5 m/s: φ_r(0) = 1° settles, 2° is a limit cycle
    (the paper's Fig. 8 observation), classified by the analyzer's classes."""
    rows = {(r["airspeed"], r["initial_root_pitch_deg"]): r for r in serial_table.to_pylist()}
    assert serial_table.num_rows == 9
    assert [r["trajectory"] for r in serial_table.to_pylist()] == list(range(9))
    assert rows[(10.5, 1.0)]["status"] == "static"
    assert rows[(10.5, 2.0)]["status"] == "lco" and rows[(10.5, 2.0)]["motion_class"] == "period-1"
    assert len(rows[(10.5, 2.0)]["section"]) > 5


def test_a_local_cluster_of_two_workers_gives_the_serial_table(serial_table, tmp_path):
    run = run_map(load_map(SMALL), tmp_path, workers=2, plots=True)
    assert run.complete and "2 worker processes" in run.workers
    assert read_results(tmp_path).equals(serial_table)
    assert (tmp_path / "bifurcation.png").stat().st_size > 1000
    assert (tmp_path / "regime_map.png").exists() and (tmp_path / "amplitude_map.png").exists()
    meta = json.loads((tmp_path / "metadata.json").read_text())
    assert meta["rows"] == 9 and meta["failed_batches"] == []


def _cli(*args, **kwargs):
    # -P: the installed package, whose numba cache the install warmed (a cold cache in the
    # source tree compiles for a minute, and the kill below waits for the first batch)
    return subprocess.Popen([sys.executable, "-P", "-m", "blade_tunnel.cli", "map", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=ROOT, **kwargs)


def test_a_killed_map_resumes_to_the_same_table(serial_table, tmp_path):
    proc = _cli(str(SMALL), "--output", str(tmp_path), "--workers", "0", "--no-plots")
    batches = tmp_path / "batches"
    wait_until(lambda: proc.poll() is not None
               or (batches.is_dir() and len(list(batches.glob("*.parquet"))) >= 1),
               "the map's first finished batch", period=0.05)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=30)
    done = len(list(batches.glob("*.parquet")))
    assert done >= 1
    again = _cli(str(SMALL), "--output", str(tmp_path), "--workers", "0", "--no-plots")
    out, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert read_results(tmp_path).equals(serial_table)
    if done < 5:                  # killed before the end: the restart skipped what was done
        assert f"({done} already done)" in out, out


def test_a_failing_batch_is_retried_and_reported(tmp_path):
    spec = map_from_dict({"blade": "model_II", "axes": {"airspeed": [8.0],
                                                      "root.pitch_stiffness": [5.0, -1.0]},
                          "duration": 0.5, "settle": 0.2, "retries": 1})
    run = run_map(spec, tmp_path, workers=0, plots=False)
    assert not run.complete and len(run.failed) == 1
    assert run.failed[0]["trajectories"] == [1] and "pitch_stiffness" in run.failed[0]["error"]
    assert read_results(tmp_path).num_rows == 1             # the good batch is kept
    meta = json.loads((tmp_path / "metadata.json").read_text())
    assert meta["failed_batches"][0]["batch"] == 1


@pytest.mark.parametrize("change,message", [
    ({"axes": {"airspeed": [8.0], "wobble": [1]}}, "not an axis"),
    ({"axes": {"airspeed": {"start": 1, "stop": 2}}}, "give num or step"),
    ({"axes": {"airspeed": [-3.0]}}, "≥ 0"),
    ({"duration": 1.0, "settle": 2.0}, "outside"),
    ({"colour": "red"}, "unknown keys"),
    ({"blade": "no_such_blade"}, "blade"),
])
def test_bad_map_files_are_refused(change, message):
    data = {"blade": "model_II", "axes": {"airspeed": [8.0]}, "duration": 1.0, **change}
    with pytest.raises(MapFileError, match=message):
        map_from_dict(data)


def test_the_map_runs_on_a_cluster_started_by_hand(serial_table, tmp_path):
    """`dask scheduler` and two `dask worker` processes on loopback, as a cluster runs them;
    the map through --scheduler gives the serial table."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "NUMBA_NUM_THREADS": "1", "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    scheduler_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1",
                               "--port", "0", "--no-dashboard", "--scheduler-file",
                               str(scheduler_file)], env=env, start_new_session=True,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        wait_until(scheduler_file.exists, "the dask scheduler's file")
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(BIN / "dask"), "worker", address, "--nthreads", "1", "--host",
                 "127.0.0.1", "--no-dashboard"], env=env, start_new_session=True,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        out_dir = tmp_path / "map"
        proc = _cli(str(SMALL), "--output", str(out_dir), "--scheduler", address, "--no-plots")
        out, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
        assert f"Dask scheduler {address}" in out
        assert read_results(out_dir).equals(serial_table)
    finally:
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path):
    spec = map_from_dict({"blade": "model_II", "axes": {"airspeed": [8.0]}, "duration": 0.5})
    with pytest.raises(MapFileError, match="cannot reach the Dask scheduler"):
        run_map(spec, tmp_path, scheduler="tcp://127.0.0.1:9", plots=False, connect_timeout=2.0)
