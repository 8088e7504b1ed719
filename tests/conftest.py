"""Shared test setup.

DDS must stay on loopback: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST is set here, at import,
before any test can call rclpy.init(). Each pytest-xdist worker gets its own ROS_DOMAIN_ID:
base + worker index. The base is BLADE_TUNNEL_TEST_DOMAIN_BASE if set, else drawn from the
run's xdist id (shared by its workers) among 10, 12, …, 98, so that two test runs on one host
(two checkouts, a CI job beside a developer) do not cross-talk either: a fixed base did, and
a second run's simulator then fed the first run's recorders.
"""

from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
for _threads in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_threads, "1")   # before numpy loads: see test.sh
os.environ.pop("ROS_STATIC_PEERS", None)
_worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
_index = int(_worker[2:]) if _worker.startswith("gw") and _worker[2:].isdigit() else 0


def _domain_base() -> int:
    if "BLADE_TUNNEL_TEST_DOMAIN_BASE" in os.environ:
        return int(os.environ["BLADE_TUNNEL_TEST_DOMAIN_BASE"])
    import zlib

    run = os.environ.get("PYTEST_XDIST_TESTRUNUID") or f"pid{os.getpid()}"
    return 10 + 2 * (zlib.crc32(run.encode()) % 45)


os.environ["ROS_DOMAIN_ID"] = str((_domain_base() + _index) % 100)

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

# The property tests draw the same examples on every run and machine ("ci", the default): a
# suite that passed passes again, and CI cannot fail on a first-time draw. A search for new
# counterexamples: `./test.sh --hypothesis-profile=explore` (random draws, more of them).
settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore", max_examples=500, database=None)
settings.load_profile(os.environ.get("BLADE_TUNNEL_HYPOTHESIS", "ci"))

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
