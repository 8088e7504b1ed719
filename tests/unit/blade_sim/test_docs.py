"""msg_docs stays in step with the code."""

from __future__ import annotations

from pathlib import Path

from blade_sim.params import describe_schema
from blade_sim.system import OUTPUT_CHANNELS

DOCS = Path(__file__).resolve().parents[3] / "msg_docs"


def test_every_blade_file_field_is_documented():
    text = (DOCS / "blade_file.md").read_text()
    missing = [row[0] for row in describe_schema() if f"`{row[0]}`" not in text]
    assert not missing, f"undocumented blade-file fields: {missing}"


def test_every_output_channel_is_documented():
    text = (DOCS / "model_outputs.md").read_text()
    missing = [c for c in (*OUTPUT_CHANNELS, "strain_flap_r", "strain_lag_r", "strain_torsion_r")
               if f"`{c}" not in text]
    assert not missing, missing


def test_the_readme_layout_names_every_module():
    """README's Layout section is the map of the code: every module of the four packages is
    named there (a module added without a place on the map fails here)."""
    import re

    root = DOCS.parent
    readme = (root / "README.md").read_text(encoding="utf-8")
    layout = readme[readme.index("## Layout"):]
    layout = layout[:layout.index("\n## ", 5)]
    missing = [str(f.relative_to(root))
               for package in ("blade_sim", "blade_excitation", "blade_analysis", "blade_tunnel")
               for f in sorted((root / package).rglob("*.py"))
               if f.name != "__init__.py" and not re.search(rf"\b{re.escape(f.stem)}\b", layout)]
    assert not missing, f"modules missing from README's Layout: {missing}"
