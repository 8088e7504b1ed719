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
