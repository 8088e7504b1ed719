"""RosHarness: a fresh rclpy Context, one executor and helpers, to run nodes in one process.

Used by the campaign runner (``blade-tunnel run``), the integration and e2e tests and
benchmarks/bench_nodes.py. The domain id comes from ROS_DOMAIN_ID (0 if unset; the tests set
one per pytest-xdist worker in tests/conftest.py).

Waiting: :meth:`RosHarness.wait_for` spins until a condition holds (a simulated time reached,
a message or a count arrived) and fails only after a *failsafe* of wall time
(:data:`FAILSAFE`, generous for a machine several times slower than a developer's), naming
what it waited for and how far every node got. Nothing here waits a fixed wall time for
something to happen (tests/README.md).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any, TypeVar

import rclpy
import rclpy.logging
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from ..interface import CLOCK, rig_clock

NodeT = TypeVar("NodeT", bound=Node)

__all__ = ["FAILSAFE", "RosHarness", "WaitTimeout"]

#: Wall seconds a wait may take before it gives up (a failsafe against a hang, not a timing:
#: what is awaited normally comes in a second or two, on a machine three times slower in a few
#: more). ``BLADE_TUNNEL_FAILSAFE`` sets it (s).
FAILSAFE = float(os.environ.get("BLADE_TUNNEL_FAILSAFE", "240"))


class WaitTimeout(TimeoutError):
    """A wait's failsafe fired: the message names what was awaited and how far each node got."""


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

    def add(self, node_class: Callable[..., NodeT], *, namespace: str | None = None,
            remap: dict[str, str] | None = None, **parameters: object) -> NodeT:
        """Create a node in this context with parameter overrides, and add it to the executor.

        ``namespace`` puts it in a namespace (like ``-r __ns:=/rig1``), with the namespace's own
        clock (``/rig1/clock``, as ``run_node`` does) unless ``remap`` says otherwise; ``remap``
        adds remapping rules (like ``-r /clock:=/clock``)."""
        overrides = [Parameter(k, value=v) for k, v in parameters.items()]
        extra: dict[str, Any] = {}
        if namespace and namespace.rstrip("/"):
            extra["namespace"] = namespace
            remap = {CLOCK: rig_clock(namespace), **(remap or {})}
        if remap:
            extra["cli_args"] = ["--ros-args", *[a for old, new in remap.items()
                                                 for a in ("-r", f"{old}:={new}")]]
        node = node_class(context=self.context, parameter_overrides=overrides, **extra)
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def probe(self, name: str = "probe", *, sim_time: bool = True,
              namespace: str | None = None) -> Node:
        """A plain node for test subscriptions and clients (on the namespace's own clock)."""
        extra: dict[str, Any] = {}
        if namespace and namespace.rstrip("/"):
            extra["cli_args"] = ["--ros-args", "-r", f"{CLOCK}:={rig_clock(namespace)}"]
        node = Node(name, context=self.context, namespace=namespace or "",
                    parameter_overrides=[Parameter("use_sim_time", value=sim_time)], **extra)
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
            except Exception as exc:
                if not self.context.ok():
                    raise
                self.callback_errors += 1
                rclpy.logging.get_logger("harness").error(
                    f"a callback failed and was skipped: {' '.join(str(exc).split())}",
                    throttle_duration_sec=1.0)
            if predicate():
                return True
        return predicate()

    def wait_for(self, predicate: Callable[[], bool], what: str, *,
                 failsafe: float | None = None,
                 progress: Callable[[], str] | None = None) -> None:
        """Spin until ``predicate()`` holds. After ``failsafe`` wall seconds (default
        :data:`FAILSAFE`) raise :class:`WaitTimeout` naming ``what`` was awaited and how far
        things got (``progress()``, default :meth:`status`)."""
        limit = FAILSAFE if failsafe is None else failsafe
        start = time.monotonic()
        if self.spin_until(predicate, limit):
            return
        state = progress() if progress is not None else self.status()
        raise WaitTimeout(f"waited {time.monotonic() - start:.0f} s of wall time for {what}; "
                          f"{state}")

    def wait_for_sim_time(self, simulator: Node, t: float, **kwargs: object) -> None:
        """Spin until ``simulator``'s rig has reached simulated time ``t`` [s] (or finished)."""
        rig = simulator.rig  # type: ignore[attr-defined]
        self.wait_for(lambda: rig.time >= t - 1e-9 or rig.finished,
                      f"the simulator to reach t = {t:g} s", **kwargs)

    def spin_for(self, seconds: float) -> None:
        """Spin for a fixed wall time: for benchmarks, which measure over one (a test waits
        for an event instead: :meth:`wait_for`; tests/README.md)."""
        deadline = time.monotonic() + seconds
        self.spin_until(lambda: time.monotonic() >= deadline, seconds + 1.0)

    def jitter(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall time: a delivery delay made on purpose (e.g. random, to
        shuffle what arrives when). What a test checks must not depend on it; waiting *for*
        something is :meth:`wait_for`."""
        deadline = time.monotonic() + seconds
        self.spin_until(lambda: time.monotonic() >= deadline, seconds + 1.0)

    def stall(self, seconds: float) -> None:
        """Hold this process for ``seconds`` of wall time without spinning (no callback, no
        timer runs): a stalled or preempted process, on purpose."""
        time.sleep(seconds)

    def status(self) -> str:
        """How far each node has got (simulated time, samples, points, records), for the
        message of a wait that gave up."""
        parts = []
        for node in self.nodes:
            rig = getattr(node, "rig", None)
            if rig is not None:
                parts.append(f"{node.get_name()} at t = {rig.time:.3f} s "
                             f"({getattr(node, 'samples_published', 0)} samples published"
                             f"{', finished' if rig.finished else ''})")
            elif hasattr(node, "received") and hasattr(node, "points_published"):
                parts.append(f"{node.get_name()} received {node.received} samples, "
                             f"published {node.points_published} points")
            elif hasattr(node, "bags") and hasattr(node, "received"):
                parts.append(f"{node.get_name()} received {node.received} messages")
        return "; ".join(parts) or "no node reports progress"

    def remove(self, node: Node) -> None:
        """Take a node out of the executor and destroy it (a recorder closes its bag)."""
        self.executor.remove_node(node)
        self.nodes.remove(node)
        # let the executor rebuild its wait set, releasing the node's handles, before destroying
        self.executor.spin_once(timeout_sec=0.05)
        node.destroy_node()

    def pause(self, simulator: Node, *subscribers: Callable[[], bool]) -> None:
        """Stop the simulator's clock (rate factor ~0) and spin until each of ``subscribers``
        (e.g. "the recorder has written every published sample") holds."""
        simulator.set_parameters([Parameter("rate_factor", value=1e-9)])
        for done in subscribers:
            self.wait_for(done, "the subscribers to receive what the paused simulator published")

    def close(self) -> None:
        # shut the executor down first: its pending callback iterator holds the nodes' handles
        self.executor.shutdown(timeout_sec=2.0)
        for node in self.nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)
