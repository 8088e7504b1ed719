"""Reading a bag: :func:`bag_info` (topics, counts, duration, custom metadata),
:func:`read_measurements` and :func:`iter_measurements` (the samples, from the per-sample
topic or the blocks), the status records and the programme marks."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import Reader

from blade_sim.wire import ProgrammeMark, block_rows, check_samples, decode_programme_keys

from .errors import BagError
from .recover import check_chunks
from .schema import (BLOCKS_TOPIC, FLOAT64_MULTI_ARRAY, JOINT_STATE, MEASUREMENTS_TOPIC,
                     PROGRAMME_TOPIC, TYPESTORE, topic_connections)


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
