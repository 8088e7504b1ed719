#!/usr/bin/env bash
# The main job: set up .venv (first run) and run the model II demo. Extra arguments go to
# `blade-tunnel demo` (see `./run.sh --help`).
set -euo pipefail
cd "$(dirname "$0")"
tools/bootstrap.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # DDS stays on loopback
exec .venv/bin/blade-tunnel demo "$@"
