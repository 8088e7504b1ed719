#!/usr/bin/env bash
# The whole test suite: set up .venv with the test extras (first run), then run pytest on both
# cores against the installed package. Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")"
tools/bootstrap.sh test
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # DDS stays on loopback (conftest sets it too)
exec .venv/bin/pytest -n 2 --dist loadgroup -p no:cacheprovider "$@"
