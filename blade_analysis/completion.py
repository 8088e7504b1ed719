"""The per-sample measurement topic of a bag, made whole from the measurement blocks (pure).

The simulator publishes every sample twice: one ``sensor_msgs/JointState`` per sample on
``blade/measurements`` and the same samples in blocks of ``block_samples`` on
``blade/measurement_blocks``. A subscriber that falls behind loses per-sample messages from its
history (a slow or busy machine: 8-28 % seen at 1 kHz, issue 25); the blocks, a hundred times
fewer messages, arrive whole. :class:`SampleCompletion` merges the two for the recorder: what it
writes on the per-sample topic is every sample, in stamp order, none twice:

* a sample covered by a block is written from the block (re-encoded as the simulator's own
  ``JointState``, byte for byte), whether or not its per-sample message arrived;
* a per-sample message newer than the last block is held until a block covers it, or until
  it is ``hold_ns`` of sample time older than the newest sample heard (a rig that publishes no
  blocks: it is then written as it came);
* at the end (:meth:`close`) what is still held is written: the samples after the last block.

What is written is ``(stamp_ns, raw)`` pairs in increasing stamp order.
"""

from __future__ import annotations

import bisect
import struct
from collections import deque
from collections.abc import Sequence

__all__ = ["SampleCompletion", "header_stamp_ns"]

#: Sample time a per-sample message is held for a block that covers it, before the first
#: block is seen [ns]; afterwards three block spans.
DEFAULT_HOLD_NS = 300_000_000
#: A per-sample stamp further ahead of the newest heard than this [ns] does not move the hold
#: on (a stray publisher's message would otherwise release every held sample at once).
MAX_LEAP_NS = 10_000_000_000


def header_stamp_ns(raw: bytes) -> int:
    """The header stamp [ns] of a CDR-serialized message that starts with a std_msgs/Header
    (JointState does): after the 4-byte encapsulation, int32 sec and uint32 nanosec."""
    if len(raw) < 12:
        raise ValueError("a message too short to hold a header stamp")
    little = raw[1] & 1
    sec, nanosec = struct.unpack_from("<iI" if little else ">iI", raw, 4)
    return sec * 1_000_000_000 + nanosec


class SampleCompletion:
    """Every sample once, in stamp order, from per-sample messages and blocks (module doc)."""

    def __init__(self, hold_ns: int = DEFAULT_HOLD_NS) -> None:
        self.hold_ns = int(hold_ns)
        self.last_written = -1                 # stamp [ns] of the last sample written
        self.newest_heard = -1
        self._held: deque[tuple[int, bytes]] = deque()
        self.from_blocks = 0                   # samples written from blocks
        self.from_samples = 0                  # samples written from their own message
        self.blocks_seen = 0

    def sample(self, stamp_ns: int, raw: bytes) -> list[tuple[int, bytes]]:
        """A per-sample message: what is due for writing now."""
        if stamp_ns <= self.last_written:
            return []                          # written already (from a block)
        if self.newest_heard < 0 or stamp_ns <= self.newest_heard + MAX_LEAP_NS:
            self.newest_heard = max(self.newest_heard, stamp_ns)   # (not a stray far ahead)
        if not self._held or stamp_ns > self._held[-1][0]:
            self._held.append((stamp_ns, raw))
        else:                                  # out of order (a stray publisher): in its place
            position = bisect.bisect_left(self._held, stamp_ns, key=lambda item: item[0])
            if self._held[position][0] != stamp_ns:
                self._held.insert(position, (stamp_ns, raw))
        return self._release()

    def block(self, stamps_ns: Sequence[int], raws: Sequence[bytes]) -> list[tuple[int, bytes]]:
        """The samples of one block (their stamps and re-encoded messages): what is due now."""
        out: list[tuple[int, bytes]] = []
        if len(stamps_ns) == 0:
            return out
        self.blocks_seen += 1
        span = int(stamps_ns[-1]) - int(stamps_ns[0])
        self.hold_ns = max(self.hold_ns if self.blocks_seen > 1 else 0, 3 * span,
                           DEFAULT_HOLD_NS // 3)
        end = int(stamps_ns[-1])
        # held samples before the block's first stamp that no block covers: as they came
        first = int(stamps_ns[0])
        while self._held and self._held[0][0] < first:
            stamp, raw = self._held.popleft()
            if stamp > self.last_written:
                out.append((stamp, raw))
                self.last_written = stamp
                self.from_samples += 1
        for stamp, raw in zip(stamps_ns, raws):
            stamp = int(stamp)
            if stamp > self.last_written:
                out.append((stamp, raw))
                self.last_written = stamp
                self.from_blocks += 1
        while self._held and self._held[0][0] <= end:
            self._held.popleft()
        self.newest_heard = max(self.newest_heard, end)
        return out

    def _release(self) -> list[tuple[int, bytes]]:
        out: list[tuple[int, bytes]] = []
        while self._held and self._held[0][0] < self.newest_heard - self.hold_ns:
            stamp, raw = self._held.popleft()
            if stamp > self.last_written:
                out.append((stamp, raw))
                self.last_written = stamp
                self.from_samples += 1
        return out

    def close(self) -> list[tuple[int, bytes]]:
        """The end of the recording: every sample still held."""
        out: list[tuple[int, bytes]] = []
        while self._held:
            stamp, raw = self._held.popleft()
            if stamp > self.last_written:
                out.append((stamp, raw))
                self.last_written = stamp
                self.from_samples += 1
        return out

    @property
    def held(self) -> int:
        return len(self._held)
