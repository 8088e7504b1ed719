"""Bad output folders (issue 28): a file, a dangling or looping symbolic link, a read-only
folder, a folder under a file, or a folder on a read-only file system as ``--output`` get one
line and exit status 2 before anything starts (they used to give a FileExistsError or OSError
traceback after the run, or were written into)."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from blade_tunnel.cli import main

CAMPAIGN = """\
campaign: Never runs
blade: model_II
theory: none
points:
  - airspeed: 10
    dwell: 1.0
"""


def _file(tmp: Path) -> Path:
    target = tmp / "a_file"
    target.write_text("x")
    return target


def _dangling(tmp: Path) -> Path:
    link = tmp / "dangling"
    link.symlink_to(tmp / "nowhere")
    return link


def _loop(tmp: Path) -> Path:
    (tmp / "loop_a").symlink_to(tmp / "loop_b")
    (tmp / "loop_b").symlink_to(tmp / "loop_a")
    return tmp / "loop_a"


def _read_only(tmp: Path) -> Path:
    folder = tmp / "read_only"
    folder.mkdir()
    folder.chmod(stat.S_IRUSR | stat.S_IXUSR | stat.S_IRGRP | stat.S_IXGRP)
    return folder


def _under_read_only(tmp: Path) -> Path:
    return _read_only(tmp) / "run"


def _under_a_file(tmp: Path) -> Path:
    return _file(tmp) / "run"


CASES = {"a file": (_file, "exists and is not a folder"),
         "a dangling symlink": (_dangling, "leads nowhere"),
         "a symlink loop": (_loop, "leads nowhere"),
         "a read-only folder": (_read_only, "is read-only (mode 550)"),
         "a new folder in a read-only one": (_under_read_only, "is read-only (mode 550)"),
         "a folder under a file": (_under_a_file, "is not a folder")}


@pytest.fixture()
def campaign(tmp_path) -> Path:
    path = tmp_path / "never.yaml"
    path.write_text(CAMPAIGN)
    return path


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("command", ["run", "map", "calibrate"])
def test_a_bad_output_folder_is_one_line_and_exit_2_before_anything_starts(
        tmp_path, capsys, campaign, case, command):
    make, why = CASES[case]
    out = make(tmp_path)
    before = sorted(p.name for p in tmp_path.rglob("*") if not p.is_symlink())
    argv = {"run": ["run", str(campaign)], "map": ["map", str(campaign)],
            "calibrate": ["calibrate", str(campaign)]}[command]
    try:
        with pytest.raises(SystemExit) as exit_:
            main([*argv, "--output", str(out), "--no-plots"] if command != "map"
                 else [*argv, "--output", str(out)])
    finally:
        for folder in tmp_path.rglob("read_only"):
            folder.chmod(0o755)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "argument --output: " in err and why in err, err
    assert "Traceback" not in err and sum("error:" in line for line in err.splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.rglob("*") if not p.is_symlink()) == before


@pytest.mark.skipif(not Path("/proc/self/mountinfo").exists(), reason="Linux mounts")
def test_a_read_only_file_system_is_refused(capsys, campaign):
    """/proc/sys is mounted read-only in most containers, /sys often; any read-only mount
    found in /proc/self/mountinfo will do (skipped where there is none)."""
    mounts = [line.split()[4] for line in Path("/proc/self/mountinfo").read_text().splitlines()
              if "ro" in line.split()[5].split(",")]
    folders = [m for m in mounts if os.path.isdir(m) and os.stat(m).st_mode & 0o222]
    if not folders:
        pytest.skip("no read-only mount with write permission bits on this machine")
    with pytest.raises(SystemExit) as exit_:
        main(["run", str(campaign), "--output", os.path.join(folders[0], "run")])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "cannot write in" in err and "Traceback" not in err, err


def test_a_good_new_output_folder_passes_the_check_and_leaves_no_probe(tmp_path):
    from blade_tunnel.arguments import check_output_folder

    assert check_output_folder(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    assert list(tmp_path.iterdir()) == []             # nothing made, no probe file left
