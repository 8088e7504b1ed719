"""RosHarness: a fresh rclpy Context, one executor and helpers, to run nodes in one process.

Used by the campaign runner (``blade-tunnel run``), the integration and e2e tests and
benchmarks/bench_nodes.py. The domain id comes from ROS_DOMAIN_ID (0 if unset; the tests set
one per pytest-xdist worker in tests/conftest.py).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

import rclpy
import rclpy.logging
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

__all__ = ["RosHarness"]


class RosHarness:
    """Nodes, an executor and helpers for one test."""

    def __init__(self, args: list[str] | None = None) -> None:
        self.context = Context()
        rclpy.init(args=args, context=self.context,
                   domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0),
                   signal_handler_options=SignalHandlerOptions.NO)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes: list[Node] = []
        self.callback_errors = 0

    def add(self, node_class: type, *, namespace: str | None = None,
            remap: dict[str, str] | None = None, **parameters: object) -> Node:
        """Create a node in this context with parameter overrides, and add it to the executor.

        ``namespace`` puts it in a namespace (like ``-r __ns:=/rig1``); ``remap`` adds remapping
        rules (like ``-r /clock:=/rig1/clock``)."""
        overrides = [Parameter(k, value=v) for k, v in parameters.items()]
        extra: dict[str, object] = {}
        if namespace:
            extra["namespace"] = namespace
        if remap:
            extra["cli_args"] = ["--ros-args", *[a for old, new in remap.items()
                                                 for a in ("-r", f"{old}:={new}")]]
        node = node_class(context=self.context, parameter_overrides=overrides, **extra)
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def probe(self, name: str = "probe", *, sim_time: bool = True,
              namespace: str | None = None) -> Node:
        """A plain node for test subscriptions and clients."""
        node = Node(name, context=self.context, namespace=namespace or "",
                    parameter_overrides=[Parameter("use_sim_time", value=sim_time)])
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def spin_until(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Spin until ``predicate()`` holds or ``timeout`` wall seconds pass.

        A callback that raises is logged (at most once a second) and skipped, as in a node's
        own process (``run_node``): one bad message must not end a campaign."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                self.executor.spin_once(timeout_sec=0.01)
            except (KeyboardInterrupt, SystemExit):
                raise
            except Exception as exc:  # noqa: BLE001
                if not self.context.ok():
                    raise
                self.callback_errors += 1
                rclpy.logging.get_logger("harness").error(
                    f"a callback failed and was skipped: {' '.join(str(exc).split())}",
                    throttle_duration_sec=1.0)
            if predicate():
                return True
        return predicate()

    def spin_for(self, seconds: float) -> None:
        """Spin for a fixed wall time."""
        self.spin_until(lambda: False, seconds)

    def remove(self, node: Node) -> None:
        """Take a node out of the executor and destroy it (a recorder closes its bag)."""
        self.executor.remove_node(node)
        self.nodes.remove(node)
        # let the executor rebuild its wait set, releasing the node's handles, before destroying
        self.executor.spin_once(timeout_sec=0.05)
        node.destroy_node()

    def pause(self, simulator: Node, drain: float = 0.5) -> None:
        """Stop the simulator's clock (rate factor ~0) and let queued messages drain."""
        simulator.set_parameters([Parameter("rate_factor", value=1e-6)])
        self.spin_for(drain)

    def close(self) -> None:
        # shut the executor down first: its pending callback iterator holds the nodes' handles
        self.executor.shutdown(timeout_sec=2.0)
        for node in self.nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)
