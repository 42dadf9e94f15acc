# Sourced by the benchmark scripts: installs what is missing, builds seamap,
# and sets root, seamap, work (the script's first argument, default
# build/<name>, made absolute and created) and data ($SEAMAP_DATA); peak LOG
# prints the peak memory that a `/usr/bin/time -v` log recorded.
# Usage: . "$(dirname "$0")/bench-common.sh" NAME "${1:-}"
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" >/dev/null
seamap="${BUILD_DIR:-$root/build}/seamap"
work="$(realpath -m "${2:-$root/build/$1}")"
data="${SEAMAP_DATA:-$root/../shared/data}"
mkdir -p "$work"
peak() { grep "Maximum resident" "$1" | awk '{printf "%.0f MB", $6 / 1024}'; }
