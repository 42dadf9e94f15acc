#!/usr/bin/env bash
# Configures (once) and builds seamap in BUILD_DIR (default: build/, Release).
# Usage: scripts/build.sh [extra cmake args]; env BUILD_DIR, BUILD_TYPE, JOBS.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
type="${BUILD_TYPE:-Release}"
jobs="${JOBS:-2}"
if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE="$type" "$@"
fi
cmake --build "$build" -j "$jobs"
