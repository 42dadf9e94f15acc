#!/usr/bin/env bash
# What decoding every image whole at ingest costs (ingest.check_images) on the
# simulator's small survey: ingest with and without the checks in alternating
# rounds, against ingest + odometry (the stages the check's cost is judged
# against). Prints figures; not part of ctest.
# Usage: scripts/bench-ingest.sh [WORK_DIR] [ROUNDS=3] (default: build/bench-ingest)
. "$(dirname "$0")/bench-common.sh" bench-ingest "${1:-}"
rounds="${2:-3}"
survey="$work/small"
[ -f "$survey/gt/simulation.yaml" ] || "$seamap" -q simulate --preset small --out "$survey"

seconds() { /usr/bin/time -f "%e" "$@" 2>&1 >/dev/null | tail -1; }
echo "seamap ingest image checks ($(nproc) cores, $(date -u +%Y-%m-%d)), small survey, $rounds alternating rounds"
with=() without=()
for round in $(seq "$rounds"); do
  without+=("$(seconds "$seamap" -q ingest "$survey" --out "$work/out" --check-images false)")
  with+=("$(seconds "$seamap" -q ingest "$survey" --out "$work/out" --check-images true)")
  echo "  round $round: ingest ${without[-1]} s without the checks, ${with[-1]} s with them"
done
odometry="$(seconds "$seamap" -q odometry --out "$work/out")"
median() { printf '%s\n' "$@" | sort -n | awk '{x[NR] = $1} END {print NR % 2 ? x[(NR + 1) / 2] : (x[NR / 2] + x[NR / 2 + 1]) / 2}'; }
mw="$(median "${with[@]}")" mo="$(median "${without[@]}")"
echo "  median ingest: $mo s without, $mw s with; odometry $odometry s"
awk -v w="$mw" -v o="$mo" -v d="$odometry" 'BEGIN {
  printf "  the checks add %.2f s: %.1f %% of ingest + odometry (target <= 15 %%)\n", w - o, 100 * (w - o) / (o + d) }'
