"""No orphan, ever (issue 28): SIGKILL of `blade-tunnel run` at a random moment, in one process
and with `--processes`, and of `blade-tunnel map` on a local Dask cluster, leaves no process
behind: the node processes, the analyzer's worker, multiprocessing's resource tracker and the
Dask workers all end with it (a parent-death signal, and a child whose
parent died while it was still starting ends itself: blade_sim/lifetime.py).

Every process of a run carries a token in its environment, so that one reparented to init (its
link to the runner gone) is still found. The test waits for them to end (a failsafe, no wall
time asserted); `BLADE_TUNNEL_KILLS` sets the kills per layout (3 here; the closing note of
issue 28 has 10 per layout, with the time each took).
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
import time
from pathlib import Path

import pytest

from waiting import FAILSAFE, deliberate_delay, wait_until

pytestmark = pytest.mark.timeout(1200)

KILLS = int(os.environ.get("BLADE_TUNNEL_KILLS", "3"))
TOKEN = "BLADE_TUNNEL_ORPHAN_TOKEN"
CAMPAIGN = """\
campaign: Killed on purpose
blade: model_II
aerodynamics: {stall: false}
rate_factor: 1.0
tunnel: {ramp_rate: 20.0}
theory: none
points:
  - airspeeds: [15, 18]
    dwell: 3.0
    excitation: {type: pluck, amplitude_deg: 1.0, start: 0.4}
"""


def _carrying(token: str) -> list[int]:
    """The live processes with ``token`` in their environment."""
    found = []
    needle = f"{TOKEN}={token}".encode()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if needle in (entry / "environ").read_bytes().split(b"\0"):
                if (entry / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z":
                    found.append(int(entry.name))
        except OSError:
            continue
    return found


def _describe(pids: list[int]) -> str:
    out = []
    for pid in pids:
        try:
            out.append(f"{pid}: " + Path(f"/proc/{pid}/cmdline").read_bytes()
                       .replace(b"\0", b" ").decode(errors="replace")[:100])
        except OSError:
            continue
    return "; ".join(out) or "none"


MAP = """\
map: killed on purpose
blade: model_II
overrides: {root.freeplay_half_width: 0.0131}
axes:
  airspeed: [9.5, 10.5, 11.5, 12.5]
  initial_root_pitch_deg: [1.0, 3.0]
duration: 300.0
settle: 1.0
channel: root_pitch
batch_size: 1
"""


def _command(layout: str, tmp_path: Path, k: int) -> list[str]:
    if layout == "map":
        path = tmp_path / "killed_map.yaml"
        path.write_text(MAP)
        return ["map", str(path), "--output", str(tmp_path / f"map{k}"), "--workers", "2"]
    path = tmp_path / "killed.yaml"
    path.write_text(CAMPAIGN)
    return ["run", str(path), "--output", str(tmp_path / f"run{k}"), "--quiet", "--no-plots",
            "--discovery-time", "0", *(["--processes"] if layout == "processes" else [])]


@pytest.mark.parametrize("layout", ["one process", "processes", "map"])
def test_sigkill_of_the_runner_at_random_moments_leaves_no_process(tmp_path, layout):
    """A campaign in one process (the analyzer's worker, the resource tracker), with
    --processes (the four node processes, their workers), and a map on a local Dask cluster
    (its worker processes)."""
    rng = random.Random()
    for k in range(KILLS):
        token = f"{os.getpid()}-{layout.replace(' ', '_')}-{k}"
        proc = subprocess.Popen(
            [sys.executable, "-P", "-m", "blade_tunnel.cli", *_command(layout, tmp_path, k)],
            env={**os.environ, TOKEN: token},
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            # a random moment after the runner has started its first child (a node process
            # still importing, or the analyzer's worker starting, or a running rig)
            wait_until(lambda: len(_carrying(token)) >= 2 or proc.poll() is not None,
                       "the runner's first child")
            deliberate_delay(rng.uniform(0.0, 4.0))
            before = _carrying(token)
            proc.kill()
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=FAILSAFE)
        killed_at = time.monotonic()
        wait_until(lambda: not _carrying(token), f"every process of run {k} ({layout}) to end "
                   "after SIGKILL of the runner",
                   progress=lambda: f"still alive: {_describe(_carrying(token))}")
        print(f"{layout}, kill {k}: {len(before)} processes, all gone "
              f"{time.monotonic() - killed_at:.1f} s after the kill")
