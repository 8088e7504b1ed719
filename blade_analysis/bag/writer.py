"""Writing a rosbag2 bag (:class:`BagWriter`): metadata v9, mcap by default (sqlite3 optional),
zstd in mcap STORAGE mode so that independent readers still work, per-topic offered QoS,
message definitions and type hashes from the Jazzy type store, CRCs, durable chunks."""

from __future__ import annotations

from collections.abc import Sequence
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Qos
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer


from .errors import BagError
from .schema import TYPESTORE, absolute_topic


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
        topic = absolute_topic(topic)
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
        self._writer.write(self._connections[absolute_topic(topic)], stamp, bytes(data))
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
        connection = self._connections[absolute_topic(topic)]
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


def _hand_commits_to_the_kernel(storage: Any) -> None:
    """``PRAGMA synchronous=OFF`` on rosbags' sqlite3 connection (the rollback journal stays:
    a kill in the middle of a commit rolls back to the previous one)."""
    conn = getattr(storage, "conn", None)
    if conn is not None:
        conn.execute("PRAGMA synchronous=OFF")
