"""SampleCompletion: the recorder's per-sample topic made whole from the measurement blocks.

Every sample once, in stamp order, whatever per-sample messages were lost; covered samples
come from their block; what no block covers is written as it came.
"""

from __future__ import annotations

import numpy as np

from blade_analysis.bag import JointStateEncoder
from blade_analysis.completion import SampleCompletion, header_stamp_ns

MS = 1_000_000
ENCODER = JointStateEncoder(["tip_twist", "root_pitch"])


def _raw(stamp_ns: int, tag: float) -> bytes:
    return ENCODER.encode(np.array([stamp_ns]), np.array([[tag, 0.0]]))[0]


def _tag(raw: bytes) -> float:
    return float(np.frombuffer(raw[-8 - 16:-8], dtype="<f8")[0])


def _block(first: int, count: int) -> tuple[list[int], list[bytes]]:
    stamps = [(first + k) * MS for k in range(count)]
    return stamps, [_raw(s, 2.0) for s in stamps]          # tag 2: from a block


def test_the_stamp_is_read_from_the_header():
    assert header_stamp_ns(_raw(12_345_678_901, 0.0)) == 12_345_678_901


def test_lost_samples_are_written_from_their_block_and_every_sample_once_in_order(rng):
    completion = SampleCompletion()
    completion.use_blocks()
    written: list[tuple[int, bytes]] = []
    lost = set(rng.choice(np.arange(1, 1001), size=150, replace=False).tolist())
    for k in range(1, 1001):
        if k not in lost:
            written += completion.sample(k * MS, _raw(k * MS, 1.0))   # tag 1: its own message
        if k % 100 == 0:
            written += completion.block(*_block(k - 99, 100))
    written += completion.close()
    stamps = [s for s, _ in written]
    assert stamps == [k * MS for k in range(1, 1001)]
    assert all(_tag(raw) == 2.0 for _s, raw in written)       # all covered by blocks
    assert completion.from_blocks == 1000


def test_the_samples_after_the_last_block_are_written_at_the_end():
    completion = SampleCompletion()
    completion.use_blocks()
    written: list[tuple[int, bytes]] = []
    for k in range(1, 251):
        written += completion.sample(k * MS, _raw(k * MS, 1.0))
        if k % 100 == 0:
            written += completion.block(*_block(k - 99, 100))
    written += completion.close()
    assert [s for s, _ in written] == [k * MS for k in range(1, 251)]
    assert [_tag(r) for s, r in written if s > 200 * MS] == [1.0] * 50


def test_without_blocks_the_samples_are_written_as_they_came_at_once():
    completion = SampleCompletion()
    written = [w for k in range(1, 301) for w in completion.sample(k * MS, _raw(k * MS, 1.0))]
    assert [s for s, _ in written] == [k * MS for k in range(1, 301)] and completion.held == 0
    assert completion.close() == []


def test_after_a_stall_the_queued_samples_wait_for_their_blocks():
    """A recorder stopped for 8 s gets, when it resumes, the last 5000 per-sample messages
    first and the blocks after them: nothing is written from the per-sample messages ahead of
    the blocks, so the 3000 samples only the blocks still hold go in as well."""
    completion = SampleCompletion()
    completion.use_blocks()
    written = completion.block(*_block(1, 100))
    for k in range(3101, 8101):                    # what the subscription still held
        written += completion.sample(k * MS, _raw(k * MS, 1.0))
    for first in range(101, 8101, 100):            # then the blocks, in order
        written += completion.block(*_block(first, 100))
    written += completion.close()
    assert [s for s, _ in written] == [k * MS for k in range(1, 8101)]
    assert completion.from_blocks == 8100


def test_a_late_first_block_and_a_stray_stamp_block_nothing():
    """Samples before the first block heard are written as they came; a stray message stamped
    far ahead (another publisher) is held, and the real samples after it still go in."""
    completion = SampleCompletion()
    completion.use_blocks()
    written: list[tuple[int, bytes]] = []
    for k in range(1, 151):
        written += completion.sample(k * MS, _raw(k * MS, 1.0))
        if k == 40:
            written += completion.sample(10**15, _raw(10**15, 9.0))
        if k == 150:
            written += completion.block(*_block(101, 50))     # the first block heard
    written += completion.close()
    stamps = [s for s, _ in written]
    assert stamps == [k * MS for k in range(1, 151)] + [10**15]
    assert [_tag(r) for s, r in written if s <= 100 * MS] == [1.0] * 100
    assert [_tag(r) for s, r in written if 100 * MS < s <= 150 * MS] == [2.0] * 50
