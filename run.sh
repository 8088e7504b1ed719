#!/usr/bin/env bash
# The main job: set up .venv (first run) and run a tunnel campaign, by default campaign 1
# (model II linear flutter search, fast mode). Extra arguments go to `blade-tunnel run`:
#   ./run.sh campaigns/03_freeplay_initial_disturbance.yaml --output runs/freeplay
set -euo pipefail
cd "$(dirname "$0")"
tools/bootstrap.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # DDS stays on loopback
if [ $# -eq 0 ]; then
    set -- campaigns/01_model_II_flutter_search.yaml
fi
exec .venv/bin/blade-tunnel run "$@"
