#!/usr/bin/env bash
# The test command: installs what is missing, builds, runs the whole ctest suite.
# Extra arguments go to ctest (e.g. scripts/test.sh -L unit).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/install-deps.sh"
# CI builds with warnings as errors.
if [ -n "${CI:-}" ]; then "$root/scripts/build.sh" -DSEAMAP_WERROR=ON; else "$root/scripts/build.sh"; fi
export SEAMAP_DATA="${SEAMAP_DATA:-$root/../shared/data}"
cd "${BUILD_DIR:-$root/build}"
ctest --output-on-failure --timeout 900 -j 2 "$@"
