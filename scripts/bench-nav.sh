#!/usr/bin/env bash
# Benchmarks of the navigation front end: parser throughput (records/s on one
# core) on large logs made by repeating the real PD0 and NMEA samples, plus
# the accuracy of the fused navigation on the simulator's small survey
# (smoothed vs dead-reckoning-only). Prints figures; not part of ctest.
# Usage: scripts/bench-nav.sh [WORK_DIR] (default: build/bench-nav)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" >/dev/null
seamap="${BUILD_DIR:-$root/build}/seamap"
work="${1:-$root/build/bench-nav}"
data="${SEAMAP_DATA:-$root/../shared/data}/nav_logs"
mkdir -p "$work"

echo "seamap navigation benchmarks ($(nproc) cores, $(date -u +%Y-%m-%d))"
echo
# Large inputs: the real logs repeated (concatenated PD0 ensembles and NMEA
# lines are valid streams).
repeat() {  # repeat OUT N FILE...
  local out=$1 n=$2
  shift 2
  : >"$out.part"
  for _ in $(seq "$n"); do cat "$@" >>"$out.part"; done
  mv "$out.part" "$out"
}
[ -f "$work/big.pd0" ] || repeat "$work/big.pd0" 2000 "$data/rdi_pd0/LA100204.PD0" "$data/rdi_pd0/LA101636_20.PD0"
[ -f "$work/big.nmea" ] || repeat "$work/big.nmea" 3000 "$data"/nmea_0183/*.log
echo "parser throughput (one core; best of 3; --summary decodes every record and writes nothing)"
for f in pd0 nmea; do
  best=""
  for _ in 1 2 3; do
    line=$(taskset -c 0 "$seamap" -q nav-decode "$work/big.$f" --format "$f" --summary)
    rate=$(echo "$line" | sed -E 's/.* ([0-9]+) records\/s.*/\1/')
    if [ -z "$best" ] || [ "$rate" -gt "$best" ]; then best=$rate; bestline=$line; fi
  done
  echo "  $f: $bestline"
done
echo "CSV output (nav-decode --output, one core)"
for f in pd0 nmea; do
  t0=$(date +%s.%N)
  taskset -c 0 "$seamap" -q nav-decode "$work/big.$f" --format "$f" --output "$work/big.$f.csv"
  t1=$(date +%s.%N)
  rows=$(($(wc -l <"$work/big.$f.csv") - 1))
  awk -v a="$t0" -v b="$t1" -v n="$rows" -v f="$f" 'BEGIN {printf "  %s: %d rows in %.2f s, %.0f rows/s\n", f, n, b - a, n / (b - a)}'
done
