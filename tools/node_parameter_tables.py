"""Print the parameter table of each node from its declared descriptors (for msg_docs/nodes).

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python tools/node_parameter_tables.py
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402

from blade_analysis.ros.analyzer import AnalyzerNode  # noqa: E402
from blade_analysis.ros.recorder import RecorderNode  # noqa: E402
from blade_excitation.ros.excitation import ExcitationNode  # noqa: E402
from blade_sim.ros.simulator import SimulatorNode  # noqa: E402

NODES = {"simulator": SimulatorNode, "excitation": ExcitationNode, "analyzer": AnalyzerNode,
         "recorder": RecorderNode}


def table(node_class: type) -> str:
    ctx = Context()
    rclpy.init(context=ctx, domain_id=99, signal_handler_options=SignalHandlerOptions.NO)
    try:
        from rclpy.parameter import Parameter

        overrides = ([Parameter("output", value="/tmp/_blade_doc_bag_probe")]
                     if node_class is RecorderNode else [])
        node = node_class(context=ctx, parameter_overrides=overrides)
        rows = ["| parameter | type | default | range | live | description |",
                "|---|---|---|---|---|---|"]
        for name in sorted(node._parameters):  # noqa: SLF001
            if name in ("use_sim_time", "start_type_description_service"):
                continue
            desc = node.describe_parameters([name])[0]
            value = node.get_parameter(name).value
            rng = ""
            if desc.floating_point_range:
                r = desc.floating_point_range[0]
                rng = f"{r.from_value:g} … {r.to_value:g}"
            elif desc.integer_range:
                r = desc.integer_range[0]
                rng = f"{r.from_value} … {r.to_value}"
            kind = type(value).__name__
            rows.append(f"| `{name}` | {kind} | `{value!r}` | {rng} | "
                        f"{'no' if desc.read_only else 'yes'} | {desc.description} |")
        node.destroy_node()
        if node_class is RecorderNode:
            import shutil

            shutil.rmtree("/tmp/_blade_doc_bag_probe", ignore_errors=True)
        return "\n".join(rows)
    finally:
        rclpy.try_shutdown(context=ctx)


if __name__ == "__main__":
    names = sys.argv[1:] or list(NODES)
    for n in names:
        print(f"## {n}\n\n{table(NODES[n])}\n")
