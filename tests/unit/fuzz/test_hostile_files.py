"""Hostile files (issue 17): each gets one clear error naming the problem, in bounded time and
memory, with none of the file's content echoed; and random bytes or YAML as a blade, campaign or
programme file never give anything but the documented error."""

from __future__ import annotations

import tracemalloc

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from blade_tunnel.campaign import CampaignError, load_campaign, parse_campaign
from blade_excitation.programme import ProgrammeError, load_programme
from blade_sim.params import ParameterError, load_blade, shipped_blade_path
from blade_sim.textfiles import MAX_YAML_NODES, InputFileError, load_yaml
from strategies import anything

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

#: nine levels of nine aliases: 9^9 ≈ 3.9e8 nodes once expanded, from 500 bytes
ALIAS_BOMB = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n' + "".join(
    f"{b}: &{b} [{', '.join([f'*{a}'] * 9)}]\n" for a, b in zip("abcdefgh", "bcdefghi"))
CAMPAIGN = """\
campaign: hostile
blade: model_II
points:
  - airspeeds: [12]
    dwell: 2
"""


def _blade_text(**replace: str) -> str:
    text = shipped_blade_path("model_II").read_text()
    for key, value in replace.items():
        assert f"  {key}:" in text, key
        text = text.replace(f"  {key}:", f"  {key}: {value}  #", 1)
    return text


def test_an_alias_bomb_is_refused_quickly_and_small(tmp_path):
    tracemalloc.start()
    for text in (ALIAS_BOMB, CAMPAIGN + ALIAS_BOMB):
        with pytest.raises(InputFileError, match=f"more than {MAX_YAML_NODES} nodes"):
            load_yaml(text)
    blade = tmp_path / "bomb.yaml"
    blade.write_text(ALIAS_BOMB)
    with pytest.raises(ParameterError, match="aliases"):
        load_blade(blade)
    campaign = tmp_path / "bomb_campaign.yaml"
    campaign.write_text(CAMPAIGN + ALIAS_BOMB)
    with pytest.raises(CampaignError, match="aliases"):
        load_campaign(campaign)
    _now, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 50e6                                   # (it took 7 GB before)


def test_aliases_within_the_cap_still_work():
    data, lines = load_yaml("base: &b {dwell: 2}\npoints: [*b, *b]\n")
    assert data["points"] == [{"dwell": 2}, {"dwell": 2}]
    assert lines[("points",)] == 2


def test_yaml_1_2_floats_are_numbers(tmp_path):
    data, _ = load_yaml("a: 8e-2\nb: 1E3\nc: -2.5e+1\nd: '8e-2'\ne: 8e\n")
    assert data == {"a": 0.08, "b": 1000.0, "c": -25.0, "d": "8e-2", "e": "8e"}
    blade = tmp_path / "sci.yaml"
    blade.write_text(_blade_text(structural_damping_ratio="8e-3"))
    assert load_blade(blade).blade.structural_damping_ratio == 0.008
    campaign = parse_campaign(CAMPAIGN.replace("dwell: 2", "dwell: 2e0"), "c.yaml")
    assert campaign.programme.points[0].dwell == 2.0


def test_a_file_that_is_not_utf8_names_the_byte(tmp_path):
    bad = "campaign: caf\xe9\nblade: model_II\n".encode("latin-1")
    for name, load, error in (("blade.yaml", load_blade, ParameterError),
                              ("campaign.yaml", load_campaign, CampaignError),
                              ("programme.yaml", load_programme, ProgrammeError)):
        path = tmp_path / name
        path.write_bytes(bad)
        with pytest.raises(error, match=r"is not UTF-8 text \(byte 13 is 0xe9\)"):
            load(path)


def test_devices_and_huge_files_are_not_read(tmp_path):
    for path in ("/dev/zero", tmp_path):
        with pytest.raises(ParameterError, match="not a regular file"):
            load_blade(path)
        with pytest.raises(CampaignError, match="not a regular file"):
            load_campaign(path)
    huge = tmp_path / "huge.yaml"
    huge.write_bytes(b"#" * (5 * 1024 * 1024))
    with pytest.raises(ParameterError, match="at most"):
        load_blade(huge)


@pytest.mark.parametrize("polar", ["/dev/zero", "/etc/passwd", "/etc/hostname", "{dir}"])
def test_a_static_polar_that_is_not_a_table_is_refused_without_echoing_it(tmp_path, polar):
    blade = tmp_path / "polar.yaml"
    blade.write_text(_blade_text(static_polar=polar.format(dir=tmp_path)))
    with pytest.raises(ParameterError, match="airfoil.static_polar") as info:
        load_blade(blade)
    assert "root:" not in str(info.value) and len(str(info.value)) < 200


@pytest.mark.parametrize("field,value", [("pitch_stiffness", "1e300"),
                                         ("mass_per_length", "1e300"),
                                         ("torsional_stiffness", "1e30"),
                                         ("flap_bending_stiffness", "1.0e+11"),
                                         ("preload_moment", "-1e7")])
def test_physically_absurd_values_are_refused_before_any_node_starts(tmp_path, field, value):
    blade = tmp_path / "absurd.yaml"
    blade.write_text(_blade_text(**{field: value}))
    with pytest.raises(ParameterError, match=f"{field}: must be"):
        load_blade(blade)


def test_an_unknown_analysis_channel_is_refused_with_its_line():
    text = CAMPAIGN + "analysis:\n  channels: [tip_twist, tip_twst]\n"
    with pytest.raises(CampaignError, match=r"c.yaml:7: analysis.channels\[1\]: 'tip_twst' "
                                            "is not a measured channel"):
        parse_campaign(text, "c.yaml")
    text = CAMPAIGN + "analysis:\n  reference_channel: strain_flap_r0.04\n"
    with pytest.raises(CampaignError, match="analysis.reference_channel"):
        parse_campaign(text, "c.yaml")
    ok = parse_campaign(CAMPAIGN + "analysis:\n  channels: [tip_twist, strain_flap_r0.04]\n",
                        "c.yaml")
    assert ok.analysis["channels"] == ["tip_twist", "strain_flap_r0.04"]


@SETTINGS
@given(data=st.binary(max_size=400))
def test_random_bytes_as_any_file_give_only_the_documented_errors(tmp_path, data):
    path = tmp_path / "random.yaml"
    path.write_bytes(data)
    for load, error in ((load_blade, ParameterError), (load_campaign, CampaignError),
                        (load_programme, ProgrammeError)):
        try:
            load(path)
        except error:
            pass




@SETTINGS
@given(section=st.sampled_from(["blade", "root", "environment", "airfoil", "onera",
                                "discretisation", "instruments"]), value=anything)
def test_any_yaml_in_any_blade_section_names_the_problem(tmp_path, section, value):
    data = yaml.safe_load(shipped_blade_path("model_II").read_text())
    data[section] = value
    path = tmp_path / "fuzzed.yaml"
    path.write_text(yaml.safe_dump(data))
    try:
        load_blade(path)
    except ParameterError as exc:
        assert str(exc).split(":")[0], exc
