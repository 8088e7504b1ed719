"""A short campaign end to end through `blade-tunnel run` (the main job), in this process.

It asserts what the campaign issue asks: the bag exists with matching message counts,
summary.json has every point, the plots exist, live and offline agree, and an amplitude limit
set low marks its point "aborted: amplitude limit" while the campaign goes on.
"""

from __future__ import annotations

import json

import pytest

from blade_analysis.bag import bag_info
from blade_tunnel.cli import main

pytestmark = pytest.mark.timeout(300)

SHORT = """\
campaign: Short end-to-end check
blade: model_II
aerodynamics: {stall: false}
rate_factor: 3.0   # measurement blocks: lossless far beyond this, even beside another worker
tunnel: {ramp_rate: 20.0}
safety: {twist_limit_deg: %(limit)s, on_abort: continue}
theory: flutter
points:
  - airspeeds: [15, 18, 21]
    dwell: 2.5
    excitation: {type: pluck, amplitude_deg: %(pluck)s, start: 0.4}
"""


def _run(tmp_path, limit=20.0, pluck=1.0, name="run"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(SHORT % {"limit": limit, "pluck": pluck})
    out = tmp_path / name
    status = main(["run", str(path), "--output", str(out), "--quiet"])
    return status, out, json.loads((out / "summary.json").read_text())


def test_short_campaign_end_to_end(tmp_path, capsys):
    status, out, summary = _run(tmp_path)
    assert status == 0
    printed = capsys.readouterr().out
    assert "Short end-to-end check" in printed and "live = offline: yes" in printed
    info = bag_info(out / "bag")
    run = summary["run"]
    from blade_analysis.bag import read_measurements

    blocks = info["topics"]["/blade/measurement_blocks"]["count"]
    assert 0 < blocks < run["samples_recorded"]                       # one block per tick
    assert read_measurements(out / "bag").stamps.size == run["samples_recorded"] \
        == run["samples_published"]
    assert run["grid_gaps"] == 0 and run["duplicates"] == 0
    assert info["topics"]["/analysis/points"]["count"] == 3
    assert [p["airspeed_m_s"] for p in summary["points"]] == [15, 18, 21]
    assert all(p["status"] == "completed" and p["motion"] == "decaying"
               for p in summary["points"])
    # the identified critical mode sits on the model's eigenvalue
    for p in summary["points"]:
        assert abs(p["critical_mode"]["frequency_hz"] / p["theory_frequency_hz"] - 1) < 0.02
        assert abs(p["critical_mode"]["damping_ratio"] - p["theory_damping"]) < 0.005
    assert summary["live_vs_offline"]["points_identical"]
    assert summary["live_vs_offline"]["flutter_identical"]
    for png in ("time_history.png", "vg_vf.png", "spectrogram.png"):
        assert (out / png).stat().st_size > 5000
    report = (out / "report.md").read_text()
    assert "every key of every point" in report and "![V-g / V-f](vg_vf.png)" in report


def test_low_amplitude_limit_aborts_the_point_and_the_campaign_goes_on(tmp_path):
    # a 1° pluck against a 0.8° twist limit trips the interlock at every point
    status, out, summary = _run(tmp_path, limit=0.8, pluck=1.0, name="abort")
    statuses = [p["status"] for p in summary["points"]]
    assert statuses == ["aborted: amplitude limit"] * 3
    assert len(summary["events"]) == 3
    assert "aborted: amplitude limit" in (out / "report.md").read_text()
    assert summary["run"]["grid_gaps"] == 0          # recorded up to and through each event


def test_malformed_campaign_fails_before_anything_starts(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(SHORT.replace("dwell: 2.5", "dwell: 2.5\n    colour: red") % {
        "limit": 20, "pluck": 1.0})
    assert main(["run", str(path), "--output", str(tmp_path / "never")]) == 2
    err = capsys.readouterr().err
    assert f"{path}:11: points[0].colour: unknown field" in err
    assert not (tmp_path / "never").exists()


def test_campaign_with_each_node_in_its_own_process(tmp_path):
    """`--processes`: simulator, excitation, analyzer and recorder as processes over DDS."""
    path = tmp_path / "proc.yaml"
    path.write_text((SHORT % {"limit": 20.0, "pluck": 1.0}).replace("[15, 18, 21]", "[15, 18]"))
    out = tmp_path / "proc"
    status = main(["run", str(path), "--output", str(out), "--quiet", "--processes",
                   "--no-plots"])
    summary = json.loads((out / "summary.json").read_text())
    assert status == 0, summary["run"]
    assert summary["run"]["mode"] == "separate processes"
    assert [p["status"] for p in summary["points"]] == ["completed", "completed"]
    assert summary["live_vs_offline"]["points_identical"] and summary["run"]["grid_gaps"] == 0
    assert (out / "logs" / "simulator.log").exists()
