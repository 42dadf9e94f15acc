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
ingest() { seconds "$seamap" -q ingest "$survey" --out "$work/out" "$@"; }
with=() without=() noepi=() odo=()
for round in $(seq "$rounds"); do
  without+=("$(ingest --check-images false)")
  noepi+=("$(ingest --check-images true --min-epipolar-fraction 0)")
  with+=("$(ingest --check-images true)")
  odo+=("$(seconds "$seamap" -q odometry --out "$work/out")")
  echo "  round $round: ingest ${without[-1]} s without the checks, ${noepi[-1]} s decoding and checking each" \
       "image, ${with[-1]} s with the pairs' epipolar check too; odometry ${odo[-1]} s"
done
median() { printf '%s\n' "$@" | sort -n | awk '{x[NR] = $1} END {print NR % 2 ? x[(NR + 1) / 2] : (x[NR / 2] + x[NR / 2 + 1]) / 2}'; }
mw="$(median "${with[@]}")" mo="$(median "${without[@]}")" me="$(median "${noepi[@]}")" odometry="$(median "${odo[@]}")"
echo "  median ingest: $mo s without, $me s decoding, $mw s with every check; odometry $odometry s (median)"
awk -v w="$mw" -v o="$mo" -v e="$me" -v d="$odometry" 'BEGIN {
  printf "  decoding and the image checks add %.2f s: %.1f %% of ingest + odometry (target <= 15 %%)\n", e - o, 100 * (e - o) / (o + d)
  printf "  the epipolar check adds %.2f s more: all checks %.1f %% of ingest + odometry\n", w - e, 100 * (w - o) / (o + d) }'
