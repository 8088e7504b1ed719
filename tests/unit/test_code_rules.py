"""The habits that keep the code as the README's Layout describes it, in the test command:
ruff (the rule set in pyproject.toml), import-linter (the layers: blade_tunnel on top,
blade_analysis and blade_excitation beside each other, blade_sim at the bottom, and no import
cycle between the modules of a package) and mypy on the four packages. Each runs on the source
tree of this checkout; the versions are pinned in the test extra."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def _run(*command: str) -> subprocess.CompletedProcess:
    # the source tree first on the path, so that import-linter reads this checkout
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=600)


def _tool(name: str) -> str:
    path = BIN / name
    if not path.exists():
        pytest.fail(f"{name} is not installed beside {sys.executable}: "
                    "install the test extra (tools/bootstrap.sh test)")
    return str(path)


def test_ruff():
    result = _run(_tool("ruff"), "check", "--no-cache", ".")
    assert result.returncode == 0, result.stdout + result.stderr


def test_import_layers_and_no_cycles():
    result = _run(_tool("lint-imports"), "--no-cache")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "2 kept, 0 broken" in result.stdout, result.stdout


def test_mypy():
    result = _run(_tool("mypy"), "--cache-dir", str(ROOT / ".mypy_cache"))
    assert result.returncode == 0, result.stdout + result.stderr


def test_every_package_of_the_source_tree_is_installed():
    """pyproject.toml lists the packages by hand: a new subpackage left out would be missing
    from every install (and only the tests against the installed copy would notice)."""
    import tomllib

    from setuptools import find_packages

    listed = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    found = find_packages(str(ROOT), include=["blade_*"])
    assert sorted(listed) == sorted(found)
