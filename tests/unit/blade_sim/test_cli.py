"""The blade-tunnel command line: tables, --json and --plot."""

from __future__ import annotations

import json

import pytest

from blade_tunnel.cli import main


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_flutter_json_and_plots(capsys, tmp_path):
    plot = tmp_path / "vg.png"
    out = _json(capsys, "analyze", "model_II", "flutter", "--speeds", "20:30:1", "--json",
                "--plot", str(plot))
    assert out["flutter_speed"] == pytest.approx(25.69, abs=0.05)
    assert len(out["frequency"]) == 11 and len(out["modes"]) == 6
    assert plot.stat().st_size > 10_000 and (tmp_path / "vg_locus.png").stat().st_size > 10_000


def test_frequencies_statics_and_forced_json(capsys):
    freq = _json(capsys, "analyze", "model_II", "frequencies", "--json")
    assert freq["torsion"][0] == pytest.approx(19.19, abs=0.01)
    statics = _json(capsys, "analyze", "model_I", "statics", "--airspeed", "18.03",
                    "--theta0-range", "0:15:5", "--json")
    assert len(statics["rows"]) == 8 and all(r["converged"] for r in statics["rows"])
    forced = _json(capsys, "analyze", "model_II", "forced", "--frequencies", "4:20:8",
                   "--theta0", "5", "--json")
    assert forced["frequency"] == [4.0, 12.0, 20.0] and len(forced["amplitude"]["tip_flap"]) == 3


def test_sweep_table(capsys):
    assert main(["analyze", "model_II", "sweep", "--speeds", "15,32", "--duration", "1.5",
                 "--settle", "1.0"]) == 0
    text = capsys.readouterr().out
    assert "divergence 32.0 m/s" in text and "static" in text


def test_demo_runs(capsys):
    assert main(["demo", "--duration", "0.5", "--speeds", "10", "27"]) == 0
    text = capsys.readouterr().out
    assert "flap       10.00" in text and "Case B" in text


def test_bad_input_is_a_clean_error(capsys):
    assert main(["analyze", "model_II", "flutter", "--modes", "0"]) == 2
    assert "discretisation.modes: must be >= 1" in capsys.readouterr().err
