"""The ``replay`` node: publishes a bag's messages on their topics, owning time like the rig.

Serialized messages are published unchanged (raw) with the recorded offered QoS, at the
original timing × ``rate_factor`` (0 = as fast as possible), with ``/clock`` from the bag time,
a topic filter, start/stop offsets and loop. Any ROS tool consumes the replay as if it were live.
Interface: msg_docs/nodes/replay.md.
"""

from __future__ import annotations

import importlib
import time
from pathlib import Path

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock

from blade_sim.ros import interfaces as itf

from ..bag import BagError, read_error

__all__ = ["ReplayNode", "main"]

#: Wall seconds between the last message and the exit (reliable delivery of the tail).
EXIT_GRACE = 1.0


class ReplayNode(Node):
    """Plays a rosbag2 bag back onto its topics."""

    @staticmethod
    def declare_node_parameters(node: Node) -> None:
        """Every parameter of the node, with its description and range (also for --help)."""
        d = ParameterDescriptor

        def ranged(low: float, high: float) -> list[FloatingPointRange]:
            return [FloatingPointRange(from_value=low, to_value=high, step=0.0)]

        node.declare_parameter("bag", "", d(description="bag directory", read_only=True))
        node.declare_parameter("rate_factor", 1.0, d(
            description="bag seconds per wall second; 0 = as fast as possible", read_only=True,
            floating_point_range=ranged(0.0, 1000.0)))
        node.declare_parameter("topics", [""], d(description="topics to play; [''] = all",
                                                 read_only=True))
        node.declare_parameter("start_offset", 0.0, d(description="skip this much bag time [s]",
                                                      read_only=True,
                                                      floating_point_range=ranged(0.0, 1e9)))
        node.declare_parameter("stop_offset", 0.0, d(
            description="stop this long after the bag start [s]; 0 = the end", read_only=True,
            floating_point_range=ranged(0.0, 1e9)))
        node.declare_parameter("loop", False, d(description="start again at the end (else the "
                                                "node exits when the bag has been played)",
                                                read_only=True))
        node.declare_parameter("publish_clock", True, d(description="publish /clock from bag time",
                                                        read_only=True))
        node.declare_parameter("wait_for_subscribers", 0, d(
            description="do not start until one of the replayed topics has this many "
                        "subscribers matched (then 0.5 s more for the match to settle)",
            read_only=True, integer_range=[IntegerRange(from_value=0, to_value=100, step=1)]))

    def __init__(self, **kwargs: object) -> None:
        super().__init__("replay", **kwargs)
        self.declare_node_parameters(self)
        p = lambda n: self.get_parameter(n).value  # noqa: E731
        path = Path(p("bag"))
        wanted = [t for t in p("topics") if t]
        self.rate = p("rate_factor")
        self.loop = p("loop")
        try:
            self._load(path, wanted, p("start_offset"), p("stop_offset"))
        except BagError:
            raise
        except Exception as exc:  # rosbags raises its own types for truncated or corrupt bags
            raise read_error(path, "the bag", exc) from exc
        self.pub_clock = (self.create_publisher(Clock, itf.CLOCK, itf.CLOCK_QOS)
                          if p("publish_clock") else None)
        self.published = 0
        self.finished = not self.messages
        self._index = 0
        self._t0 = self.messages[0][0] if self.messages else 0
        self._exit_at: float | None = time.monotonic() + EXIT_GRACE if self.finished else None
        self._wanted = int(p("wait_for_subscribers"))
        self._start_at: float | None = None if self._wanted else time.monotonic()
        self._wall0 = time.monotonic()
        self.create_timer(0.002, self._tick)
        self.get_logger().info(f"replaying {len(self.messages)} messages from {path}")

    def _load(self, path: Path, wanted: list[str], start_offset: float,
              stop_offset: float) -> None:
        if not path.is_dir():
            raise BagError(f"{path} is not a bag directory")
        with Reader(path) as reader:
            conns = [c for c in reader.connections
                     if (not wanted or c.topic in wanted) and c.topic != itf.CLOCK]
            start = reader.start_time + int(start_offset * 1e9)
            stop = reader.start_time + int(stop_offset * 1e9) if stop_offset else None
            self.messages = [(t, c.topic, bytes(raw)) for c, t, raw in
                             reader.messages(connections=conns, start=start, stop=stop)]
            self._topic_publishers = {}
            for c in conns:
                qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                                 reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.VOLATILE)
                offered = getattr(c.ext, "offered_qos_profiles", None)   # rosbag2 only
                if offered:
                    if offered[0].reliability == QosReliability.BEST_EFFORT:
                        qos.reliability = ReliabilityPolicy.BEST_EFFORT
                    if offered[0].durability == QosDurability.TRANSIENT_LOCAL:
                        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
                package, _kind, name = c.msgtype.split("/")
                msg_class = getattr(importlib.import_module(f"{package}.msg"), name)
                self._topic_publishers[c.topic] = self.create_publisher(msg_class, c.topic, qos)

    @property
    def exit_requested(self) -> bool:
        """The bag has been played (and its last messages had time to be delivered): the
        process exits, as ``ros2 bag play`` does (not with ``loop``)."""
        return self._exit_at is not None and time.monotonic() >= self._exit_at

    def _tick(self) -> None:
        if self.finished:
            return
        if self._start_at is None:
            matched = max((pub.get_subscription_count()
                           for pub in self._topic_publishers.values()), default=0)
            if matched < self._wanted:
                return
            self._start_at = time.monotonic() + 0.5   # let the readers' side of the match settle
        if time.monotonic() < self._start_at:
            self._wall0 = time.monotonic()
            return
        if self.rate == 0.0:
            target = None
        else:
            target = self._t0 + (time.monotonic() - self._wall0) * self.rate * 1e9
        burst = 0
        while self._index < len(self.messages) and burst < 100:  # below the QoS depth
            t, topic, raw = self.messages[self._index]
            if target is not None and t > target:
                break
            self._topic_publishers[topic].publish(raw)
            self._index += 1
            self.published += 1
            burst += 1
            last = t
        if burst and self.pub_clock is not None:
            msg = Clock()
            itf.seconds_to_stamp(last * 1e-9, msg.clock)
            self.pub_clock.publish(msg)
        if self._index >= len(self.messages):
            if self.loop:
                self._index, self._wall0 = 0, time.monotonic()
            else:
                self.finished = True
                self._exit_at = time.monotonic() + EXIT_GRACE
                self.get_logger().info(f"replay finished: {self.published} messages")


def main(args: list[str] | None = None) -> int:
    """``ros2 run blade_analysis replay`` / ``blade-replay``."""
    return itf.run_node(ReplayNode, args, package="blade_analysis", executable="replay")


if __name__ == "__main__":
    raise SystemExit(main())
