"""rosbag2 bags through the ``rosbags`` library: writing, reading, info, recovery, offline analysis.

No rclpy here: serialized messages come in as bytes (the recorder node passes what its raw
subscriptions received, unchanged) and go out as bytes (the replay node publishes them raw).

* :class:`BagWriter` — one rosbag2 bag (metadata v9, mcap by default, sqlite3 optional, optional
  zstd in mcap STORAGE mode so independent readers still work), with per-topic offered QoS,
  message definitions and type hashes from the Jazzy type store, and custom run metadata.
* :func:`bag_info` — topics, counts, duration and the custom metadata.
* :func:`read_measurements` — the ``/blade/measurements`` samples as arrays.
* :func:`recover` — for a bag whose recorder was killed (no footer, no metadata.yaml): scans the
  mcap records, keeps every complete schema, channel and message that reached the disk, and
  writes a readable bag next to it, in the spirit of ``ros2 bag reindex``.
* :func:`analyze_bag` — runs the analyzer's own pipeline (:class:`~blade_analysis.rolling.
  RollingAnalyzer`, same window and update schedule, driven by the same stamps) over a bag.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import CompressionFormat, CompressionMode, Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from blade_sim.interface import MEASUREMENT_BLOCKS, MEASUREMENTS, PROGRAMME_STATUS, matches_topic
from blade_sim.wire import ProgrammeMark, block_rows, check_samples, decode_programme_keys

from .points import (PointSettings, TestPoint,
                     point_keys, prediction_keys)
from .rolling import format_metrics
from .stream import StreamAnalyzer, StreamSettings

__all__ = ["BagError", "BagWriter", "DamagedChunk", "StatusRecord", "analyze_bag", "bag_info",
           "check_chunks", "iter_messages",
           "read_measurements", "read_status_records", "recover", "MEASUREMENTS_TOPIC"]

MEASUREMENTS_TOPIC = MEASUREMENTS
PROGRAMME_TOPIC = PROGRAMME_STATUS
BLOCKS_TOPIC = MEASUREMENT_BLOCKS
FLOAT64_MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


class BagError(ValueError):
    """A bag cannot be written, read or recovered as asked (the message says why)."""


def _absolute(topic: str) -> str:
    return topic if topic.startswith("/") else "/" + topic


def topic_connections(reader: Reader, topic: str) -> list[Any]:
    """The connections of ``topic`` in a bag: an absolute name as recorded, or a relative name
    of the rig's interface (``blade/measurements``), found in whichever one namespace the bag
    holds it (``/blade/measurements``, ``/rig1/blade/measurements``).

    Raises
    ------
    BagError
        A relative name that matches topics of several namespaces.
    """
    found = [c for c in reader.connections if matches_topic(c.topic, topic)]
    names = sorted({c.topic for c in found})
    if len(names) > 1:
        raise BagError(f"the bag holds {topic} in several namespaces ({', '.join(names)}); "
                       "name one")
    return found


def qos_record(reliable: bool = True, depth: int = 200, transient_local: bool = False) -> Qos:
    """A rosbags QoS record (what rosbag2 stores as the offered QoS of a topic)."""
    return Qos(QosHistory.KEEP_LAST, depth,
               QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               QosTime(0, 0), QosTime(0, 0), QosLiveliness.AUTOMATIC, QosTime(0, 0), False)


JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"


class JointStateEncoder:
    """The CDR bytes of ``sensor_msgs/JointState`` samples that share one channel list: what a
    recorder writes to make every sample of a measurement block a message of its own (so that
    PlotJuggler or Foxglove can plot each channel against time), without a serializer call per
    sample. A template message fixes the layout; each sample patches its stamp and positions
    into a copy (tested equal to the rosbags serializer, byte for byte)."""

    def __init__(self, names: Sequence[str], frame_id: str = "blade_root") -> None:
        msgtype = TYPESTORE.types[JOINT_STATE_TYPE]
        header = TYPESTORE.types["std_msgs/msg/Header"]
        stamp = TYPESTORE.types["builtin_interfaces/msg/Time"]
        empty = np.zeros(0)
        self.width = len(names)
        template = TYPESTORE.serialize_cdr(
            msgtype(header=header(stamp=stamp(sec=0, nanosec=0), frame_id=frame_id),
                    name=list(names), position=np.zeros(self.width), velocity=empty,
                    effort=empty), JOINT_STATE_TYPE)
        self._template = np.frombuffer(bytes(template), dtype=np.uint8)
        # positions end right before the (empty) velocity and effort counts; the stamp follows
        # the 4-byte encapsulation header
        self._positions = self._template.size - 8 - 8 * self.width

    def encode(self, stamps_ns: np.ndarray, values: np.ndarray) -> list[bytes]:
        """One message per row of ``values`` [K, channels], stamped ``stamps_ns`` [K]."""
        return [row.tobytes() for row in self.encode_array(stamps_ns, values)]

    def encode_array(self, stamps_ns: np.ndarray, values: np.ndarray) -> np.ndarray:
        """The messages of :meth:`encode` as the rows of one uint8 array [K, length]."""
        count = int(np.asarray(stamps_ns).size)
        rows = np.tile(self._template, (count, 1))
        sec, nsec = np.divmod(np.asarray(stamps_ns, dtype=np.int64), 1_000_000_000)
        rows[:, 4:8] = sec.astype("<i4").view(np.uint8).reshape(count, 4)
        rows[:, 8:12] = nsec.astype("<u4").view(np.uint8).reshape(count, 4)
        data = np.ascontiguousarray(values, dtype="<f8").reshape(count, self.width)
        rows[:, self._positions:self._positions + 8 * self.width] = data.view(np.uint8)
        return rows


class BagWriter:
    """A rosbag2 bag being written; use as a context manager or call :meth:`close`.

    Parameters
    ----------
    path : the bag directory (must not exist).
    storage : ``"mcap"`` (default) or ``"sqlite3"``.
    compress : zstd compression (mcap: STORAGE mode, i.e. compressed chunks; sqlite3: FILE mode).
    chunk_duration : seconds of bag time a chunk (mcap) or transaction (sqlite3) may span: it is
        closed, written and flushed to the operating system once its messages span this much
        (and at 1 MiB, and by :meth:`flush`). A SIGKILL loses at most the part being filled.

    Durability beyond rosbags' writer: each mcap chunk carries its CRC-32 (rosbags writes 0,
    so a flipped bit would go unnoticed), schemas and channels are flushed as soon as they are
    added (a file killed inside its first data chunk still names its topics), and the sqlite3
    writer commits per chunk instead of once at close, handing each transaction to the operating
    system without waiting for the disk (``PRAGMA synchronous=OFF``, as mcap's flush): a killed
    process loses nothing the kernel has, and a commit no longer waits for an ``fsync`` that took
    seconds on a busy CI disk (3.3 s of data lost to a SIGKILL in the middle of one). Power loss
    is not covered, for either storage.
    """

    def __init__(self, path: str | Path, *, storage: str = "mcap", compress: bool = False,
                 chunk_duration: float = 0.5) -> None:
        if storage not in ("mcap", "sqlite3"):
            raise BagError(f"storage={storage!r} must be 'mcap' or 'sqlite3'")
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists already; not overwriting")
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self._writer = Writer(self.path, version=9, storage_plugin=plugin)
        if compress:
            mode = CompressionMode.STORAGE if storage == "mcap" else CompressionMode.FILE
            self._writer.set_compression(mode, CompressionFormat.ZSTD)
        self._writer.open()
        if not (0.0 < chunk_duration <= 3600.0):
            raise BagError(f"chunk_duration={chunk_duration!r} must be in (0, 3600] s")
        self._chunk_ns = int(chunk_duration * 1e9)
        self._pending_start: int | None = None   # first stamp of the unflushed data
        self.storage_name = storage
        if storage == "sqlite3":
            _hand_commits_to_the_kernel(self._writer.storage)
        if storage == "mcap":
            _write_type_hashes(self._writer.storage)
            _write_chunk_crcs(self._writer.storage)
        self._connections: dict[str, Any] = {}
        self.messages = 0
        self.bytes = 0
        self.closed = False

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> None:
        """Register a topic (``msgtype`` like ``sensor_msgs/msg/JointState``) before writing it;
        a relative name is stored as absolute (``blade/measurements`` → ``/blade/measurements``),
        as rosbag2 records resolved names."""
        topic = _absolute(topic)
        if topic in self._connections:
            return
        try:
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=TYPESTORE, offered_qos_profiles=list(qos))
        except Exception as exc:  # rosbags raises its own errors for unknown types
            raise BagError(f"cannot add {topic} ({msgtype}): {exc}") from exc
        self.flush()      # the topic is on disk before its first message

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Write one serialized message, unchanged."""
        stamp = int(timestamp_ns)
        if self._pending_start is None:
            self._pending_start = stamp
        self._writer.write(self._connections[_absolute(topic)], stamp, bytes(data))
        self.messages += 1
        self.bytes += len(data)
        if stamp - self._pending_start >= self._chunk_ns or self._chunk_was_closed():
            self.flush()

    def _chunk_was_closed(self) -> bool:
        """True right after rosbags closed a full (1 MiB) mcap chunk on its own."""
        chunk = getattr(self._writer.storage, "chunk", None)
        return chunk is not None and chunk.bio.tell() == 0

    def flush(self) -> None:
        """Write what is buffered to the operating system now: the open mcap chunk is closed
        (with its CRC) and the file flushed; sqlite3 commits. A no-op when nothing is pending.
        After a SIGKILL the data up to the last flush survive (``recover``)."""
        if self.closed:
            return
        storage: Any = self._writer.storage   # rosbags internals (see write_many)
        try:
            if self.storage_name == "mcap":
                if storage.chunk.bio.tell():
                    storage.close_chunk()
                storage.bio.flush()
            else:
                storage.conn.commit()
        except AttributeError:   # rosbags' internals differ: its own chunking still applies
            pass
        self._pending_start = None

    def write_many(self, topic: str, timestamps_ns: np.ndarray, data: np.ndarray) -> None:
        """Write several serialized messages of one topic, all of one length: ``data`` is
        uint8 [messages, length] (the samples of a measurement block, from
        :meth:`JointStateEncoder.encode_array`).

        In an mcap bag the message records go into the open chunk in one write, with the same
        indexes, statistics and chunk cuts (1 MiB, ``chunk_duration``) as one :meth:`write`
        per message (which costs ≈ 3.6 µs, most of a recorder's time at 28× real time; tested
        equal, byte for byte); elsewhere, or if rosbags' internals are not as expected, one
        ``write`` per message."""
        stamps = np.asarray(timestamps_ns, dtype=np.int64)
        rows = np.ascontiguousarray(data, dtype=np.uint8)
        connection = self._connections[_absolute(topic)]
        writer = self._writer
        storage: Any = writer.storage
        chunk = getattr(storage, "chunk", None)
        if (chunk is None or not hasattr(storage, "channel_stats") or not stamps.size
                or writer.compression_mode == CompressionMode.MESSAGE):
            for stamp, payload in zip(stamps.tolist(), rows):
                self.write(topic, stamp, payload.tobytes())
            return
        count, length = rows.shape
        record = np.dtype([("op", "u1"), ("size", "<u8"), ("channel", "<u2"),
                           ("sequence", "<u4"), ("log_time", "<u8"), ("publish_time", "<u8"),
                           ("data", "u1", (length,))])
        records = np.zeros(count, dtype=record)
        records["op"], records["size"], records["channel"] = 0x05, 22 + length, connection.id
        records["log_time"] = records["publish_time"] = stamps
        records["data"] = rows
        size = record.itemsize
        start = 0
        while start < count:
            chunk = storage.chunk
            offset = chunk.bio.tell()
            if self._pending_start is None:
                self._pending_start = int(stamps[start])
            # rosbags closes a chunk after the message that takes it past 1 MiB, ``write``
            # after the message that reaches chunk_duration: the same cuts
            end = min(count, start + max(1, (2**20 - offset) // size + 1))
            due = np.flatnonzero(stamps[start:end] - self._pending_start >= self._chunk_ns)
            if due.size:
                end = start + int(due[0]) + 1
            part = stamps[start:end]
            chunk.msgs[connection.id].extend(
                zip(part.tolist(), range(offset, offset + (end - start) * size, size)))
            chunk.bio.write(records[start:end].tobytes())
            first, last = int(part.min()), int(part.max())
            for owner in (storage, chunk):
                owner.message_start_time = min(first, owner.message_start_time)
                owner.message_end_time = max(last, owner.message_end_time)
            if chunk.bio.tell() > 2**20 or due.size:
                self.flush()
            start = end
        storage.channel_stats[connection.id] += count
        writer.counts[connection.id] += count
        writer.min_timestamp = min(int(stamps.min()), writer.min_timestamp)
        writer.max_timestamp = max(int(stamps.max()), writer.max_timestamp)
        self.messages += count
        self.bytes += count * length

    def set_metadata(self, key: str, value: str) -> None:
        """Custom data stored in metadata.yaml (``custom_data``)."""
        self._writer.set_custom_data(key, value)

    def close(self) -> None:
        """Close the storage and write metadata.yaml (idempotent)."""
        if not self.closed:
            self.closed = True
            self._writer.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _write_type_hashes(storage: Any) -> None:
    """Give each mcap channel the ``topic_type_hash`` metadata that rosbag2 Jazzy writes beside
    ``offered_qos_profiles`` (rosbags writes only the latter; sqlite3 bags have the hash in
    their topics table already). Falls back to rosbags' own channels if its internals differ."""
    try:
        from rosbags.rosbag2.storage_mcap import Channel, write_channel, write_string
    except ImportError:
        return
    original = storage.add_connection

    def add_connection(connection: Any, offered_qos_profiles: str) -> None:
        try:
            metadata = BytesIO()
            write_string(metadata, "offered_qos_profiles")
            write_string(metadata, offered_qos_profiles)
            write_string(metadata, "topic_type_hash")
            write_string(metadata, connection.digest)
            storage.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                            connection.ext.serialization_format,
                                            metadata.getvalue()))
            storage.channel_stats[connection.id] = 0
            write_channel(storage.chunk.bio, storage.channels[-1], storage.schemas)
        except (AttributeError, TypeError):
            original(connection, offered_qos_profiles)

    storage.add_connection = add_connection


def _write_chunk_crcs(storage: Any) -> None:
    """Make rosbags' mcap writer store each chunk's CRC-32 (of the uncompressed records, as the
    mcap specification defines it; rosbags writes 0, "no CRC") and flush the file after each
    chunk. The chunk and index records are otherwise rosbags' own, byte for byte; if its
    internals are not as expected the writer is left as it is."""
    try:
        from binascii import crc32

        from rosbags.rosbag2.storage_mcap import (PendingChunk, write_record, write_string,
                                                  write_uint16, write_uint32, write_uint64)
    except ImportError:
        return
    if not all(hasattr(storage, a) for a in ("chunk", "bio", "chunks", "compressor",
                                              "compression")):
        return

    def close_chunk() -> None:
        pending = storage.chunk
        raw = pending.bio.getvalue()
        rec = BytesIO()
        write_uint64(rec, pending.message_start_time)
        write_uint64(rec, pending.message_end_time)
        write_uint64(rec, len(raw))
        write_uint32(rec, crc32(raw))
        compressed = storage.compressor(raw)
        write_string(rec, storage.compression)
        write_uint64(rec, len(compressed))
        rec.write(compressed)
        chunk_start = storage.bio.tell()
        write_record(storage.bio, 0x06, rec)
        chunk_end = storage.bio.tell()
        offsets: list[tuple[int, int]] = []
        for cid, msgs in pending.msgs.items():
            offsets.append((cid, storage.bio.tell()))
            rec = BytesIO()
            write_uint16(rec, cid)
            write_uint32(rec, len(msgs) * 16)
            for ts, offset in msgs:
                write_uint64(rec, ts)
                write_uint64(rec, offset)
            write_record(storage.bio, 0x07, rec)
        rec = BytesIO()
        write_uint64(rec, pending.message_start_time)
        write_uint64(rec, pending.message_end_time)
        write_uint64(rec, chunk_start)
        write_uint64(rec, chunk_end - chunk_start)
        write_uint32(rec, len(offsets) * 10)
        for cid, offset in offsets:
            write_uint16(rec, cid)
            write_uint64(rec, offset)
        write_uint64(rec, storage.bio.tell() - chunk_end)
        write_string(rec, storage.compression)
        write_uint64(rec, len(compressed))
        write_uint64(rec, len(raw))
        storage.chunks.append(rec)
        storage.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), type(pending.msgs)(list))
        storage.bio.flush()

    storage.close_chunk = close_chunk
    storage.bio.flush()           # the mcap header is on disk from the start


def qos_from_profile(profile: Any) -> Qos:
    """A rosbags QoS record from an rclpy ``QoSProfile`` (a publisher's offered QoS)."""
    def duration(d: Any) -> QosTime:
        ns = int(getattr(d, "nanoseconds", 0))
        return QosTime(*divmod(ns, 1_000_000_000)) if ns < 2**63 - 1 else QosTime(0, 0)

    return Qos(QosHistory(int(profile.history)), int(profile.depth),
               QosReliability(int(profile.reliability)), QosDurability(int(profile.durability)),
               duration(profile.deadline), duration(profile.lifespan),
               QosLiveliness(int(profile.liveliness)), duration(profile.liveliness_lease_duration),
               False)


def bag_info(path: str | Path) -> dict[str, Any]:
    """Topics with types and counts, duration, start/end and custom metadata of a bag."""
    try:
        with Reader(Path(path)) as reader:
            topics = {c.topic: {"type": c.msgtype, "count": c.msgcount}
                      for c in reader.connections}
            custom = _custom_data(Path(path))
            empty = reader.message_count == 0   # (rosbags reports start 2^63 - 1, end 0)
            return {"path": str(path), "topics": topics, "messages": reader.message_count,
                    "start_ns": None if empty else reader.start_time,
                    "end_ns": None if empty else reader.end_time,
                    "duration_s": 0.0 if empty else (reader.end_time - reader.start_time) * 1e-9,
                    "custom_data": custom}
    except Exception as exc:
        raise BagError(f"cannot read bag {path}: {exc}") from exc


def read_error(path: str | Path, topic: str, exc: Exception) -> BagError:
    """The error for a bag that failed while being read, naming a damaged chunk if there is
    one (rosbags says only "Chunk checksum mismatch")."""
    try:
        damaged = check_chunks(path)
    except (OSError, BagError):
        damaged = []
    if damaged:
        return BagError(f"cannot read {topic} from {path}: {damaged[0].describe()}"
                        + (f" (and {len(damaged) - 1} more)" if len(damaged) > 1 else "")
                        + "; `blade-tunnel bag recover` keeps the sound chunks")
    return BagError(f"cannot read {topic} from {path}: {exc}")


def _custom_data(path: Path) -> dict[str, str]:
    """``custom_data`` of a bag's metadata.yaml (rosbag2 metadata v6 and later)."""
    import yaml

    meta = path / "metadata.yaml" if path.is_dir() else path.parent / "metadata.yaml"
    info = yaml.safe_load(meta.read_text(encoding="utf-8")).get("rosbag2_bagfile_information", {})
    return {str(k): str(v) for k, v in (info.get("custom_data") or {}).items()}


@dataclass(frozen=True)
class Measurements:
    """``/blade/measurements`` of a bag: stamps [s] (header stamps), channel names, values."""

    stamps: np.ndarray
    channels: list[str]
    values: np.ndarray

    def channel(self, name: str) -> np.ndarray:
        """One channel's samples."""
        return self.values[:, self.channels.index(name)]


JOINT_STATE = JOINT_STATE_TYPE


def iter_measurements(path: str | Path, topic: str = MEASUREMENTS_TOPIC
                      ) -> Iterator[tuple[float, list[str], np.ndarray]]:
    """Stream (stamp [s], channel names, values) of every measurement sample, in bag order.

    One message at a time: memory does not grow with the bag (offline analysis of a long run).
    A bag recorded from ``/blade/measurement_blocks`` only (fast runs) is read block by block,
    row by row; its stamps equal the per-sample header stamps bit for bit.

    Raises
    ------
    BagError
        No such topic, a topic of another type, or an unreadable / corrupt / truncated bag.
    """
    try:
        with Reader(Path(path)) as reader:
            conns = topic_connections(reader, topic)
            blocks = topic_connections(reader, BLOCKS_TOPIC)
            if topic == MEASUREMENTS_TOPIC and blocks:
                # the blocks hold the same samples (a recorder expands them into per-sample
                # messages for the viewers); they read faster
                yield from _iter_blocks(path, reader, blocks)
                return
            if not conns:
                raise BagError(f"{path} has no {topic} topic")
            wrong = [c.msgtype for c in conns if c.msgtype != JOINT_STATE]
            if wrong:
                raise BagError(f"{path}: {topic} has type {wrong[0]}, expected {JOINT_STATE}")
            names: list[str] = []
            for conn, _t, raw in reader.messages(connections=conns):
                msg: Any = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
                if len(msg.name) != len(names) or list(msg.name) != names:
                    names = list(msg.name)
                stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                values = np.asarray(msg.position, dtype=float)
                try:     # what the live analyzer drops, the offline analysis skips
                    check_samples(names, np.concatenate([[stamp], values])[None, :])
                except ValueError:
                    continue
                yield stamp, names, values
    except BagError:
        raise
    except Exception as exc:
        raise read_error(path, topic, exc) from exc


def _iter_blocks(path: str | Path, reader: Reader, conns: list
                 ) -> Iterator[tuple[float, list[str], np.ndarray]]:
    """The rows of ``/blade/measurement_blocks`` (std_msgs/Float64MultiArray), one by one."""
    wrong = [c.msgtype for c in conns if c.msgtype != FLOAT64_MULTI_ARRAY]
    if wrong:
        raise BagError(f"{path}: {BLOCKS_TOPIC} has type {wrong[0]}, "
                       f"expected {FLOAT64_MULTI_ARRAY}")
    for conn, _t, raw in reader.messages(connections=conns):
        try:
            names, rows = block_rows(TYPESTORE.deserialize_cdr(raw, conn.msgtype))
        except ValueError as exc:
            raise BagError(f"{path}: a malformed measurement block: {exc}") from exc
        try:     # what the live analyzer drops, the offline analysis skips
            check_samples(names, rows)
        except ValueError:
            continue
        for row in rows:
            yield float(row[0]), names, row[1:]


def read_measurements(path: str | Path, topic: str = MEASUREMENTS_TOPIC) -> Measurements:
    """Deserialize every measurement sample of a bag (in bag order), into memory."""
    stamps, rows = [], []
    names: list[str] = []
    for stamp, sample_names, values in iter_measurements(path, topic):
        names = sample_names
        stamps.append(stamp)
        rows.append(values)
    return Measurements(np.asarray(stamps), names, np.vstack(rows) if rows else np.zeros((0, 0)))


@dataclass(frozen=True)
class StatusRecord:
    """One DiagnosticStatus of a recorded DiagnosticArray: the array's header stamp [ns], the
    status's name and message, and its keys."""

    stamp_ns: int
    name: str
    message: str
    keys: dict[str, str]


def read_status_records(path: str | Path, topic: str) -> list[StatusRecord]:
    """Every DiagnosticStatus recorded on ``topic`` (a DiagnosticArray topic), in bag order;
    empty if the bag has no such topic."""
    out: list[StatusRecord] = []
    try:
        with Reader(Path(path)) as reader:
            conns = topic_connections(reader, topic)
            if not conns:           # (an empty list would make rosbags read every topic)
                return out
            for conn, _t, raw in reader.messages(connections=conns):
                msg: Any = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
                stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
                out += [StatusRecord(stamp, st.name, st.message,
                                     {kv.key: kv.value for kv in st.values}) for st in msg.status]
    except Exception as exc:
        raise read_error(path, topic, exc) from exc
    return out


def read_statuses(path: str | Path, topic: str) -> list[tuple[str, dict[str, str]]]:
    """(message, key/value dictionary) of every DiagnosticStatus recorded on ``topic`` (a
    DiagnosticArray topic), in bag order; empty if the bag has no such topic."""
    return [(r.message, r.keys) for r in read_status_records(path, topic)]


def iter_messages(path: str | Path, topic: str) -> Iterator[tuple[int, Any]]:
    """(bag time [ns], deserialized message) of every message on ``topic``, in bag order."""
    try:
        with Reader(Path(path)) as reader:
            conns = topic_connections(reader, topic)
            if not conns:
                return
            for conn, t, raw in reader.messages(connections=conns):
                yield t, TYPESTORE.deserialize_cdr(raw, conn.msgtype)
    except Exception as exc:
        raise read_error(path, topic, exc) from exc


def read_programme_marks(path: str | Path, topic: str = PROGRAMME_TOPIC
                         ) -> list[tuple[float, int | None]]:
    """(time, point index) of every valid programme status in the bag (empty without a
    programme); malformed ones are skipped, as the live analyzer drops them."""
    marks = []
    for message, keys in read_statuses(path, topic):
        try:
            item = decode_programme_keys(keys, message)
        except ValueError:
            continue
        if isinstance(item, ProgrammeMark):
            marks.append((item.time, item.index))
    return marks


def analyze_bag(path: str | Path, *, channels: Iterable[str] = ("root_pitch", "tip_twist",
                                                                 "tip_flap", "tip_lag"),
                window: float = 2.0, update_period: float = 0.5, sample_rate: float = 1000.0,
                noise_floor: float = 1e-7, growth_threshold: float = 0.2,
                point_settings: PointSettings | None = None, reference: str | None = None,
                modal_method: str = "mp", keep_monitor: bool = False) -> dict[str, Any]:
    """The analyzer node's pipeline (:class:`~blade_analysis.stream.StreamAnalyzer`) over a
    bag; the same numbers the live node published.

    ``point_settings`` (default: ``channels``, ``reference`` — default ``tip_twist`` if among
    them, else the first — ``modal_method`` and ``noise_floor``) are the per-point settings.
    Returns a report: ``updates`` (one per analyzer update: ``stamp`` and, per channel, the
    same keys and string formats as ``/analysis/metrics``), ``points`` (per airspeed plateau,
    the keys of ``/analysis/points``), ``flutter`` (after each point, the keys of
    ``/analysis/flutter``), ``point_results`` (the full per-point results, JSON-ready), plus
    ``received`` and ``missing``. With ``keep_monitor``, also the typed objects: ``monitor``
    (the :class:`~blade_analysis.points.FlutterMonitor`) and ``summaries`` (a
    :class:`~blade_analysis.points.FlutterSummary` after each point).
    """
    damaged = check_chunks(path) if Path(path).exists() else []
    if damaged:
        raise BagError(f"{path}: {len(damaged)} damaged chunk(s), not analysed: "
                       + "; ".join(d.describe() for d in damaged[:3])
                       + ". `blade-tunnel bag recover` keeps the sound chunks")
    chans = list(channels)
    if point_settings is None:
        ref = reference or ("tip_twist" if "tip_twist" in chans else chans[0])
        try:
            point_settings = PointSettings(channels=tuple(chans), noise_floor=noise_floor,
                                           reference=ref, modal_method=modal_method)
        except ValueError as exc:
            raise BagError(str(exc)) from exc
    stream = StreamAnalyzer(StreamSettings(
        sample_rate=sample_rate, window=window, update_period=update_period,
        growth_threshold=growth_threshold, points=point_settings, rolling_channels=tuple(chans)))
    points, flutter, results, summaries = [], [], [], []

    def analyse(closed: list[TestPoint]) -> None:
        for point in closed:
            result, summary = stream.analyze(point)
            points.append(point_keys(result))
            flutter.append(prediction_keys(summary))
            results.append(result.as_dict())
            summaries.append(summary)

    for time, index in read_programme_marks(path):
        stream.mark(time, index)

    updates = []
    seen_names: list[str] | None = None
    for stamp, names, row in iter_measurements(path):      # streamed: bounded memory
        if names is not seen_names:
            missing = [c for c in chans if c not in names]
            if missing:
                raise BagError(f"{path}: channels {missing} are not in the measurements")
            seen_names = names
        step = stream.add(float(stamp), names, row.tolist())
        if step.update is not None:
            updates.append({"stamp": step.update.stamp,
                            "channels": {m.channel: format_metrics(m, stream.rolling)
                                         for m in step.update.metrics}})
        analyse(step.points)
    analyse(stream.close())
    report = {"bag": str(path), "window_s": window, "update_period_s": update_period,
              "received": stream.rolling.received, "missing": stream.rolling.gaps,
              "updates": updates, "points": points, "flutter": flutter,
              "point_results": results}
    if keep_monitor:
        report["monitor"] = stream.monitor
        report["summaries"] = summaries
    return report


# ---------------------------------------------------------------------------------------------
# Recovery of a killed mcap bag
# ---------------------------------------------------------------------------------------------

_MAGIC = b"\x89MCAP0\r\n"


def _string(buf: BytesIO) -> str:
    (n,) = struct.unpack("<I", buf.read(4))
    return buf.read(n).decode()


def _bytes(buf: BytesIO) -> bytes:
    (n,) = struct.unpack("<I", buf.read(4))
    return buf.read(n)


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        from rosbags.rosbag2.storage_mcap import decompress  # the same decoder as the reader

        return decompress(data, "zstd", size, 0)
    raise BagError(f"unsupported chunk compression {compression!r}")


@dataclass(frozen=True)
class DamagedChunk:
    """An mcap chunk that cannot be trusted: which file, its number and byte offset, the bag
    time it spans and why (CRC mismatch, size mismatch, undecodable)."""

    file: str
    index: int
    offset: int
    start_ns: int
    end_ns: int
    reason: str

    def describe(self) -> str:
        return (f"{self.file}: chunk {self.index} (byte {self.offset}, bag time "
                f"{self.start_ns * 1e-9:.3f}-{self.end_ns * 1e-9:.3f} s) {self.reason}")


def _chunk_payload(content: bytes, file: str, index: int, offset: int
                   ) -> tuple[bytes | None, DamagedChunk | None]:
    """The uncompressed records of one chunk record, or why they cannot be trusted."""
    from binascii import crc32

    buf = BytesIO(content)
    start, end, size, crc = struct.unpack("<QQQI", buf.read(28))

    def damaged(reason: str) -> tuple[None, DamagedChunk]:
        return None, DamagedChunk(file, index, offset, start, end, reason)

    try:
        compression = _string(buf)
        (clen,) = struct.unpack("<Q", buf.read(8))
    except (struct.error, UnicodeDecodeError):
        return damaged("has a malformed header")
    payload = buf.read(clen)
    if len(payload) < clen or size > 1 << 34:
        return damaged("is truncated or malformed")
    try:
        raw = _decompress(payload, compression, size)
    except Exception as exc:  # noqa: BLE001  (a corrupt zstd frame, an unknown compression)
        return damaged(f"cannot be decompressed ({exc})")
    if len(raw) != size:
        return damaged(f"has {len(raw)} bytes, its header says {size}")
    if crc and crc32(raw) != crc:
        return damaged(f"fails its CRC check (stored {crc:#010x}, computed {crc32(raw):#010x})")
    return raw, None


def _file_records(file: Path) -> Iterator[tuple[int, bytes, int]]:
    """(opcode, content, file offset) of every complete top-level record of an mcap file, read
    one record at a time (memory bounded by the largest record, i.e. a chunk); stops at the
    first truncated record (a killed recorder's last, partly written one)."""
    size_on_disk = file.stat().st_size
    with file.open("rb") as fh:
        magic = fh.read(len(_MAGIC))
        if not magic:
            raise BagError(f"{file} is empty (its recorder wrote nothing)")
        if magic != _MAGIC[:len(magic)] or len(magic) < len(_MAGIC):
            raise BagError(f"{file} is not an mcap file")
        offset = len(_MAGIC)
        while True:
            head = fh.read(9)
            if len(head) < 9:
                return
            op = head[0]
            (size,) = struct.unpack_from("<Q", head, 1)
            if offset + 9 + size > size_on_disk:
                return
            content = fh.read(size)
            if len(content) < size:
                return
            yield op, content, offset
            offset += 9 + size


def check_chunks(path: str | Path) -> list[DamagedChunk]:
    """Every damaged chunk of an mcap bag (a directory or one .mcap file): chunks whose CRC-32,
    size or compression do not check out. Empty for a sound bag and for sqlite3 bags (sqlite
    checks its own pages). :func:`analyze_bag` refuses a bag with any; :func:`recover` keeps
    the sound chunks and names the others."""
    src = Path(path)
    files = sorted(src.glob("*.mcap")) if src.is_dir() else [src]
    bad: list[DamagedChunk] = []
    for file in files:
        if file.suffix != ".mcap":
            continue
        index = 0
        for op, content, offset in _file_records(file):
            if op == 0x06:
                _raw, problem = _chunk_payload(content, file.name, index, offset)
                if problem is not None:
                    bad.append(problem)
                index += 1
    return bad


def _records_at(data: bytes, base: int) -> Iterable[tuple[int, bytes, int]]:
    """(opcode, content, file offset) of every complete record of a data section."""
    pos = 0
    while pos + 9 <= len(data):
        op = data[pos]
        (size,) = struct.unpack_from("<Q", data, pos + 1)
        if pos + 9 + size > len(data):
            return
        yield op, data[pos + 9:pos + 9 + size], base + pos
        pos += 9 + size


def recover(path: str | Path, output: str | Path | None = None) -> dict[str, Any]:
    """Rebuild a readable bag from a killed recorder's files, as ``ros2 bag reindex`` would.

    mcap: scans the records, keeps every complete schema, channel and message that reached the
    disk (a file cut anywhere: inside a record, inside the first chunk, after the header) and
    every chunk whose CRC checks out; damaged chunks are left out and named. sqlite3: every
    committed row of the ``.db3`` (the writer commits per chunk). The new bag is mcap (or
    sqlite3 for a sqlite3 source).

    Parameters
    ----------
    path : the damaged bag directory (or one .mcap / .db3 file).
    output : the new bag directory (default ``<path>_recovered``).

    Returns a summary: messages recovered per topic, the damaged chunks (descriptions). Raises
    :class:`BagError` if nothing at all can be read (not an mcap file, no schema).
    """
    src = Path(path)
    if not src.exists():
        raise BagError(f"{src} does not exist")
    databases = sorted(src.glob("*.db3")) if src.is_dir() else \
        [src] if src.suffix == ".db3" else []
    out = Path(output) if output else src.with_name(src.name + "_recovered")
    if out.exists():
        raise BagError(f"{out} exists already; not overwriting")
    if databases:
        return _recover_sqlite(src, databases, out)
    files = sorted(src.glob("*.mcap")) if src.is_dir() else [src]
    if not files:
        raise BagError(f"no .mcap or .db3 file in {src}")
    schemas: dict[int, tuple[str, str, str]] = {}
    channels: dict[int, tuple[str, int, bytes]] = {}
    messages: list[tuple[int, int, bytes]] = []
    damaged: list[DamagedChunk] = []

    def scan(records: Iterable[tuple[int, bytes, int]], file: str,
             chunk_counter: list[int] | None) -> None:
        for op, content, offset in records:
            buf = BytesIO(content)
            try:
                if op == 0x03:  # schema
                    (sid,) = struct.unpack("<H", buf.read(2))
                    name, encoding, data = _string(buf), _string(buf), _bytes(buf).decode()
                    schemas[sid] = (name, encoding, data)
                elif op == 0x04:  # channel
                    (cid, sid) = struct.unpack("<HH", buf.read(4))
                    topic, _enc = _string(buf), _string(buf)
                    (mlen,) = struct.unpack("<I", buf.read(4))
                    channels[cid] = (topic, sid, buf.read(mlen))
                elif op == 0x05:  # message
                    cid, _seq, log_time, _pub = struct.unpack("<HIQQ", buf.read(22))
                    messages.append((log_time, cid, buf.read()))
                elif op == 0x06 and chunk_counter is not None:  # chunk (records inside it)
                    raw, problem = _chunk_payload(content, file, chunk_counter[0], offset)
                    chunk_counter[0] += 1
                    if problem is not None:
                        damaged.append(problem)
                    else:
                        scan(_records_at(raw, 0), file, None)
            except (struct.error, UnicodeDecodeError):
                continue            # a malformed record: skipped, the scan goes on

    for file in files:
        scan(_file_records(file), file.name, [0])
    if not channels:
        raise BagError(f"{src}: no channel record reached the disk; nothing to recover")
    counts: dict[str, int] = {}
    with BagWriter(out) as writer:
        for topic, sid, meta in channels.values():
            msgtype = schemas[sid][0] if sid in schemas else None
            if msgtype is None:
                continue
            try:
                writer.add_topic(topic, msgtype, _qos_from_metadata(meta))
            except BagError:
                continue          # a type this typestore does not know
            counts[topic] = 0
        for log_time, cid, data in sorted(messages, key=lambda m: m[0]):
            topic = channels.get(cid, (None,))[0]
            if topic in counts:
                writer.write(topic, log_time, data)
                counts[topic] += 1
        writer.set_metadata("blade_tunnel.recovered_from", str(src))
    return {"output": str(out), "messages": counts, "total": sum(counts.values()),
            "damaged_chunks": [d.describe() for d in damaged]}


def _recover_sqlite(src: Path, databases: list[Path], out: Path) -> dict[str, Any]:
    """The committed rows of a killed sqlite3 recording, as a new sqlite3 bag."""
    counts: dict[str, int] = {}
    try:
        return _copy_sqlite(src, databases, out, counts)
    except BagError:
        import shutil

        shutil.rmtree(out, ignore_errors=True)
        raise


def _copy_sqlite(src: Path, databases: list[Path], out: Path, counts: dict[str, int]
                 ) -> dict[str, Any]:
    import sqlite3

    from rosbags.rosbag2.metadata import parse_qos

    import tempfile

    with BagWriter(out, storage="sqlite3") as writer, \
            tempfile.TemporaryDirectory(prefix="blade_recover_") as scratch:
        for database in databases:
            try:
                # on a copy: sqlite rolls a hot journal left by the kill back, and the source
                # stays as the kill left it
                conn = sqlite3.connect(_copy_with_journal(database, scratch))
                topics = conn.execute(
                    "SELECT id, name, type, offered_qos_profiles FROM topics").fetchall()
            except sqlite3.Error as exc:
                raise BagError(f"{database}: not a readable rosbag2 sqlite3 file ({exc})") from exc
            names = {}
            for tid, name, msgtype, qos in topics:
                try:
                    profiles = parse_qos(qos) if qos else [qos_record()]
                except Exception:  # noqa: BLE001  (QoS is informative; the messages matter)
                    profiles = [qos_record()]
                try:
                    writer.add_topic(name, msgtype, profiles)
                except BagError:
                    continue
                names[tid] = name
                counts.setdefault(name, 0)
            try:
                for tid, stamp, data in conn.execute(
                        "SELECT topic_id, timestamp, data FROM messages ORDER BY id"):
                    if tid in names:
                        writer.write(names[tid], stamp, data)
                        counts[names[tid]] += 1
            except sqlite3.Error as exc:
                raise BagError(f"{database}: damaged after {sum(counts.values())} messages "
                               f"({exc})") from exc
            finally:
                conn.close()
        if not counts:
            raise BagError(f"{src}: no topic was committed; nothing to recover")
        writer.set_metadata("blade_tunnel.recovered_from", str(src))
    return {"output": str(out), "messages": counts, "total": sum(counts.values()),
            "damaged_chunks": []}


def _hand_commits_to_the_kernel(storage: Any) -> None:
    """``PRAGMA synchronous=OFF`` on rosbags' sqlite3 connection (the rollback journal stays:
    a kill in the middle of a commit rolls back to the previous one)."""
    conn = getattr(storage, "conn", None)
    if conn is not None:
        conn.execute("PRAGMA synchronous=OFF")


def _copy_with_journal(database: Path, scratch: str) -> str:
    """Copy a .db3 and its rollback journal / WAL (if any) into ``scratch``; the copy's path."""
    import shutil

    target = Path(scratch) / database.name
    for suffix in ("", "-journal", "-wal"):
        part = database.with_name(database.name + suffix)
        if part.exists():
            shutil.copyfile(part, target.with_name(target.name + suffix))
    return str(target)


def _qos_from_metadata(meta: bytes) -> list[Qos]:
    """The offered QoS stored in an mcap channel's metadata, via rosbags' own parser."""
    try:
        from rosbags.rosbag2.storage_mcap import get_qos

        return get_qos(meta) or [qos_record()]  # the map<string, string> entries
    except Exception:  # noqa: BLE001  (QoS is informative; the messages matter)
        return [qos_record()]


def write_report(report: dict[str, Any], path: str | Path) -> Path:
    """Write an offline-analysis report as JSON."""
    p = Path(path)
    p.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    return p


