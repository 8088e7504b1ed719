"""Blade-file loading and validation (issue: errors name the field)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from blade_sim.errors import ParameterError
from blade_sim.params import blade_from_dict, load_blade, shipped_blade_path
from blade_sim.polar_fit import table_rows

INCH, LBF = 0.0254, 4.4482216152605


def _raw(name: str = "model_II") -> dict:
    return yaml.safe_load(shipped_blade_path(name).read_text())


def test_model_ii_is_table_1_in_si(model_ii):
    bl = model_ii.blade
    assert bl.span == pytest.approx(19.68 * INCH, rel=1e-5)
    assert bl.chord == pytest.approx(3.15 * INCH, rel=1e-5)
    assert bl.mass_per_length == pytest.approx(0.47e-4 * LBF / INCH**2, rel=1e-5)
    assert bl.torsional_stiffness == pytest.approx(0.25e4 * LBF * INCH**2, rel=1e-5)
    assert bl.mass_radius_of_gyration == pytest.approx(1.149 * INCH, rel=1e-5)
    assert model_ii.root.pitch_stiffness == pytest.approx(18.62 * LBF * INCH, rel=1e-5)
    # Sign convention: CG 0.1c aft of the EA, a.c. 0.05c ahead of it.
    assert bl.mass_centroid_offset == pytest.approx(-0.1 * bl.chord)
    assert bl.aerodynamic_centre_offset == pytest.approx(0.05 * bl.chord)
    assert model_ii.discretisation.modes == 2 and model_ii.discretisation.strips == 4


def test_model_i_is_clamped(model_i):
    assert model_i.root.condition == "clamped"
    assert model_i.blade.mass_per_length == pytest.approx(0.58e-4 * LBF / INCH**2, rel=1e-5)
    assert model_i.blade.mass_centroid_offset == pytest.approx(-0.05 * model_i.blade.chord)


@pytest.mark.parametrize("section,field", [("blade", "torsional_stiffness"),
                                           ("root", "condition"),
                                           ("environment", "air_density"),
                                           ("airfoil", "static_polar")])
def test_missing_field_is_named(section, field):
    raw = _raw()
    del raw[section][field]
    with pytest.raises(ParameterError, match=rf"{section}\.{field}: missing"):
        blade_from_dict(raw, base_dir=shipped_blade_path("model_II").parent)


def test_missing_section_is_named():
    raw = _raw()
    del raw["blade"]
    with pytest.raises(ParameterError, match=r"^blade: missing required section"):
        blade_from_dict(raw)


def test_unknown_field_and_section_are_named():
    raw = _raw()
    raw["blade"]["torsion_stiffness"] = 1.0  # misspelt
    with pytest.raises(ParameterError, match=r"blade\.torsion_stiffness: unknown field"):
        blade_from_dict(raw)
    raw = _raw()
    raw["aerodynamics"] = {}
    with pytest.raises(ParameterError, match=r"aerodynamics: unknown section"):
        blade_from_dict(raw)


@pytest.mark.parametrize("key,value,pattern", [
    ("blade.torsional_stiffness", -7.0, r"blade\.torsional_stiffness: must be > 0"),
    ("blade.span", 0.0, r"blade\.span: must be > 0"),
    ("environment.air_density", float("nan"), r"environment\.air_density: must be finite"),
    ("discretisation.modes", 0, r"discretisation\.modes: must be >= 1"),
    ("discretisation.modes", 2.5, r"discretisation\.modes: must be an integer"),
    ("root.condition", "hinged", r"root\.condition: must be one of"),
    ("root.pitch_stiffness", 0.0, r"root\.pitch_stiffness: must be > 0"),
    ("root.freeplay_half_width", -0.01, r"root\.freeplay_half_width: must be >= 0"),
    ("environment.gravity", "yes", r"environment\.gravity: must be true or false"),
    ("onera.stall_r", [0.2], r"onera\.stall_r: must be a list of two numbers"),
    ("blade.mass_radius_of_gyration", 0.001, r"blade\.mass_radius_of_gyration: must exceed"),
])
def test_out_of_range_values_are_rejected_with_the_field(key, value, pattern):
    with pytest.raises(ParameterError, match=pattern):
        load_blade("model_II", {key: value})


def test_clamped_root_rejects_freeplay():
    with pytest.raises(ParameterError, match=r"root\.freeplay_half_width: only applies"):
        load_blade("model_I", {"root.freeplay_half_width": 0.02})


def test_malformed_yaml_and_missing_file(tmp_path: Path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("blade: {span: 0.5\n  chord: [")
    with pytest.raises(ParameterError, match="not valid YAML"):
        load_blade(bad)
    with pytest.raises(ParameterError, match="cannot read"):
        load_blade(tmp_path / "nope.yaml")
    listy = tmp_path / "list.yaml"
    listy.write_text("- 1\n- 2\n")
    with pytest.raises(ParameterError, match="mapping"):
        load_blade(listy)


def test_a_generic_wing_with_an_inline_polar(tmp_path: Path):
    """The format describes any uniform cantilever, here a stiff clamped wing with a table."""
    raw = _raw()
    raw["blade"].update(span=1.2, chord=0.2, mass_per_length=1.5, aerodynamic_centre_offset=0.0)
    raw["root"] = {"condition": "clamped"}
    alpha = np.arange(-30.0, 30.5, 1.0)
    raw["airfoil"]["static_polar"] = {
        "alpha_deg": alpha.tolist(), "cl": (2 * np.pi * np.radians(alpha)).tolist(),
        "cd": [0.01] * alpha.size, "cm": [0.0] * alpha.size}
    del raw["onera"], raw["discretisation"], raw["instruments"]  # optional sections
    path = tmp_path / "wing.yaml"
    path.write_text(yaml.safe_dump(raw))
    wing = load_blade(path)
    assert wing.blade.span == 1.2 and wing.root.condition == "clamped"
    assert wing.airfoil.static_polar.source == "inline table"
    assert wing.discretisation.modes == 2  # default
    assert wing.onera.inflow_angle == "small_angle"


def test_polar_table_rejects_bad_rows(tmp_path: Path):
    raw = _raw()
    raw["airfoil"]["static_polar"] = {"alpha_deg": [0, 1, 1, 2], "cl": [0, 1, 2, 3],
                                      "cd": [0] * 4, "cm": [0] * 4}
    with pytest.raises(ParameterError, match=r"airfoil\.static_polar\.alpha_deg: must be strictly"):
        blade_from_dict(raw)


def test_overrides_revalidate(model_ii):
    fp = model_ii.with_overrides({"root.freeplay_half_width": math.radians(1.5)})
    assert fp.root.has_freeplay and not model_ii.root.has_freeplay
    with pytest.raises(ParameterError, match="blade.chord"):
        model_ii.with_overrides({"blade.chord": -1})


def test_shipped_polar_is_the_documented_fit(model_ii):
    """The CSV is regenerable from blade_sim.polar_fit (no hand-edited data)."""
    rows = table_rows()
    polar = model_ii.airfoil.static_polar
    np.testing.assert_allclose(np.degrees(polar.alpha), rows[:, 0], atol=1e-9)
    np.testing.assert_allclose(polar.cl, rows[:, 1], rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(polar.cd, rows[:, 2], rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(polar.cm, rows[:, 3], rtol=1e-8, atol=1e-10)
