#!/usr/bin/env bash
# The whole test suite: set up .venv with the test extras (first run), then run pytest on both
# cores against the installed package. Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")"
tools/bootstrap.sh test
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # DDS stays on loopback (conftest sets it too)
# one BLAS thread per process: two workers on two cores, and OpenBLAS's spinning threads would
# otherwise starve the other worker's real-time node tests (conftest sets it too)
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
exec .venv/bin/pytest -n 2 --dist loadgroup -p no:cacheprovider "$@"
