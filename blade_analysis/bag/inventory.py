"""What a bag holds, counted from its data, not from metadata.yaml (``bag info``).

metadata.yaml is a summary a recorder writes at the end: a killed recorder leaves none (``bag
recover`` writes one), and a hand-edited or corrupted one can say anything. The counts and the
time range here come from the storage itself, without reading the messages:

* **mcap**: each chunk's header (its first and last log time) and its message index records
  (one entry per message and channel), stepping over the chunks' compressed contents; the
  channels from the summary section or the data section;
* **sqlite3**: one ``GROUP BY`` over the ``messages`` table.
"""

from __future__ import annotations

import sqlite3
import struct
from dataclasses import dataclass, field
from pathlib import Path

from .errors import BagError

__all__ = ["Inventory", "data_inventory"]

_MAGIC = b"\x89MCAP0\r\n"


@dataclass
class Inventory:
    """Messages per topic and the log-time range of a bag's data."""

    counts: dict[str, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    #: mcap files whose chunks carry no message index (another writer's): their messages are
    #: not counted here (the caller falls back on metadata.yaml for them, and says so)
    unindexed: list[str] = field(default_factory=list)

    @property
    def messages(self) -> int:
        return sum(self.counts.values())

    def add(self, topic: str, count: int, start: int | None, end: int | None) -> None:
        self.counts[topic] = self.counts.get(topic, 0) + count
        if count and start is not None:
            self.start_ns = start if self.start_ns is None else min(self.start_ns, start)
        if count and end is not None:
            self.end_ns = end if self.end_ns is None else max(self.end_ns, end)


def data_inventory(path: str | Path) -> Inventory:
    """The counts and time range of a bag directory (or one storage file) from its data."""
    src = Path(path)
    files = sorted(src.iterdir()) if src.is_dir() else [src]
    inventory = Inventory()
    for file in files:
        if file.suffix == ".mcap":
            _mcap(file, inventory)
        elif file.suffix == ".db3":
            _sqlite(file, inventory)
    return inventory


def _string(data: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", data, pos)
    return data[pos + 4:pos + 4 + n].decode("utf-8", "replace"), pos + 4 + n


def _mcap(file: Path, inventory: Inventory) -> None:
    channels: dict[int, str] = {}
    per_channel: dict[int, int] = {}
    chunk_times: list[tuple[int, int, set[int]]] = []   # (start, end, channels in the chunk)
    size = file.stat().st_size
    try:
        with file.open("rb") as fh:
            if fh.read(len(_MAGIC)) != _MAGIC:
                raise BagError(f"{file} is not an mcap file")
            offset = len(_MAGIC)
            current: tuple[int, int, set[int]] | None = None
            while offset + 9 <= size:
                fh.seek(offset)
                head = fh.read(9)
                op = head[0]
                (length,) = struct.unpack_from("<Q", head, 1)
                if offset + 9 + length > size:
                    break                           # a truncated last record
                if op == 0x06:                      # Chunk: its log-time range
                    start, end = struct.unpack("<QQ", fh.read(16))
                    current = (start, end, set())
                    chunk_times.append(current)
                elif op == 0x07:                    # MessageIndex: channel, (time, offset)[]
                    content = fh.read(length)
                    (channel,) = struct.unpack_from("<H", content, 0)
                    (nbytes,) = struct.unpack_from("<I", content, 2)
                    per_channel[channel] = per_channel.get(channel, 0) + nbytes // 16
                    if current is not None and nbytes:
                        current[2].add(channel)
                elif op == 0x04:                    # Channel
                    content = fh.read(length)
                    (channel,) = struct.unpack_from("<H", content, 0)
                    channels[channel], _ = _string(content, 4)
                offset += 9 + length
    except (OSError, struct.error) as exc:
        raise BagError(f"cannot read {file}: {exc}") from exc
    if chunk_times and not per_channel:
        inventory.unindexed.append(file.name)
        return
    for channel, topic in channels.items():
        count = per_channel.get(channel, 0)
        times = [(s, e) for s, e, used in chunk_times if channel in used]
        inventory.add(topic, count, min((s for s, _ in times), default=None),
                      max((e for _, e in times), default=None))


def _sqlite(file: Path, inventory: Inventory) -> None:
    try:
        with sqlite3.connect(f"file:{file}?mode=ro", uri=True) as db:
            rows = db.execute("SELECT t.name, COUNT(m.id), MIN(m.timestamp), MAX(m.timestamp) "
                              "FROM topics t LEFT JOIN messages m ON m.topic_id = t.id "
                              "GROUP BY t.id").fetchall()
    except sqlite3.Error as exc:
        raise BagError(f"cannot read {file}: {exc}") from exc
    for topic, count, start, end in rows:
        inventory.add(str(topic), int(count), start, end)
