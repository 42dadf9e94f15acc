#!/usr/bin/env bash
# Dense stereo on Middlebury 2003 (cones, teddy; SEAMAP_DATA): seamap's
# matcher beside OpenCV's StereoSGBM at its stereo_match sample settings, in
# one run: bad-pixel rates (> 1 px, > 2 px) and density over the known,
# non-occluded pixels (the right view's ground truth agrees within 1 px), and
# the matching time (one pair, median of 5 runs). Target (issue 7): bad-2 at
# most 0.6x OpenCV's at equal or higher density, in at most 1.5x its time.
# Usage: scripts/bench-dense.sh [BUILD_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
seamap="$build/seamap"
data="${SEAMAP_DATA:-$root/../shared/data}/middlebury_2003"
work="$build/bench-dense"
mkdir -p "$work"
echo "dense stereo, Middlebury 2003 (non-occluded pixels), $(nproc) cores, $(date +%F)"
printf "  %-7s %-11s %7s %7s %8s %9s\n" scene matcher "bad1 %" "bad2 %" "density" "time ms"
# Configurations: name and seamap disparity flags. "seamap" is the dense
# stage's matcher (with its subpixel refinement, made for smooth seafloors),
# "seamap-sgm" the same without the refinement.
configs=("opencv:--preset opencv" "seamap:--preset seamap" "seamap-sgm:--preset seamap --subpixel-iterations 0")
for scene in cones teddy; do
  for config in "${configs[@]}"; do
    preset="${config%%:*}"
    flags="${config#*:}"
    for run in 1 2 3 4 5; do
      # shellcheck disable=SC2086
      "$seamap" -q disparity "$data/$scene/im2.ppm" "$data/$scene/im6.ppm" --output "$work/$scene-$preset.tif" \
        --gt "$data/$scene/disp2.pgm" --gt-right "$data/$scene/disp6.pgm" --gt-scale 4 $flags \
        > "$work/$scene-$preset-$run.json"
    done
    /usr/bin/python3 - "$work" "$scene" "$preset" <<'PY'
import json, statistics, sys
work, scene, preset = sys.argv[1:4]
runs = [json.load(open(f"{work}/{scene}-{preset}-{r}.json")) for r in range(1, 6)]
j = runs[0]
t = statistics.median(r["seconds"] for r in runs)
print(f"  {scene:<7} {preset:<11} {100 * j['bad1']:7.2f} {100 * j['bad2']:7.2f} {100 * j['density']:7.1f}% {1000 * t:9.1f}")
PY
  done
done
