"""The ``recorder`` node: the rig's tape recorder, writing rosbag2 bags with ``rosbags``.

Raw subscriptions store the serialized bytes exactly as received, with each topic's offered
QoS, message definition and type hash. Topics are the ``topics`` parameter, or every topic seen
(re-discovered every ``discovery_period``). Bag timestamps are the reception time on the node
clock (sim time by default, as ``ros2 bag record --use-sim-time``). The bag gets custom metadata:
software version, git commit, the blade file's contents and a free ``metadata`` string. SIGINT
and SIGTERM close the bag cleanly. A chunk (mcap, with its CRC) or transaction (sqlite3) is
written at least every ``chunk_duration`` of bag time and of wall time, so after a SIGKILL
``blade-tunnel bag recover`` restores all but at most that much. Interface: msg_docs/nodes/recorder.md.
"""

from __future__ import annotations

import functools
import importlib
import subprocess
from typing import Any
from datetime import datetime, timezone
from importlib import metadata as importlib_metadata
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from blade_sim import wire
from blade_sim.errors import shorten
from blade_sim.ros import interfaces as itf

from ..bag import FLOAT64_MULTI_ARRAY, JOINT_STATE_TYPE, TYPESTORE, BagError, BagWriter, JointStateEncoder, qos_from_profile
from ..completion import SampleCompletion, header_stamp_ns

__all__ = ["RecorderNode", "main"]

_SKIP = ("/rosout", "/parameter_events")
#: Wall seconds between two ``recorder/status`` messages.
STATUS_PERIOD = 0.5


def _message_class(type_name: str) -> type:
    """``sensor_msgs/msg/JointState`` → the rclpy message class."""
    package, _kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def software_version() -> tuple[str, str]:
    """(distribution version, git commit of the source tree or 'unknown')."""
    try:
        version = importlib_metadata.version("blade-tunnel")
    except importlib_metadata.PackageNotFoundError:
        version = "unknown"
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                                cwd=Path(__file__).resolve().parent, timeout=5,
                                check=False).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        commit = "unknown"
    return version, commit


class RecorderNode(Node):
    """Records topics to a rosbag2 bag."""

    @staticmethod
    def declare_node_parameters(node: Node) -> None:
        """Every parameter of the node, with its description (also for --help)."""
        d = ParameterDescriptor
        stamp = datetime.now(timezone.utc).strftime("%Y%m%d_%H%M%S")
        node.declare_parameter("output", f"blade_bag_{stamp}", d(
            description="bag directory (must not exist)", read_only=True))
        node.declare_parameter("storage", "mcap", d(description="mcap | sqlite3", read_only=True))
        node.declare_parameter("compress", False, d(
            description="zstd (mcap STORAGE mode / sqlite3 FILE mode)", read_only=True))
        node.declare_parameter("topics", [""], d(
            description="topics to record (relative names resolve in the node's namespace); "
                        "[''] = all discovered", read_only=True))
        node.declare_parameter("discovery_period", 0.5, d(
            description="wall seconds between topic discovery", read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=60.0, step=0.0)]))
        node.declare_parameter("chunk_duration", 0.5, d(
            description="seconds of bag time per chunk (mcap) or transaction (sqlite3): "
                        "what a SIGKILL can lose at most; also flushed every this many wall "
                        "seconds", read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.05, to_value=60.0, step=0.0)]))
        node.declare_parameter("split_duration", 0.0, d(
            description="start a new bag after this many seconds of bag time; 0 = never",
            read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1e7, step=0.0)]))
        node.declare_parameter("split_size", 0, d(
            description="start a new bag after this many bytes; 0 = never", read_only=True,
            integer_range=[IntegerRange(from_value=0, to_value=2**62, step=1)]))
        node.declare_parameter("blade_file", "", d(
            description="blade file whose contents go into the bag metadata", read_only=True))
        node.declare_parameter("metadata", "", d(
            description="free text (e.g. JSON) stored as custom metadata", read_only=True))
        node.declare_parameter("expand_blocks", True, d(
            description="also write each sample of a recorded measurement block as a "
                        "sensor_msgs/JointState on blade/measurements (plottable in PlotJuggler "
                        "and Foxglove; no extra DDS traffic)", read_only=True))
        node.declare_parameter("parameter_nodes", ["simulator", "excitation", "analyzer"], d(
            description="nodes whose parameters are stored in the bag metadata (as JSON)",
            read_only=True))

    def __init__(self, **kwargs: object) -> None:
        super().__init__("recorder", **kwargs)
        self.declare_node_parameters(self)
        p = lambda n: self.get_parameter(n).value  # noqa: E731
        self.output = Path(p("output"))
        self.storage, self.compress = p("storage"), p("compress")
        # relative names resolve in this node's namespace: a recorder in /rig1 records /rig1's
        self.wanted = [self.resolve_topic_name(t) for t in p("topics") if t]
        self.split_duration, self.split_size = p("split_duration"), p("split_size")
        self.bags: list[Path] = []
        self._writer: BagWriter | None = None
        self._bag_start_ns: int | None = None
        self._subscribed: dict[str, tuple[str, list]] = {}
        self._source_only: set[str] = set()       # subscribed to complete another topic only
        self._derived: dict[str, str] = {}        # block topic → per-sample topic in the bag
        # per-sample topic → its merge of per-sample messages and blocks (written whole)
        self._completion: dict[str, SampleCompletion] = {}
        self._encoders: dict[tuple[str, ...], JointStateEncoder] = {}
        self.expand_blocks = bool(p("expand_blocks"))
        self.received = 0
        self.failed: str | None = None        # why recording stopped (a full disk), if it did
        self.exit_status = 0
        self._clock_ns: int | None = None    # the last clock reading a message was logged at
        self._counts: dict[str, int] = {}
        self.run_parameters: dict[str, dict[str, object]] = {}
        self._parameter_clients = {
            name: AsyncParameterClient(self, name)
            for name in p("parameter_nodes") if name and name != self.get_name()}
        self._pending: dict[str, object] = {}
        self.chunk_duration = float(p("chunk_duration"))
        self._open_bag()
        # what is buffered reaches the disk also when bag time stands still (a paused rig)
        self.create_timer(self.chunk_duration, self._flush,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        # discovery runs on the steady clock: with sim time and a rig waiting for this recorder
        # (wait_for_subscribers), /clock does not advance until the recorder has subscribed
        self.create_timer(p("discovery_period"), self._discover,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        # what has been written, for whoever must know the bag is complete before stopping it
        # (the campaign runner with --processes); also `ros2 topic echo /recorder/status`
        self.pub_status = self.create_publisher(DiagnosticArray, itf.RECORDER_STATUS,
                                                itf.STATUS_QOS)
        self.receipts = itf.Receipts(self)     # what it has taken: the rig's flow control
        self.create_timer(STATUS_PERIOD, self.publish_status,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._discover()
        self.get_logger().info(f"recording to {self.output} ({self.storage})")

    # ------------------------------------------------------------------ bag handling
    def _open_bag(self) -> None:
        path = self.output if not (self.split_duration or self.split_size) else \
            self.output.with_name(f"{self.output.name}_{len(self.bags)}")
        try:
            self._writer = BagWriter(path, storage=self.storage, compress=self.compress,
                                     chunk_duration=self.chunk_duration)
        except BagError as exc:
            self.get_logger().error(str(exc))
            raise
        self.bags.append(path)
        version, commit = software_version()
        self._writer.set_metadata("blade_tunnel.version", version)
        self._writer.set_metadata("blade_tunnel.git_commit", commit)
        self._writer.set_metadata("blade_tunnel.metadata", self.get_parameter("metadata").value)
        blade = self.get_parameter("blade_file").value
        if blade:
            from blade_sim.params import load_blade, shipped_blade_path

            try:
                path_blade = Path(blade) if Path(blade).exists() else shipped_blade_path(blade)
                self._writer.set_metadata("blade_tunnel.blade_file", path_blade.read_text())
                load_blade(path_blade)  # validate, so that the bag names a usable blade
            except (OSError, ValueError) as exc:
                self.get_logger().error(shorten(f"blade_file {blade!r} not stored: {exc}"))
        for topic, (type_name, qos) in self._subscribed.items():
            if topic not in self._source_only:
                self._writer.add_topic(topic, type_name, qos)
        for topic in set(self._derived.values()) - set(self._subscribed):
            self._add_derived(topic)
        self._bag_start_ns = None

    def _flush(self) -> None:
        if self._writer is not None and not self._writer.closed:
            try:
                self._writer.flush()
            except OSError as exc:
                self._fail(exc)

    def _fail(self, exc: OSError) -> None:
        """A write failed (a full disk, an I/O error): say so once, in one line, close what the
        bag holds (or say how to recover it), and end: a node of its own exits with status 1,
        the campaign runner stops the run (``failed``, and the ``error`` key of
        recorder/status)."""
        import errno

        if self.failed is not None:
            return
        why = {errno.ENOSPC: "disk full", errno.EDQUOT: "disk quota exceeded",
               errno.EIO: "I/O error", errno.EROFS: "read-only file system"}.get(
                   exc.errno or 0, exc.strerror or str(exc))
        when = (self._clock_ns or 0) * 1e-9
        try:
            if self._writer is not None:
                self._writer.close()
            kept = "the bag so far is closed and readable"
        except Exception:  # noqa: BLE001  (the disk takes nothing more: metadata.yaml too)
            kept = "`blade-tunnel bag recover` restores what reached the disk"
        self.failed = (f"{why} writing {self.bags[-1] if self.bags else self.output}: recording "
                       f"stopped at t = {when:.3f} s; {kept}")
        self.get_logger().error(self.failed)
        self.publish_status()
        self.exit_status = 1
        self.exit_requested = True

    def _rotate(self) -> None:
        assert self._writer is not None
        self.close()
        self.get_logger().info(f"split: closed {self.bags[-1]}")
        self._open_bag()

    def _fetch_parameters(self) -> None:
        """Ask each ``parameter_nodes`` node once for all its parameters (asynchronously)."""
        for name, client in self._parameter_clients.items():
            if name in self.run_parameters or name in self._pending:
                continue
            if not client.services_are_ready():
                continue
            future = client.list_parameters()
            self._pending[name] = future
            future.add_done_callback(lambda f, n=name: self._on_list(n, f))

    def _on_list(self, name: str, future: object) -> None:
        names = list(future.result().result.names)  # type: ignore[attr-defined]
        get = self._parameter_clients[name].get_parameters(names)
        get.add_done_callback(lambda f, n=name, ns=names: self._on_values(n, ns, f))

    def _on_values(self, name: str, names: list[str], future: object) -> None:
        values = future.result().values  # type: ignore[attr-defined]
        self.run_parameters[name] = {
            n: parameter_value_to_python(v) for n, v in zip(names, values)}
        self._pending.pop(name, None)

    def _block_source_of(self, topic: str) -> str | None:
        """The per-sample topic a measurement-block topic completes, if that per-sample topic
        is recorded (then the blocks are subscribed even when not recorded themselves)."""
        if not topic.endswith("/" + itf.MEASUREMENT_BLOCKS):
            return None
        samples = topic[:-len(itf.MEASUREMENT_BLOCKS)] + itf.MEASUREMENTS
        return samples if not self.wanted or samples in self.wanted else None

    def _discover(self) -> None:
        self._fetch_parameters()
        # per-sample topics first: a rig's block topic then completes its per-sample topic
        found = sorted(self.get_topic_names_and_types(),
                       key=lambda entry: entry[0].endswith("/" + itf.MEASUREMENT_BLOCKS))
        for topic, types in found:
            if topic in self._subscribed or topic in _SKIP \
                    or topic.endswith(("/" + itf.RECORDER_STATUS, "/" + itf.RECEIPTS)):
                continue
            source_only = bool(self.wanted) and topic not in self.wanted
            if source_only and self._block_source_of(topic) not in self._subscribed:
                continue
            type_name = types[0]
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
            latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
            depth = max(1000, max(i.qos_profile.depth for i in infos))
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                             reliability=ReliabilityPolicy.RELIABLE if reliable
                             else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                             else DurabilityPolicy.VOLATILE)
            # what rosbag2 stores: the publishers' offered QoS, one profile per publisher
            offered = [qos_from_profile(i.qos_profile) for i in infos]
            try:
                msg_class = _message_class(type_name)
            except (ImportError, AttributeError, ValueError):
                self.get_logger().warn(f"cannot record {topic}: unknown type {type_name}")
                continue
            assert self._writer is not None
            if not source_only:
                try:
                    self._writer.add_topic(topic, type_name, offered)
                except BagError as exc:
                    self.get_logger().warn(str(exc))
                    continue
            self._subscribed[topic] = (type_name, offered)
            if source_only:
                self._source_only.add(topic)
            self._expansion(topic)
            sub = self.create_subscription(msg_class, topic,
                                           functools.partial(self._on_message, topic), qos,
                                           raw=True)
            self.get_logger().info(f"recording {sub.topic_name} ({type_name})")

    def _expansion(self, topic: str) -> None:
        """The per-sample topic of a rig's namespace is written from its measurement blocks:

        * recorded itself, it is *completed* from the blocks (:class:`~blade_analysis.
          completion.SampleCompletion`): a per-sample message lost by a subscriber that fell
          behind is written from its block, so the bag holds every sample;
        * not recorded but the blocks are (with ``expand_blocks``), the samples of each block
          also go into the bag one message each, as the per-sample topic: every channel can
          then be plotted against time."""
        if not topic.endswith("/" + itf.MEASUREMENT_BLOCKS):
            if topic.endswith("/" + itf.MEASUREMENTS):
                self._completion.setdefault(topic, SampleCompletion())
            return
        samples = topic[:-len(itf.MEASUREMENT_BLOCKS)] + itf.MEASUREMENTS
        if samples in self._subscribed:
            self._derived[topic] = samples
            self._completion.setdefault(samples, SampleCompletion()).use_blocks()
        elif self.expand_blocks and topic not in self._source_only:
            self._derived[topic] = samples
            self._add_derived(samples)
            self._completion.setdefault(samples, SampleCompletion()).use_blocks()

    def _add_derived(self, topic: str) -> None:
        assert self._writer is not None
        self._writer.add_topic(topic, JOINT_STATE_TYPE, [qos_from_profile(itf.MEASUREMENT_QOS)])

    def _on_message(self, topic: str, raw: bytes) -> None:
        try:
            self._take(topic, raw)
        except OSError as exc:
            self._fail(exc)

    def _take(self, topic: str, raw: bytes) -> None:
        if self._writer is None or self._writer.closed:
            return
        now = self._log_time()
        if self._bag_start_ns is None:
            self._bag_start_ns = now
        if ((self.split_duration and now - self._bag_start_ns >= self.split_duration * 1e9)
                or (self.split_size and self._writer.bytes >= self.split_size)):
            self._rotate()
            self._bag_start_ns = now
        self.received += 1
        completion = self._completion.get(topic)
        if completion is not None:           # a per-sample topic: through its completion
            try:
                stamp = header_stamp_ns(raw)
            except ValueError:
                stamp = None
            if stamp is not None:
                self.receipts.heard(stamp)
                self._write_completed(topic, completion.sample(stamp, raw))
                return
        if topic.endswith("/" + itf.MEASUREMENT_BLOCKS) and topic not in self._derived:
            self._receipt_of_block(raw)
        if topic not in self._source_only:
            self._writer.write(topic, now, raw)
            self._counts[topic] = self._counts.get(topic, 0) + 1
        derived = self._derived.get(topic)
        if derived is not None:
            self._write_samples(derived, raw)

    def _log_time(self) -> int:
        """The bag time of a message received now: the node's clock. (A second /clock source
        still moves it: a filter that rejected leaps froze the log time for good after one
        legitimate leap of a fast rig, so it was taken out; see the closing note of issue 28.)"""
        now = self.get_clock().now().nanoseconds
        if now:
            self._clock_ns = now
        return now

    def _receipt_of_block(self, raw: bytes) -> None:
        """The newest sample of a block recorded as it came (not expanded), for the receipts."""
        try:
            msg: Any = TYPESTORE.deserialize_cdr(raw, FLOAT64_MULTI_ARRAY)
            width = int(msg.layout.dim[1].size)
            if width > 0 and len(msg.data) >= width:
                self.receipts.heard(itf.seconds_to_ns(float(msg.data[-width])))
        except Exception:  # noqa: BLE001  (a malformed block: recorded, not receipted)
            return

    def _write_completed(self, topic: str, due: list[tuple[int, bytes]]) -> None:
        """Samples of a per-sample topic, each logged at its own stamp."""
        if due:
            assert self._writer is not None
            for stamp, raw in due:
                self._writer.write(topic, stamp, raw)
            self._counts[topic] = self._counts.get(topic, 0) + len(due)

    def _write_samples(self, topic: str, raw: bytes) -> None:
        """Each row of a measurement block as a JointState at its own stamp."""
        try:
            names, rows = wire.block_rows(TYPESTORE.deserialize_cdr(raw, FLOAT64_MULTI_ARRAY))
            wire.check_samples(names, rows)   # what the analyzer would drop is not expanded
        except Exception as exc:  # noqa: BLE001  (the block itself is recorded as it came)
            self.get_logger().warning(shorten(f"a measurement block not expanded: {exc}"),
                                      throttle_duration_sec=5.0)
            return
        key = tuple(names)
        encoder = self._encoders.get(key)
        if encoder is None:
            encoder = self._encoders[key] = JointStateEncoder(names, itf.FRAME_ID)
        stamps = np.rint(rows[:, 0] * 1e9).astype(np.int64)
        if stamps.size:
            self.receipts.heard(int(stamps[-1]))
        assert self._writer is not None
        encoded = encoder.encode_array(stamps, rows[:, 1:])
        completion = self._completion.get(topic)
        if completion is not None:
            self._write_completed(topic, completion.block(
                stamps.tolist(), [row.tobytes() for row in encoded]))
            return
        self._writer.write_many(topic, stamps, encoded)
        self._counts[topic] = self._counts.get(topic, 0) + len(stamps)

    def count(self, topic: str) -> int:
        """Messages of ``topic`` (a relative name resolves in this node's namespace) written."""
        return self._counts.get(self.resolve_topic_name(topic), 0)

    def publish_status(self) -> None:
        """``recorder/status``: the bag, the messages received and, per topic (resolved), the
        messages written (keys ``count.<topic>``)."""
        status = DiagnosticStatus(level=DiagnosticStatus.OK if self.failed is None
                                  else DiagnosticStatus.ERROR, name="blade_analysis: recorder",
                                  hardware_id="recorder", message=str(self.bags[-1]))
        status.values = [KeyValue(key="received", value=str(self.received)),
                         *[KeyValue(key=f"count.{t}", value=str(n))
                           for t, n in sorted(self._counts.items())],
                         *([KeyValue(key="error", value=self.failed)] if self.failed else [])]
        self.pub_status.publish(DiagnosticArray(status=[status]))

    def latest_sample_ns(self, topic: str = itf.MEASUREMENTS) -> int:
        """The newest sample stamp [ns] heard for a per-sample topic (from its own messages or
        its blocks; held or written), -1 if none."""
        completion = self._completion.get(self.resolve_topic_name(topic))
        return -1 if completion is None else completion.newest_heard

    def close(self) -> None:
        """Store the run parameters and close the current bag (writes metadata.yaml)."""
        if self._writer is not None and not self._writer.closed:
            import json

            for topic, completion in self._completion.items():   # the samples after the
                self._write_completed(topic, completion.close())  # last block

            self._writer.set_metadata("blade_tunnel.parameters",
                                      json.dumps(self.run_parameters, sort_keys=True, default=str))
            self._writer.close()

    def release(self) -> None:
        """Close the bag (run_node calls it before rclpy's teardown); idempotent."""
        try:
            self.close()
        except OSError as exc:
            self._fail(exc)

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """``ros2 run blade_analysis recorder`` / ``blade-recorder``."""
    return itf.run_node(RecorderNode, args, sim_time=True, package="blade_analysis",
                        executable="recorder")


if __name__ == "__main__":
    raise SystemExit(main())


