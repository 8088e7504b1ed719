"""The parameter table of each node, from its declarations (for msg_docs/nodes/<node>.md).

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python tools/node_parameter_tables.py
      [--write] [NODE ...]
``--write`` replaces the table in each node's page (the one headed ``| parameter |``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from blade_analysis.ros.analyzer import AnalyzerNode
from blade_analysis.ros.recorder import RecorderNode
from blade_analysis.ros.replay import ReplayNode
from blade_excitation.ros.excitation import ExcitationNode
from blade_sim.ros.simulator import SimulatorNode

NODES = {"simulator": SimulatorNode, "excitation": ExcitationNode, "analyzer": AnalyzerNode,
         "recorder": RecorderNode, "replay": ReplayNode}
DOCS = Path(__file__).resolve().parents[1] / "msg_docs" / "nodes"
#: Defaults that depend on the moment (shown as what they mean).
SHOWN = {("recorder", "output"): "`'blade_bag_<UTC date>_<time>'`"}


def table(name: str) -> str:
    """The Markdown table of one node's parameters (declared on a bare node: no side effects)."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=99, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = Node(f"{name}_doc", context=ctx, start_parameter_services=False)
        NODES[name].declare_node_parameters(node)
        rows = ["| parameter | type | default | range | live | description |",
                "|---|---|---|---|---|---|"]
        for parameter in sorted(node._parameters):  # noqa: SLF001
            if parameter in ("use_sim_time", "start_type_description_service"):
                continue
            desc = node.describe_parameters([parameter])[0]
            value = node.get_parameter(parameter).value
            rng = ""
            if desc.floating_point_range:
                r = desc.floating_point_range[0]
                rng = f"{r.from_value:g} … {r.to_value:g}"
            elif desc.integer_range:
                r = desc.integer_range[0]
                rng = f"{r.from_value} … {r.to_value}"
            kind = type(value).__name__
            shown = SHOWN.get((name, parameter), f"`{value!r}`")
            rows.append(f"| `{parameter}` | {kind} | {shown} | {rng} | "
                        f"{'no' if desc.read_only else 'yes'} | {desc.description} |")
        node.destroy_node()
        return "\n".join(rows)
    finally:
        rclpy.try_shutdown(context=ctx)


def write(name: str) -> None:
    """Replace the parameter table of msg_docs/nodes/<name>.md."""
    page = DOCS / f"{name}.md"
    lines = page.read_text(encoding="utf-8").splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| parameter |"))
    end = start
    while end < len(lines) and lines[end].startswith("|"):
        end += 1
    lines[start:end] = table(name).splitlines()
    page.write_text("\n".join(lines) + "\n", encoding="utf-8")


if __name__ == "__main__":
    arguments = sys.argv[1:]
    update = "--write" in arguments
    names = [a for a in arguments if a != "--write"] or list(NODES)
    for n in names:
        if update:
            write(n)
        else:
            print(f"## {n}\n\n{table(n)}\n")
