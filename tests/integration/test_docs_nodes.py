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


def _topic_names() -> list[str]:
    """Every topic name the interface module declares, relative ones (resolved in the rig's
    namespace, in the default namespace here) made absolute."""
    joints = {itf.CAM_JOINT, itf.TABLE_JOINT, itf.PLUCK_JOINT, itf.AIRSPEED_JOINT,
              itf.SETTING_ANGLE_JOINT, itf.STOP_JOINT, itf.HORIZON_JOINT}
    return sorted({"/" + v.lstrip("/") for k, v in vars(itf).items()
                   if k.isupper() and isinstance(v, str) and "/" in v and " " not in v
                   and v not in joints})


def test_every_declared_topic_has_a_row_in_the_index():
    index = (DOCS / "README.md").read_text()
    topics = _topic_names()
    assert {"/blade/measurements", "/blade/receipts", "/recorder/status", "/clock"} <= set(topics)
    undocumented = [t for t in topics if f"`{t}`" not in index]
    assert not undocumented, f"topics missing from msg_docs/README.md: {undocumented}"


def test_every_topic_the_nodes_use_is_declared_and_documented(ros, tmp_path):
    """What the running nodes publish and subscribe to, read from the ROS graph: each topic is
    one the interface declares and msg_docs lists (rclpy's own topics aside)."""
    nodes = [ros.add(SimulatorNode), ros.add(ExcitationNode), ros.add(AnalyzerNode),
             ros.add(RecorderNode, output=str(tmp_path / "bag"))]
    probe = ros.probe()
    expected = {itf.MEASUREMENTS, itf.EXCITATION_COMMAND, itf.METRICS, itf.RECEIPTS}

    def graph() -> set[str]:
        return {name for name, _types in probe.get_topic_names_and_types()}

    ros.wait_for(lambda: {"/" + t for t in expected} <= graph(),
                 "the nodes' topics to appear in the graph", progress=lambda: str(sorted(graph())))
    used = graph() - {"/parameter_events", "/rosout"}
    assert nodes and not used - set(_topic_names()), sorted(used - set(_topic_names()))
    index = (DOCS / "README.md").read_text()
    assert all(f"`{t}`" in index for t in used), sorted(t for t in used if f"`{t}`" not in index)
