#!/usr/bin/env bash
# The whole test suite as a slow machine would run it: both pytest workers (and every process
# they start: nodes, ros2 CLI, analyzer workers) pinned to one core, with a CPU-bound competitor
# (a busy loop) on that same core, so that no test process gets more than half of one core.
# Proof that the suite waits on simulated time and events, never on the wall clock.
#
# Usage: tools/slow_machine.sh [pytest arguments]     e.g. tools/slow_machine.sh tests/integration
# Environment: SLOW_MACHINE_CORE (default 0) is the core shared by the tests and the competitor.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v taskset >/dev/null || { echo "slow_machine: taskset (util-linux) is needed" >&2; exit 2; }
core="${SLOW_MACHINE_CORE:-0}"
tools/bootstrap.sh test
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
taskset -c "$core" sh -c 'while :; do :; done' &
competitor=$!
trap 'kill "$competitor" 2>/dev/null || true' EXIT INT TERM
echo "slow_machine: tests and a busy loop (pid $competitor) share core $core"
start=$(date +%s)
status=0
taskset -c "$core" .venv/bin/pytest -n 2 --dist loadgroup -p no:cacheprovider "$@" || status=$?
echo "slow_machine: pytest exited with $status after $(( $(date +%s) - start )) s of wall time"
exit "$status"
