"""Shared test setup.

DDS must stay on loopback: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST is set here, at import,
before any test can call rclpy.init(). Each pytest-xdist worker gets its own ROS_DOMAIN_ID
(base 40, or BLADE_TUNNEL_TEST_DOMAIN_BASE) so parallel runs cannot cross-talk.
"""

from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)
_worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
_index = int(_worker[2:]) if _worker.startswith("gw") and _worker[2:].isdigit() else 0
os.environ["ROS_DOMAIN_ID"] = str(
    (int(os.environ.get("BLADE_TUNNEL_TEST_DOMAIN_BASE", "40")) + _index) % 100)

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from blade_sim.params import BladeModel, load_blade  # noqa: E402


@pytest.fixture(scope="session")
def model_ii() -> BladeModel:
    """Table 1 model II as shipped."""
    return load_blade("model_II")


@pytest.fixture(scope="session")
def model_i() -> BladeModel:
    """Table 1 model I as shipped."""
    return load_blade("model_I")


@pytest.fixture()
def rng() -> np.random.Generator:
    """A seeded generator."""
    return np.random.default_rng(12345)
