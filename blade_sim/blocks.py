"""The measurement-block wire format (``/blade/measurement_blocks``), pure: no rclpy.

A block is a ``std_msgs/Float64MultiArray`` with ``layout.dim`` = [samples, 1 + channels] and
row-major data; column 0 (``time``) is the sample's stamp in seconds, rounded to the nanosecond
as a header stamp is. :func:`block_rows` decodes it from any object with that shape (an rclpy
message live, a rosbags message offline); ``blade_sim.ros.interfaces.block_layout`` builds it.
Format: msg_docs/topics/blade_measurement_blocks.md.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BLOCK_TIME", "block_rows", "ns_seconds"]

#: First column of a block: the sample's stamp [s], rounded to the nanosecond like a header.
BLOCK_TIME = "time"


def block_rows(msg: object) -> tuple[list[str], np.ndarray]:
    """(channel names, values[samples, 1 + channels]) of a measurement block; column 0 is the
    stamp. Raises ValueError for a malformed block."""
    dims = msg.layout.dim  # type: ignore[attr-defined]
    if len(dims) != 2:
        raise ValueError(f"a measurement block needs 2 dims, got {len(dims)}")
    names = dims[1].label.split("|")
    if not names or names[0] != BLOCK_TIME or len(names) != dims[1].size:
        raise ValueError(f"bad block columns {dims[1].label!r}")
    data = np.asarray(msg.data, dtype=float)  # type: ignore[attr-defined]
    if data.size != dims[0].size * dims[1].size:
        raise ValueError(f"block holds {data.size} values, layout says "
                         f"{dims[0].size} x {dims[1].size}")
    return names[1:], data.reshape(dims[0].size, dims[1].size)


def ns_seconds(seconds: np.ndarray) -> np.ndarray:
    """Seconds rounded to the nanosecond and recombined as stamp_to_seconds does, so that block
    stamps equal the per-sample header stamps bit for bit."""
    total = np.rint(np.asarray(seconds, dtype=float) * 1e9).astype(np.int64)
    sec, nsec = np.divmod(total, 1_000_000_000)
    return sec.astype(float) + nsec.astype(float) * 1e-9
