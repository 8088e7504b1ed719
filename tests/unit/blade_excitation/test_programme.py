"""Excitation specs and test programmes: validation names the field."""

from __future__ import annotations

import math

import pytest

from blade_excitation.programme import ProgrammeError, load_programme, parse_excitation, parse_programme


def test_parse_each_waveform_type():
    assert parse_excitation({"type": "sine", "amplitude": 0.01, "frequency": 4.3}).waveform(1.0)(1.0)[0] == 0.0
    sweep = parse_excitation({"type": "log_sweep", "amplitude": 0.01, "f_start": 2, "f_stop": 20,
                              "duration": 5})
    assert sweep.max_frequency == 20
    stepped = parse_excitation({"type": "stepped_sine", "amplitude": 0.01,
                                "frequencies": [3, 5, 7], "step_duration": 2.0})
    assert stepped.waveform(0.0)(4.5)[0] != 0.0
    assert parse_excitation({"type": "pluck", "amplitude": 0.02}).pluck == 0.02
    assert parse_excitation(None).waveform() is None


@pytest.mark.parametrize("spec,match", [
    ({"type": "sinus"}, r"excitation\.type: must be one of"),
    ({"type": "sine", "amplitude": 0.01}, r"excitation\.frequency: required"),
    ({"type": "sine", "amplitude": 0.01, "frequency": -2}, r"excitation\.frequency: must be > 0"),
    ({"type": "sine", "amplitude": math.nan, "frequency": 2}, r"excitation\.amplitude: must be a finite"),
    ({"type": "sine", "amplitude": 0.2, "frequency": 2}, r"exceeds the rig limit"),
    ({"type": "sine", "channel": "table_lateral", "amplitude": 0.02, "frequency": 2}, "rig limit"),
    ({"type": "sine", "amplitude": 0.01, "frequency": 600}, "Nyquist"),
    ({"type": "sine", "amplitude": 0.01, "frequency": 2, "colour": "red"}, r"excitation\.colour: unknown"),
])
def test_bad_specs_name_the_field(spec, match):
    with pytest.raises(ProgrammeError, match=match):
        parse_excitation(spec, nyquist=500.0)


def test_programme_points_and_errors(tmp_path):
    prog = parse_programme({"points": [{"airspeed": 10, "dwell": 2},
                                       {"airspeed": 12, "dwell": 3,
                                        "excitation": {"type": "pluck", "amplitude": 0.017}}]})
    assert prog.duration == 5 and prog.starts(1.0) == [1.0, 3.0]
    with pytest.raises(ProgrammeError, match=r"points\[1\]\.airspeed: 100 m/s exceeds"):
        parse_programme([{"airspeed": 10, "dwell": 1}, {"airspeed": 100, "dwell": 1}])
    with pytest.raises(ProgrammeError, match=r"points\[0\]\.dwell: required"):
        parse_programme([{"airspeed": 10}])
    with pytest.raises(ProgrammeError, match=r"points\[0\]\.excitation\.cycles: required"):
        parse_programme([{"airspeed": 10, "dwell": 1,
                          "excitation": {"type": "burst", "amplitude": 0.01, "frequency": 5}}])
    bad = tmp_path / "bad.yaml"
    bad.write_text("points: [ {airspeed: 1")
    with pytest.raises(ProgrammeError, match="not valid YAML"):
        load_programme(bad)
