"""A full disk is a clear stop (issue 28): the recorder's writes fail with ENOSPC in the middle
of a campaign (a writer whose file raises, as on a full tmpfs). The recorder says so in one
line, closes the bag it holds (readable, up to the failure), the run stops in order (the
excitation off, the tunnel down, the report written from what was recorded) and
`blade-tunnel run` exits 1 with the reason, without a traceback and without waiting for the
stall limit (it used to log the error once a second, go on, and hang).

Also: the recorder node on its own exits with status 1, and any writer's OSError (a report or
plot on a full disk) is one line and exit 1 (blade_tunnel.cli.main)."""

from __future__ import annotations

import errno
import json

import pytest

from blade_analysis.bag import bag_info, read_measurements
from blade_analysis.bag.writer import BagWriter
from blade_tunnel.cli import main

pytestmark = pytest.mark.timeout(600)

CAMPAIGN = """\
campaign: Disk fills up
blade: model_II
aerodynamics: {stall: false}
rate_factor: 3.0
tunnel: {ramp_rate: 20.0}
theory: none
points:
  - airspeeds: [15, 18, 21]
    dwell: 3.0
    excitation: {type: pluck, amplitude_deg: 1.0, start: 0.4}
"""


def _fill_the_disk_after(monkeypatch, messages: int) -> None:
    """Every BagWriter write beyond ``messages`` raises ENOSPC, as a full disk does."""
    written = [0]
    originals = {name: getattr(BagWriter, name) for name in ("write", "write_many", "flush")}

    def full(name):
        def call(self, *args, **kwargs):
            written[0] += 1
            if written[0] > messages:
                raise OSError(errno.ENOSPC, "No space left on device")
            return originals[name](self, *args, **kwargs)
        return call

    for name in originals:
        monkeypatch.setattr(BagWriter, name, full(name))


def test_a_full_disk_stops_the_campaign_in_order_with_one_line(tmp_path, capsys, monkeypatch):
    path = tmp_path / "full.yaml"
    path.write_text(CAMPAIGN)
    out = tmp_path / "run"
    _fill_the_disk_after(monkeypatch, 300)
    status = main(["run", str(path), "--output", str(out), "--quiet", "--no-plots",
                   "--discovery-time", "0", "--stall-limit", "600"])
    captured = capsys.readouterr()
    printed = captured.out + captured.err
    assert status == 1, printed
    assert "Traceback" not in printed
    lines = [line for line in captured.err.splitlines() if "disk full writing" in line]
    assert lines and "recording stopped at t = " in lines[0], captured.err
    assert "the bag so far is closed and readable" in lines[0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run"]["stopped_by"] == "recorder", summary["run"]
    monkeypatch.undo()
    info = bag_info(out / "bag")                       # closed, with its metadata
    assert info["messages"] > 0 and not info["notes"], info
    data = read_measurements(out / "bag")
    assert 0 < data.stamps.size < summary["run"]["samples_published"]


def test_a_writer_failing_with_an_os_error_is_one_line_and_exit_1(tmp_path, capsys,
                                                                  monkeypatch):
    """The CSV of `blade-tunnel simulate` on a disk that takes nothing more."""
    from pathlib import Path

    real_open = Path.open
    target = tmp_path / "out.csv"

    class Full:
        def __init__(self, handle):
            self.handle = handle

        def write(self, _text):
            raise OSError(errno.ENOSPC, "No space left on device", str(target))

        def __getattr__(self, name):
            return getattr(self.handle, name)

    def full_open(self, mode="r", *args, **kwargs):
        handle = real_open(self, mode, *args, **kwargs)
        return Full(handle) if self == target and "w" in mode else handle

    monkeypatch.setattr(Path, "open", full_open)
    status = main(["simulate", "model_II", "--duration", "0.2", "--output", str(target)])
    err = capsys.readouterr().err
    assert status == 1 and "No space left on device" in err and "Traceback" not in err, err
