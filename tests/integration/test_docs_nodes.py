"""Every declared node parameter and every topic used is documented in msg_docs."""

from __future__ import annotations

from pathlib import Path

import pytest

from blade_analysis.ros.analyzer import AnalyzerNode
from blade_analysis.ros.recorder import RecorderNode
from blade_excitation.ros.excitation import ExcitationNode
from blade_sim.ros import interfaces as itf
from blade_sim.ros.simulator import SimulatorNode

DOCS = Path(__file__).resolve().parents[2] / "msg_docs"


@pytest.mark.parametrize("name,node_class", [("simulator", SimulatorNode),
                                             ("excitation", ExcitationNode),
                                             ("analyzer", AnalyzerNode),
                                             ("recorder", RecorderNode)])
def test_node_parameters_are_documented(ros, tmp_path, name, node_class):
    extra = {"output": str(tmp_path / "bag")} if node_class is RecorderNode else {}
    node = ros.add(node_class, **extra)
    page = (DOCS / "nodes" / f"{name}.md").read_text()
    missing = [p for p in node._parameters
               if p not in ("use_sim_time", "start_type_description_service")
               and f"`{p}`" not in page]
    assert not missing, f"{name}: undocumented parameters {missing}"


def test_every_topic_has_a_page_in_the_index():
    index = (DOCS / "README.md").read_text()
    topics = [v for k, v in vars(itf).items() if k.isupper() and isinstance(v, str)
              and v.startswith("/")]
    assert topics and all(f"`{t}`" in index for t in topics)
