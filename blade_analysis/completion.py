"""The per-sample measurement topic of a bag, made whole from the measurement blocks (pure).

The simulator publishes every sample twice: one ``sensor_msgs/JointState`` per sample on
``blade/measurements`` and the same samples in blocks of ``block_samples`` on
``blade/measurement_blocks``. A subscriber that falls behind loses per-sample messages from its
history (a slow or busy machine: 8-28 % seen at 1 kHz, issue 25); the blocks, a hundred times
fewer messages, arrive whole. :class:`SampleCompletion` merges the two for the recorder, so
that the per-sample topic in the bag holds every sample, in stamp order, none twice:

* while no block stream feeds it (the rig publishes no blocks), every per-sample message is
  written as it came, at once;
* once it does (:meth:`use_blocks`), the blocks are the record: each sample of a block is
  written from the block (re-encoded as the simulator's own ``JointState``, byte for byte),
  whether or not its per-sample message arrived. A per-sample message is held until a block
  covers it (then it is dropped), or a block that starts after it arrives (the block stream
  missed it: it is written as it came), or the recording ends (:meth:`close`: the samples
  after the last block), or more than :data:`MAX_HELD` are held (the oldest is written).

What is written is ``(stamp_ns, raw)`` pairs in increasing stamp order.
"""

from __future__ import annotations

import bisect
import struct
from collections import deque
from collections.abc import Sequence

__all__ = ["MAX_HELD", "SampleCompletion", "header_stamp_ns"]

#: Per-sample messages held at most for the blocks that will cover them (10 s at 1 kHz; a
#: stalled recorder receives up to its subscription's depth, 5000, at once when it resumes).
MAX_HELD = 10_000
#: A per-sample stamp further ahead of the newest heard than this [ns] is not taken as the
#: newest (a stray publisher's message).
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

    def __init__(self) -> None:
        self.blocks = False                    # a block stream feeds this topic
        self.last_written = -1                 # stamp [ns] of the newest sample written
        self.newest_heard = -1                 # newest sample stamp heard, either way
        self._held: deque[tuple[int, bytes]] = deque()
        self.from_blocks = 0                   # samples written from blocks
        self.from_samples = 0                  # samples written from their own message

    def use_blocks(self) -> None:
        """From now on a block stream covers this topic (see the module docstring)."""
        self.blocks = True

    def _heard(self, stamp_ns: int) -> None:
        if self.newest_heard < 0 or stamp_ns <= self.newest_heard + MAX_LEAP_NS:
            self.newest_heard = max(self.newest_heard, stamp_ns)

    def _written(self, stamp_ns: int, raw: bytes, out: list[tuple[int, bytes]]) -> None:
        out.append((stamp_ns, raw))
        self.last_written = max(self.last_written, stamp_ns)
        self.from_samples += 1

    def sample(self, stamp_ns: int, raw: bytes) -> list[tuple[int, bytes]]:
        """A per-sample message: what is due for writing now."""
        self._heard(stamp_ns)
        out: list[tuple[int, bytes]] = []
        if not self.blocks:                    # no block will cover it: as it came
            self._written(stamp_ns, raw, out)
            return out
        if stamp_ns <= self.last_written:
            return out                         # written already (from a block)
        held = self._held
        if not held or stamp_ns > held[-1][0]:
            held.append((stamp_ns, raw))
        else:                                  # out of order (a stray publisher): in its place
            position = bisect.bisect_left(held, stamp_ns, key=lambda item: item[0])
            if held[position][0] != stamp_ns:
                held.insert(position, (stamp_ns, raw))
        while len(held) > MAX_HELD:            # no block for a long time: the oldest as came
            stamp, old = held.popleft()
            if stamp > self.last_written:
                self._written(stamp, old, out)
        return out

    def block(self, stamps_ns: Sequence[int], raws: Sequence[bytes]) -> list[tuple[int, bytes]]:
        """The samples of one block (their stamps and re-encoded messages): what is due now."""
        out: list[tuple[int, bytes]] = []
        if len(stamps_ns) == 0:
            return out
        first, end = int(stamps_ns[0]), int(stamps_ns[-1])
        held = self._held
        # held samples before the block's first stamp that no block covered: as they came
        while held and held[0][0] < first:
            stamp, raw = held.popleft()
            if stamp > self.last_written:
                self._written(stamp, raw, out)
        for stamp, raw in zip(stamps_ns, raws):
            stamp = int(stamp)
            if stamp > self.last_written:
                out.append((stamp, raw))
                self.last_written = stamp
                self.from_blocks += 1
        while held and held[0][0] <= end:
            held.popleft()
        self._heard(end)
        return out

    def close(self) -> list[tuple[int, bytes]]:
        """The end of the recording: every sample still held (those after the last block)."""
        out: list[tuple[int, bytes]] = []
        while self._held:
            stamp, raw = self._held.popleft()
            if stamp > self.last_written:
                self._written(stamp, raw, out)
        return out

    @property
    def held(self) -> int:
        return len(self._held)
