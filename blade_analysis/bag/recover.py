"""Recovery of a killed recording (no footer, no metadata.yaml), in the spirit of ``ros2 bag
reindex``: :func:`recover` scans the mcap records (or the committed sqlite3 rows) and writes a
readable bag of every complete chunk; :func:`check_chunks` names the damaged ones."""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Any

from rosbags.interfaces import Qos


from .errors import BagError
from .schema import qos_record
from .writer import BagWriter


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
