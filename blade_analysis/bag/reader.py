"""Reading a bag: :func:`bag_info` (topics, counts, duration, custom metadata),
:func:`read_measurements` and :func:`iter_measurements` (the samples, from the per-sample
topic or the blocks), the status records and the programme marks."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import Reader

from blade_sim.errors import shorten
from blade_sim.wire import ProgrammeMark, block_rows, check_samples, decode_programme_keys

from .errors import BagError
from .recover import check_chunks
from .schema import (BLOCKS_TOPIC, FLOAT64_MULTI_ARRAY, JOINT_STATE, MEASUREMENTS_TOPIC,
                     PROGRAMME_TOPIC, TYPESTORE, topic_connections)


def bag_info(path: str | Path) -> dict[str, Any]:
    """Topics with types and counts, duration, start/end and custom metadata of a bag. The
    counts and times are the data's (:func:`~blade_analysis.bag.inventory.data_inventory`),
    not metadata.yaml's; ``notes`` says where metadata.yaml disagrees."""
    from .inventory import data_inventory

    try:
        with Reader(Path(path)) as reader:
            listed = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
            listed_messages = reader.message_count
            # (rosbags' end_time is one past the last message's)
            listed_range = (None, None) if listed_messages == 0 else (reader.start_time,
                                                                      reader.end_time - 1)
            custom = _custom_data(Path(path))
        data = data_inventory(path)
        if data.unindexed:                  # (another writer's mcap: no message index)
            return {"path": str(path), "topics": {t: {"type": m, "count": n}
                                                  for t, (m, n) in listed.items()},
                    "messages": listed_messages, "start_ns": listed_range[0],
                    "end_ns": listed_range[1],
                    "duration_s": 0.0 if listed_messages == 0
                    else ((listed_range[1] or 0) - (listed_range[0] or 0)) * 1e-9,
                    "custom_data": custom,
                    "notes": [f"{', '.join(data.unindexed)} has no message index: the counts "
                              "and times are metadata.yaml's"]}
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f"cannot read bag {path}: {exc}") from exc
    topics = {topic: {"type": msgtype, "count": data.counts.get(topic, 0)}
              for topic, (msgtype, _count) in listed.items()}
    notes = [f"metadata.yaml lists {count} messages on {topic}; the data holds "
             f"{data.counts.get(topic, 0)}" for topic, (_type, count) in listed.items()
             if count != data.counts.get(topic, 0)]
    notes += [f"the data holds {n} messages on {topic}, which metadata.yaml does not list"
              for topic, n in data.counts.items() if topic not in listed and n]
    if listed_messages != data.messages:
        notes.insert(0, f"metadata.yaml says {listed_messages} messages; the data holds "
                        f"{data.messages}")
    if data.messages and listed_range != (data.start_ns, data.end_ns):
        notes.append("metadata.yaml's time range differs from the data's")
    empty = data.messages == 0
    return {"path": str(path), "topics": topics, "messages": data.messages,
            "start_ns": None if empty else data.start_ns,
            "end_ns": None if empty else data.end_ns,
            "duration_s": 0.0 if empty else ((data.end_ns or 0) - (data.start_ns or 0)) * 1e-9,
            "custom_data": custom, "notes": notes}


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


def _measurement_source(path: str | Path, reader: Reader, topic: str) -> tuple[list, bool]:
    """The connections the samples of ``topic`` are read from, and whether they are blocks: a
    bag recorded from ``/blade/measurement_blocks`` is read from the blocks (they hold the same
    samples, and read faster than the per-sample messages a recorder expands them into)."""
    conns = topic_connections(reader, topic)
    blocks = topic_connections(reader, BLOCKS_TOPIC)
    if topic == MEASUREMENTS_TOPIC and blocks:
        wrong = [c.msgtype for c in blocks if c.msgtype != FLOAT64_MULTI_ARRAY]
        if wrong:
            raise BagError(f"{path}: {BLOCKS_TOPIC} has type {wrong[0]}, "
                           f"expected {FLOAT64_MULTI_ARRAY}")
        return blocks, True
    if not conns:
        raise BagError(f"{path} has no {topic} topic")
    wrong = [c.msgtype for c in conns if c.msgtype != JOINT_STATE]
    if wrong:
        raise BagError(f"{path}: {topic} has type {wrong[0]}, expected {JOINT_STATE}")
    return conns, False


@dataclass
class Skipped:
    """Measurement messages a reader skipped as the live analyzer drops them (a malformed
    block, NaN values, a bad stamp): how many, and the first one's reason."""

    count: int = 0
    first: str = ""

    def add(self, why: object) -> None:
        self.count += 1
        if not self.first:
            self.first = shorten(str(why))


class _SampleDecoder:
    """The samples of one measurement message (a block or a JointState), as the live analyzer
    takes them: what it would drop (a malformed block, invalid stamps or values) is skipped
    and counted in ``skipped``, as the analyzer counts what it drops."""

    def __init__(self, path: str | Path, blocks: bool, skipped: Skipped | None = None) -> None:
        self.path, self.blocks = path, blocks
        self.names: list[str] = []
        self.skipped = Skipped() if skipped is None else skipped

    def samples(self, conn: Any, raw: bytes) -> Iterator[tuple[float, list[str], np.ndarray]]:
        if self.blocks:
            try:
                names, rows = block_rows(TYPESTORE.deserialize_cdr(raw, conn.msgtype))
            except ValueError as exc:               # the live analyzer's rule: drop, count
                self.skipped.add(f"a malformed measurement block: {exc}")
                return
            try:
                check_samples(names, rows)
            except ValueError as exc:
                self.skipped.add(f"a measurement block with bad samples: {exc}")
                return
            for row in rows:
                yield float(row[0]), names, row[1:]
            return
        msg: Any = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
        if len(msg.name) != len(self.names) or list(msg.name) != self.names:
            self.names = list(msg.name)
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        values = np.asarray(msg.position, dtype=float)
        try:
            check_samples(self.names, np.concatenate([[stamp], values])[None, :])
        except ValueError as exc:
            self.skipped.add(f"a bad measurement sample: {exc}")
            return
        yield stamp, self.names, values


def iter_measurements(path: str | Path, topic: str = MEASUREMENTS_TOPIC, *,
                      skipped: Skipped | None = None
                      ) -> Iterator[tuple[float, list[str], np.ndarray]]:
    """Stream (stamp [s], channel names, values) of every measurement sample, in bag order.

    One message at a time: memory does not grow with the bag (offline analysis of a long run).
    A bag recorded from ``/blade/measurement_blocks`` only (fast runs) is read block by block,
    row by row; its stamps equal the per-sample header stamps bit for bit. A message the live
    analyzer drops (malformed, NaN, a bad stamp) is skipped here too, and counted in
    ``skipped``.

    Raises
    ------
    BagError
        No such topic, a topic of another type, or an unreadable / corrupt / truncated bag.
    """
    try:
        with Reader(Path(path)) as reader:
            conns, blocks = _measurement_source(path, reader, topic)
            decoder = _SampleDecoder(path, blocks, skipped)
            for conn, _t, raw in reader.messages(connections=conns):
                yield from decoder.samples(conn, raw)
    except BagError:
        raise
    except Exception as exc:
        raise read_error(path, topic, exc) from exc


def _measurements(stamps: list[float], names: list[str], rows: list[np.ndarray]) -> Measurements:
    return Measurements(np.asarray(stamps), names, np.vstack(rows) if rows else np.zeros((0, 0)))


def read_measurements(path: str | Path, topic: str = MEASUREMENTS_TOPIC) -> Measurements:
    """Deserialize every measurement sample of a bag (in bag order), into memory."""
    stamps, rows = [], []
    names: list[str] = []
    for stamp, sample_names, values in iter_measurements(path, topic):
        names = sample_names
        stamps.append(stamp)
        rows.append(values)
    return _measurements(stamps, names, rows)


@dataclass(frozen=True)
class StatusRecord:
    """One DiagnosticStatus of a recorded DiagnosticArray: the array's header stamp [ns], the
    status's name and message, and its keys."""

    stamp_ns: int
    name: str
    message: str
    keys: dict[str, str]


def _status_records(msg: Any) -> list[StatusRecord]:
    stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    return [StatusRecord(stamp, st.name, st.message, {kv.key: kv.value for kv in st.values})
            for st in msg.status]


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
                out += _status_records(TYPESTORE.deserialize_cdr(raw, conn.msgtype))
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
    return programme_marks(read_status_records(path, topic))


def programme_marks(records: Iterable[StatusRecord]) -> list[tuple[float, int | None]]:
    """(time, point index) of the valid programme marks among recorded programme statuses."""
    marks = []
    for record in records:
        try:
            item = decode_programme_keys(record.keys, record.message)
        except ValueError:
            continue
        if isinstance(item, ProgrammeMark):
            marks.append((item.time, item.index))
    return marks


@dataclass
class Recording:
    """A bag read in one pass: its measurement samples and the statuses of some topics."""

    measurements: Measurements
    statuses: dict[str, list[StatusRecord]]
    skipped: Skipped = field(default_factory=Skipped)   # measurement messages dropped


def read_recording(path: str | Path, status_topics: Sequence[str]) -> Recording:
    """The measurement samples (as :func:`read_measurements`) and every status recorded on
    ``status_topics`` (as :func:`read_status_records`, a topic absent from the bag giving none),
    in one pass over the bag."""
    try:
        with Reader(Path(path)) as reader:
            conns, blocks = _measurement_source(path, reader, MEASUREMENTS_TOPIC)
            decoder = _SampleDecoder(path, blocks)
            status_of: dict[int, str] = {}
            for topic in status_topics:
                for conn in topic_connections(reader, topic):
                    status_of[conn.id] = topic
            status_conns = [c for c in reader.connections if c.id in status_of]
            statuses: dict[str, list[StatusRecord]] = {t: [] for t in status_topics}
            stamps: list[float] = []
            rows: list[np.ndarray] = []
            names: list[str] = []
            for conn, _t, raw in reader.messages(connections=[*conns, *status_conns]):
                topic = status_of.get(conn.id)
                if topic is not None:
                    statuses[topic] += _status_records(TYPESTORE.deserialize_cdr(raw, conn.msgtype))
                    continue
                for stamp, sample_names, values in decoder.samples(conn, raw):
                    names = sample_names
                    stamps.append(stamp)
                    rows.append(values)
    except BagError:
        raise
    except Exception as exc:
        raise read_error(path, MEASUREMENTS_TOPIC, exc) from exc
    return Recording(_measurements(stamps, names, rows), statuses, decoder.skipped)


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
