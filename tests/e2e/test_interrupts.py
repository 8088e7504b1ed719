"""A campaign interrupted by SIGINT or SIGTERM at a random moment, in one process and with
`--processes` (issue 17): the runner stops the excitation, ramps the tunnel down, closes the bag,
writes report.md and summary.json marked "interrupted at point k", exits 130 / 143 without a
traceback, and leaves no process behind (nodes, analyzer workers).

`blade-tunnel run` runs as a real process (`python -P -m blade_tunnel.cli`, the installed package),
as a user's Ctrl-C or a batch system's SIGTERM would find it.
"""

from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from blade_analysis.bag import bag_info, read_measurements
from procs import alive, descendants as _descendants
from waiting import FAILSAFE, deliberate_delay, wait_until

pytestmark = pytest.mark.timeout(900)

CAMPAIGN = """\
campaign: Interrupted on purpose
blade: model_II
aerodynamics: {stall: false}
rate_factor: 3.0
tunnel: {ramp_rate: 20.0}
safety: {twist_limit_deg: 20, on_abort: continue}
theory: none
points:
  - airspeeds: [15, 18, 21]
    dwell: 2.5
    excitation: {type: pluck, amplitude_deg: 1.0, start: 0.4}
"""


@pytest.mark.parametrize("processes", [False, True], ids=["one_process", "processes"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_an_interrupted_campaign_reports_and_leaves_nothing_behind(tmp_path, sig, processes):
    rng = random.Random(f"{sig.name}-{processes}-{os.environ.get('BLADE_TUNNEL_INTERRUPT_SEED', '0')}")
    point = rng.randint(1, 3)                      # interrupted during this point …
    # … this many wall seconds after it began (at most 1.5 s of the 2.5 s point at 3x)
    delay = rng.uniform(0.0, 0.5)
    path = tmp_path / "campaign.yaml"
    path.write_text(CAMPAIGN)
    out = tmp_path / "run"
    cmd = [sys.executable, "-P", "-m", "blade_tunnel.cli", "run", str(path), "--output", str(out),
           "--no-plots"] + (["--processes"] if processes else [])
    proc = subprocess.Popen(cmd, env=dict(os.environ), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    started = threading.Event()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if re.search(rf"point {point}/3: U", line):
                started.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    descendants: set[int] = set()
    try:
        assert started.wait(timeout=FAILSAFE), "the point's start line never came:\n" + \
            "".join(lines)
        deliberate_delay(delay)
        descendants = _descendants(proc.pid)
        proc.send_signal(sig)
        try:
            code = proc.wait(timeout=FAILSAFE)
        except subprocess.TimeoutExpired:
            proc.kill()
            reader.join(timeout=10)
            pytest.fail(f"the runner did not exit within {FAILSAFE:.0f} s of the signal:\n"
                        + "".join(lines))
    finally:
        if proc.poll() is None:
            proc.kill()
    reader.join(timeout=10)
    output = "".join(lines)
    assert code == 128 + sig, output
    assert "Traceback" not in output, output
    assert (out / "summary.json").is_file(), output
    summary = json.loads((out / "summary.json").read_text())
    if "came after the run had finished" in output:   # the signal hit the report phase
        assert summary["run"]["interrupted"] is None
        assert all(p["status"] == "completed" for p in summary["points"])
        assert (out / "bag" / "metadata.yaml").is_file()
        return
    assert f"interrupted by {sig.name}" in output
    interrupted = summary["run"]["interrupted"]
    k = interrupted["point"] + 1                   # (summary.json counts from 0)
    assert interrupted["signal"] == sig.name and k in (point, point + 1), \
        interrupted                                 # (a point may just have ended)
    statuses = [p["status"] for p in summary["points"]]
    assert statuses[k - 1] == f"interrupted ({sig.name})", statuses
    assert all(s == "completed" for s in statuses[:k - 1]), statuses
    report = (out / "report.md").read_text()
    assert f"**Interrupted** by {sig.name} at point {k}" in report
    # the bag is closed (metadata.yaml) and holds the run up to the stop and the ramp-down
    bag = out / "bag"
    assert (bag / "metadata.yaml").is_file()
    info = bag_info(bag)
    blocks = info["topics"]["/blade/measurement_blocks"]["count"]
    assert blocks > 0 or interrupted["time"] < 0.5   # (--processes: stopped before sampling)
    assert read_measurements(bag).stamps.size == summary["run"]["samples_recorded"]
    if processes:
        assert summary["run"]["mode"] == "separate processes"
    # nothing outlives the runner: nodes, analyzer workers, their children
    def left() -> list[int]:
        return [p for p in descendants if alive(p)]

    wait_until(lambda: not left(), "every node and worker of the runner to end",
               progress=lambda: str([Path(f"/proc/{p}/cmdline").read_text() for p in left()]))
