#!/usr/bin/env bash
# Dense stereo on Middlebury 2003 (cones, teddy; SEAMAP_DATA): seamap's
# matcher beside OpenCV's StereoSGBM at its stereo_match sample settings, in
# one run: bad-pixel rates (> 1 px, > 2 px) and density over the known,
# non-occluded pixels (the right view's ground truth agrees within 1 px), and
# the matching time of one pair (warm: the median of --repeat calls in one
# process). The configurations take turns, round after round, so that a slow
# spell of the machine hits all of them; the time ratio to OpenCV is the
# median over the rounds of each round's ratio. Target (issue 7): bad-2 at
# most 0.6x OpenCV's at equal or higher density, in at most 1.5x its time.
# Usage: scripts/bench-dense.sh [BUILD_DIR] [THREADS...]   (default: all cores, then 1)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
shift || true
thread_counts=("$@")
[ ${#thread_counts[@]} -gt 0 ] || thread_counts=("$(nproc)" 1)
seamap="$build/seamap"
data="${SEAMAP_DATA:-$root/../shared/data}/middlebury_2003"
work="$build/bench-dense"
rounds=7
mkdir -p "$work"
echo "dense stereo, Middlebury 2003 (non-occluded pixels), $(nproc) cores, $(date +%F), $rounds rounds"
# Configurations: name and seamap disparity flags. "seamap" is the dense
# stage's matcher (one SGBM pass with its own left-right check, subpixel
# refinement made for smooth seafloors), "seamap-sgm" the same without the
# refinement, "seamap-full" with the two-pass subpixel left-right check.
configs=("opencv:--preset opencv" "seamap:--preset seamap" "seamap-sgm:--preset seamap --subpixel-iterations 0"
  "seamap-full:--preset seamap --lr-check full --lr-max-diff-px 0.5")
for threads in "${thread_counts[@]}"; do
  echo "matcher threads: $threads (OpenCV's 5-path SGBM is single-threaded)"
  printf "  %-7s %-11s %7s %7s %8s %9s %9s\n" scene matcher "bad1 %" "bad2 %" "density" "time ms" "x opencv"
  for scene in cones teddy; do
    for run in $(seq 1 "$rounds"); do
      for config in "${configs[@]}"; do
        preset="${config%%:*}"
        flags="${config#*:}"
        # shellcheck disable=SC2086
        "$seamap" -q disparity "$data/$scene/im2.ppm" "$data/$scene/im6.ppm" --output "$work/$scene-$preset.tif" \
          --gt "$data/$scene/disp2.pgm" --gt-right "$data/$scene/disp6.pgm" --gt-scale 4 --repeat 5 \
          --threads "$threads" $flags > "$work/$scene-$preset-$run.json"
      done
    done
    /usr/bin/python3 - "$work" "$scene" "$rounds" "${configs[@]}" <<'PY'
import json, statistics, sys
work, scene, rounds = sys.argv[1], sys.argv[2], int(sys.argv[3])
names = [c.split(":")[0] for c in sys.argv[4:]]
runs = {n: [json.load(open(f"{work}/{scene}-{n}-{r}.json")) for r in range(1, rounds + 1)] for n in names}
for n in names:
    j = runs[n][0]
    t = statistics.median(r["seconds"] for r in runs[n])
    ratio = statistics.median(a["seconds"] / b["seconds"] for a, b in zip(runs[n], runs["opencv"]))
    print(f"  {scene:<7} {n:<11} {100 * j['bad1']:7.2f} {100 * j['bad2']:7.2f} {100 * j['density']:7.1f}% {1000 * t:9.1f} {ratio:9.2f}")
PY
  done
done
