#!/usr/bin/env bash
# Create (or reuse) the project venv in .venv and install blade-tunnel into it.
# Usage: tools/bootstrap.sh [extra]   e.g. "test" installs the test dependencies too.
# Works on a fresh machine with only Python >= 3.11: if the venv module is missing
# (Debian's python3 without python3-venv), it installs python3-venv with apt-get.
set -euo pipefail
cd "$(dirname "$0")/.."
extra="${1:-}"

pick_python() {
  for candidate in python3.11 python3.12 python3.13 python3; do
    if command -v "$candidate" >/dev/null 2>&1 &&
       "$candidate" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)'; then
      echo "$candidate"; return 0
    fi
  done
  echo "blade-tunnel: no Python >= 3.11 found on PATH" >&2; return 1
}

say() { echo "blade-tunnel: $*" >&2; }

if [ ! -x .venv/bin/python ]; then
  py="$(pick_python)"
  say "creating the virtual environment .venv with $py (first run only) …"
  if ! "$py" -m venv .venv >/dev/null 2>&1; then
    rm -rf .venv
    echo "blade-tunnel: '$py -m venv' failed; installing the Debian venv package" >&2
    if command -v apt-get >/dev/null 2>&1; then
      ver="$("$py" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')"
      apt-get update -qq && (apt-get install -y -qq "python${ver}-venv" || apt-get install -y -qq python3-venv)
      "$py" -m venv .venv
    else
      echo "blade-tunnel: cannot create a venv and apt-get is not available" >&2; exit 1
    fi
  fi
  .venv/bin/python -m pip install --quiet --upgrade pip
fi
# A normal (non-editable) install: it also installs the ament index marker and package.xml
# that `ros2 run` needs (editable installs skip data files).
target="."
[ -n "$extra" ] && target=".[$extra]"
# setuptools reuses build/ between builds: a module deleted from the tree would live on there
# and in the installed copy
rm -rf build
say "installing blade-tunnel${extra:+ with the $extra extras} into .venv (the first run also \
fetches ROS 2, numpy, scipy, numba …) …"
start=$(date +%s)
.venv/bin/python -m pip install --quiet --upgrade --upgrade-strategy only-if-needed "$target"
say "installed in $(( $(date +%s) - start )) s"
# Compile the numba kernels into their on-disk cache now, not in the first test or simulation
# (under half a minute on a fresh install of a 2-core machine, each family in its own process
# at the same time, with progress lines; under a second afterwards). A campaign (./run.sh)
# needs the single-trajectory kernel only; the tests need the ensemble kernel as well.
families="single"
[ -n "$extra" ] && families="single ensemble"
.venv/bin/python -P -m blade_sim.warmup $families   # -P: the installed package, not ./blade_sim
