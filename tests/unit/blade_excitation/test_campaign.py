"""Campaign files: every shipped campaign validates; malformed ones fail with file, line, field."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from blade_tunnel.campaign import (CampaignError, campaign_info, load_campaign,
                                       parse_campaign, point_settings, shipped_campaigns)

GOOD = """\
campaign: Short test
blade: model_II
setting_angle_deg: 2.0
root: {freeplay_half_width_deg: 0.75}
safety: {twist_limit_deg: 10, on_abort: stop}
analysis: {reference_channel: root_pitch}
points:
  - airspeeds: [10, 12]
    dwell: 2.0
    excitation: {type: pluck, amplitude_deg: 1.0, start: 0.2}
  - airspeed: 14
    dwell: 3.0
    setting_angle_deg: 4.0
    excitation: {type: sine, amplitude_deg: 0.5, frequency: 4.3}
"""


def test_shipped_campaigns_all_validate():
    paths = shipped_campaigns()
    assert len(paths) >= 6
    for path in paths:
        c = load_campaign(path)
        assert c.programme.points and c.name
        point_settings(c)                      # the analysis settings are valid too


def test_a_campaign_is_parsed_into_si_and_expanded():
    c = parse_campaign(GOOD, "good.yaml")
    assert [p.airspeed for p in c.programme.points] == [10, 12, 14]
    assert c.setting_angle == pytest.approx(math.radians(2.0))
    assert c.freeplay_half_width == pytest.approx(math.radians(0.75))
    assert c.programme.points[0].excitation.pluck == pytest.approx(math.radians(1.0))
    assert c.programme.points[2].excitation.amplitude == pytest.approx(math.radians(0.5))
    assert c.setting_angles == (None, None, pytest.approx(math.radians(4.0)))
    assert c.safety.twist == pytest.approx(math.radians(10)) and c.safety.on_abort == "stop"
    params = c.simulator_parameters()
    assert params["limit_twist"] == pytest.approx(math.radians(10))
    assert params["freeplay_half_width"] == pytest.approx(math.radians(0.75))
    info = campaign_info(c)
    assert info["points"][2]["excitation"] == "cam_pitch sine 0.5° 4.3 Hz"
    assert point_settings(c).reference == "root_pitch"


@pytest.mark.parametrize("edit, line, message", [
    (("  - airspeed: 14\n", "  - airspeed: 14\n    colour: red\n"), 12, "points[1].colour: unknown field"),
    (("  - airspeed: 14\n", "  - airspeed: -3\n"), 11, "points[1].airspeed: must be ≥ 0"),
    (("airspeeds: [10, 12]", "airspeeds: [10, 95]"), 8, "points[0].airspeeds[1]: must be ≤ 89.3"),
    (("blade: model_II", "blade: missing_blade.yaml"), 2, "blade file"),
    (("blade: model_II", "blade: model_III"), 2, "blade"),
    (("frequency: 4.3", "frequency: 600"), 14, "points[1].excitation: frequency 600 Hz is at "
                                                "or above the Nyquist"),
    (("amplitude_deg: 0.5", "amplitude_deg: 7.5"), 14, "rig limit"),
    (("on_abort: stop", "on_abort: panic"), 5, "safety.on_abort"),
    (("setting_angle_deg: 2.0", "setting_angle_deg: .nan"), 3, "setting_angle_deg: must be finite"),
    (("campaign: Short test\n", ""), None, "campaign: required"),
    (("dwell: 3.0", "dwell: 0"), 12, "points[1].dwell: must be > 0"),
])
def test_malformed_campaigns_name_the_line_and_field(edit, line, message):
    text = GOOD.replace(*edit)
    assert text != GOOD
    with pytest.raises(CampaignError) as err:
        parse_campaign(text, "bad.yaml")
    text = str(err.value)
    assert message in text, text
    if line is not None:
        assert text.startswith(f"bad.yaml:{line}:"), text


def test_invalid_yaml_and_unreadable_file(tmp_path):
    with pytest.raises(CampaignError, match=r"bad.yaml:\d+: not valid YAML"):
        parse_campaign("campaign: x\npoints: [\n  {a: 1\n", "bad.yaml")
    with pytest.raises(CampaignError, match="cannot read"):
        load_campaign(tmp_path / "nothing.yaml")


def test_yaml_is_loaded_safely():
    with pytest.raises(CampaignError):
        parse_campaign("campaign: !!python/object/apply:os.system ['echo hi']\n", "evil.yaml")


def test_relative_blade_paths_resolve_against_the_campaign(tmp_path):
    import shutil
    from importlib import resources

    src = Path(str(resources.files("blade_sim.data").joinpath("model_II.yaml")))
    for f in src.parent.iterdir():
        if f.suffix in (".yaml", ".csv"):
            shutil.copy(f, tmp_path / f.name)
    (tmp_path / "c.yaml").write_text(GOOD.replace("blade: model_II", "blade: model_II.yaml"))
    c = load_campaign(tmp_path / "c.yaml")
    assert Path(c.blade) == (tmp_path / "model_II.yaml").resolve()
