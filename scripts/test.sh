#!/usr/bin/env bash
# The test command: installs what is missing, builds, runs the whole ctest suite.
# Extra arguments go to ctest (e.g. scripts/test.sh -L unit).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
export SEAMAP_DATA="${SEAMAP_DATA:-$root/../shared/data}"
cd "${BUILD_DIR:-$root/build}"
ctest --output-on-failure --timeout 900 -j 2 "$@"
