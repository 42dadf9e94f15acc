#!/usr/bin/env bash
# Benchmarks of `seamap odometry`: the KITTI subsets (seq 06 and 01, 51 frames
# each) scored by the KITTI devkit protocol over 10-40 m sub-segments, for each
# front end and objective, with and without the sliding-window adjustment, with
# the speed and where the time goes; then the
# simulated small survey (relative error and edge NEES against ground truth).
# Prints figures; not part of ctest.
# Usage: scripts/bench-odometry.sh [WORK_DIR] (default: build/bench-odometry)
. "$(dirname "$0")/bench-common.sh" bench-odometry "${1:-}"
data="$data/kitti_odometry"

echo "seamap odometry benchmarks ($(nproc) cores, $(date -u +%Y-%m-%d))"
echo
echo "KITTI (devkit protocol, sub-segments of 10/20/30/40 m; libviso2 VISO2-S on these frames: seq06 0.94 %, seq01 7.7 %,"
echo "0.021-0.026 deg/m; targets: seq06 <= 0.45 %, seq01 <= 3.5 %, <= 0.01 deg/m)"
# front end, two-pair objective, sliding window (pairs; 2: none)
configs=("klt reprojection 6" "klt reprojection 2" "klt ml3d 6" "klt ml3d 2" "klt spbm 6" "klt spbm 2"
         "orb reprojection 6" "orb reprojection 2" "sift reprojection 6" "sift reprojection 2")
printf "  %-5s %-27s %9s %10s %8s %8s %9s %8s %s\n" seq method "t err %" "r deg/m" "ok/50" "NEES/6" "pairs/s" "offset" "time: decode / front end / motion / window (s)"
for seq in 06 01; do
  dir="$data/seq${seq}_frames000000-000050"
  out="$work/kitti$seq"
  "$seamap" -q ingest "$dir" --out "$out"
  for config in "${configs[@]}"; do
    read -r features objective window <<<"$config"
    name="$features+$objective+w$window"
    log=$("$seamap" odometry --out "$out" --features "$features" --objective "$objective" --window-size "$window" 2>&1 |
      grep "pairs:" | tail -1)
    "$seamap" evaluate --products "$out/products" --trajectory trajectory_odometry.csv --kitti-poses "$dir/poses.txt" \
      >"$out/eval-$name.json"
    /usr/bin/python3 - "$out/eval-$name.json" "$seq" "$name" "$log" <<'PY'
import json, re, sys
d = json.load(open(sys.argv[1])); k = d["kitti"]; e = d["odometry_edges"]; log = sys.argv[4]
rate = re.search(r"([0-9.]+) pairs/s", log); offset = re.search(r"disparity offset ([-0-9.]+)", log)
times = re.search(r"decode ([0-9.]+) s, front end ([0-9.]+) s, motion ([0-9.]+) s, window ([0-9.]+) s", log)
print(f"  {sys.argv[2]:<5} {sys.argv[3]:<27} {k['translation_pct']:9.3f} {k['rotation_deg_per_m']:10.4f} {e['ok']:5d}/50 "
      f"{e['mean_nees_per_dof']:8.1f} {float(rate.group(1)) if rate else 0:9.1f} {offset.group(1) if offset else '-':>8} "
      f"{' / '.join(times.groups()) if times else ''}")
PY
  done
done

# One line for a simulated survey's evaluation: JSON, name, the stage's log line.
sim_row() {
  /usr/bin/python3 - "$@" <<'PY'
import json, re, sys
d = json.load(open(sys.argv[1])); t = d["trajectory"]; e = d["odometry_edges"]
rate = re.search(r"([0-9.]+) pairs/s", sys.argv[3]); rescued = re.search(r"\(([0-9]+) rescued", sys.argv[3])
print(f"  {sys.argv[2]:<32} RPE/10 m {t['rpe']['translation_pct']:.3f} %, {t['rpe']['rotation_deg_per_m']:.4f} deg/m; "
      f"edges ok {e['ok']}/{e['edges']}, edge error rms {e['translation_rms_m'] * 1000:.1f} mm / {e['rotation_rms_deg']:.3f} deg, "
      f"NEES/dof {e['mean_nees_per_dof']:.2f}; {rescued.group(1) if rescued else 0} rescued; {float(rate.group(1)) if rate else 0:.1f} pairs/s")
PY
}

echo
sim="$work/small"
[ -f "$sim/gt/simulation.yaml" ] || "$seamap" -q simulate --preset small --seed 1 --out "$sim"
"$seamap" -q ingest "$sim" --out "$work/small_out" --no-check-images
echo "simulated small survey (186 pairs, 640x480; odometry-only trajectory anchored at the first prior; failed edges bridged by"
echo "the prior; nonav: vision alone, the navigation neither predicting tracking nor bridging; target: drift <= 0.5 % without navigation)"
for config in "reprojection 6 true" "reprojection 6 false" "reprojection 2 true" "ml3d 6 true" "ml3d 2 true" "spbm 6 true" \
              "spbm 2 true" "reprojection 6 false none"; do
  read -r objective window nav rescue <<<"$config"
  name="$objective+w$window"
  if [ "$nav" = false ]; then name="$name+nonav"; fi
  if [ -n "${rescue:-}" ]; then name="$name+rescue-$rescue"; fi
  log=$("$seamap" odometry --out "$work/small_out" --objective "$objective" --window-size "$window" --use-navigation "$nav" \
    --rescue-features "${rescue:-orb}" 2>&1 | grep "pairs:" | tail -1)
  "$seamap" evaluate --gt "$sim/gt" --products "$work/small_out/products" --trajectory trajectory_odometry.csv \
    >"$work/small-$name.json"
  sim_row "$work/small-$name.json" "$name" "$log"
done

echo
ring="$work/small_ring"
[ -f "$ring/gt/simulation.yaml" ] || "$seamap" -q simulate --preset small --seed 1 --ring-cameras 5 --out "$ring"
"$seamap" -q ingest "$ring" --out "$work/small_ring_out" --no-check-images
echo "simulated small survey with a five-camera ring (outwards, 55 deg down): the ring's voted motion vs the stereo pair"
for config in "multicam 2" "multicam 6" "reprojection 2"; do
  read -r objective window <<<"$config"
  name="$objective+w$window"
  log=$("$seamap" odometry --out "$work/small_ring_out" --objective "$objective" --window-size "$window" 2>&1 |
    grep "pairs:" | tail -1)
  "$seamap" evaluate --gt "$ring/gt" --products "$work/small_ring_out/products" --trajectory trajectory_odometry.csv \
    >"$work/small_ring-$name.json"
  sim_row "$work/small_ring-$name.json" "$name" "$log"
done
