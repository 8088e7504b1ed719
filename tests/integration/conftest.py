"""Launch-free node tests: a fresh rclpy Context per test, one executor, nodes in process.

The domain id comes from tests/conftest.py (one per pytest-xdist worker); DDS stays on loopback.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from ros_harness import RosHarness

pytestmark = pytest.mark.timeout(120)


@pytest.fixture()
def ros() -> RosHarness:
    harness = RosHarness()
    try:
        yield harness
    finally:
        harness.close()
