"""Bounded inputs (issue 28): every file format has stated upper bounds (total dwell, points,
text and list lengths; msg_docs/bad_input.md), and no error or log line quotes more than about
100 characters of a bad value (a 2 MB field used to be printed whole)."""

from __future__ import annotations

import pytest

from blade_excitation.programme import MAX_PROGRAMME_POINTS, MAX_TOTAL_DWELL, parse_programme
from blade_sim import wire
from blade_sim.errors import LINE_LIMIT, QUOTE_LIMIT, BladeSimError, shorten
from blade_sim.textfiles import MAX_LIST_ITEMS, MAX_TEXT_CHARS
from blade_tunnel.campaign import MAX_NAME_CHARS
from blade_tunnel.cli import main

POINTS = "points:\n  - airspeeds: [12]\n    dwell: 2\n"


def _run(tmp_path, capsys, text: str) -> str:
    path = tmp_path / "bounded.yaml"
    path.write_text(text)
    assert main(["run", str(path), "--output", str(tmp_path / "run"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert not (tmp_path / "run").exists()
    assert err.count("\n") == 1 and len(err) < LINE_LIMIT + 100, err[:2000]   # one short line
    return err


@pytest.mark.parametrize("text, why", [
    ("campaign: c\nblade: model_II\npoints:\n  - airspeed: 12\n    dwell: 1.0e9\n",
     f"at most {MAX_TOTAL_DWELL:g} s (24 h) in all"),
    ("campaign: c\nblade: model_II\npoints:\n  - airspeeds: [%s]\n    dwell: 1\n"
     % ", ".join(["12"] * (MAX_PROGRAMME_POINTS + 1)),
     f"{MAX_PROGRAMME_POINTS + 1} test points; at most {MAX_PROGRAMME_POINTS}"),
    ("campaign: c\nblade: model_II\npoints:\n  - airspeeds: [%s]\n    dwell: 1\n"
     % ", ".join(["12"] * (MAX_LIST_ITEMS + 1)),
     f"a list of {MAX_LIST_ITEMS + 1} items; at most {MAX_LIST_ITEMS}"),
    ("campaign: " + "n" * (MAX_NAME_CHARS + 1) + "\nblade: model_II\n" + POINTS,
     f"a name of {MAX_NAME_CHARS + 1} characters; at most {MAX_NAME_CHARS}"),
    ("campaign: " + "n" * 3_500_000 + "\nblade: model_II\n" + POINTS,
     f"a value of 3500000 characters; at most {MAX_TEXT_CHARS}"),
    ("campaign: c\nblade: model_II\nrate_factor: '" + "9" * 2_000_000 + "'\n" + POINTS,
     "a value of 2000000 characters"),
])
def test_an_unbounded_campaign_is_one_short_line_and_exit_2(tmp_path, capsys, text, why):
    assert why in _run(tmp_path, capsys, text)


def test_a_bad_value_within_the_bounds_is_quoted_short(tmp_path, capsys):
    value = "x" * (MAX_TEXT_CHARS - 10)
    err = _run(tmp_path, capsys, f"campaign: c\nblade: model_II\nrate_factor: '{value}'\n"
               + POINTS)
    assert "rate_factor: must be a number" in err and f"{len(value) - QUOTE_LIMIT} more" in err


def test_the_programme_bounds_hold_without_a_campaign():
    many = [{"airspeed": 10.0, "dwell": 1.0}] * (MAX_PROGRAMME_POINTS + 1)
    with pytest.raises(ValueError, match="at most"):
        parse_programme(many)
    parse_programme(many[:MAX_PROGRAMME_POINTS])               # the bound itself is allowed
    with pytest.raises(ValueError, match="24 h"):
        parse_programme([{"airspeed": 10.0, "dwell": MAX_TOTAL_DWELL / 2}] * 3)


def test_an_unknown_joint_of_100000_characters_is_logged_short():
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from blade_sim.ros.interfaces import _one_line

    msg = JointTrajectory(joint_names=["j" * 100_000], points=[JointTrajectoryPoint(
        positions=[0.0])])
    with pytest.raises(BladeSimError) as raised:
        wire.commands_from_trajectory(msg)
    for line in (_one_line(raised.value), shorten(f"rejected command message: {raised.value}")):
        assert len(line) < 400 and "99900 more characters" in line, line[:500]


def test_shorten_leaves_a_short_line_alone_and_caps_a_long_one():
    assert shorten("points[0].dwell: must be > 0, got -1") == \
        "points[0].dwell: must be > 0, got -1"
    assert len(shorten("word " * 10_000)) < LINE_LIMIT + 40
