#!/usr/bin/env bash
# Benchmarks of the foundation stages: simulator speed, ingest speed and memory
# (simulated survey and the real 4736-pose ACFR file), and the accuracy of the
# prior trajectory against ground truth. Prints figures; not part of ctest.
# Usage: scripts/bench-foundation.sh [WORK_DIR] (default: build/bench)
. "$(dirname "$0")/bench-common.sh" bench "${1:-}"

# Runs a command; prints "wall_s peak_MiB".
measure() {
  local log="$work/measure.log"
  if [ -x /usr/bin/time ]; then
    /usr/bin/time -f "%e %M" -o "$log" "$@" >/dev/null 2>&1
    awk '{printf "%8.2f s %8.0f MiB", $1, $2 / 1024}' "$log"
  else
    local t0=$(date +%s.%N)
    "$@" >/dev/null 2>&1
    awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN {printf "%8.2f s      ? MiB", b - a}'
  fi
}

echo "seamap foundation benchmarks ($(nproc) cores, $(date -u +%Y-%m-%d))"
echo
printf "%-44s %s\n" "step" "    wall     peak RSS"
for preset in tiny small; do
  printf "%-44s %s\n" "simulate --preset $preset --seed 1" \
    "$(measure "$seamap" -q simulate --preset "$preset" --seed 1 --out "$work/$preset")"
done
pairs=$(grep '^pairs:' "$work/small/gt/simulation.yaml" | awk '{print $2}')
printf "%-44s %s\n" "ingest small ($pairs pairs, images checked)" \
  "$(measure "$seamap" -q ingest "$work/small" --out "$work/out_small")"
printf "%-44s %s\n" "ingest small, no fixes" \
  "$(measure "$seamap" -q ingest "$work/small" --out "$work/out_small_dr" --no-fixes)"
if [ -f "$data/acfr_auv_format/stereo_pose_est.data" ]; then
  mkdir -p "$work/acfr"
  ln -sf "$data/acfr_auv_format/stereo_pose_est.data" "$work/acfr/stereo_pose_est.data"
  ln -sf "$data/acfr_auv_format/ng2_20070520_subset1.calib" "$work/acfr/ng2_20070520_subset1.calib"
  printf "%-44s %s\n" "ingest real ACFR (4736 poses, no images)" \
    "$(measure "$seamap" -q ingest "$work/acfr" --out "$work/out_acfr" --no-check-images)"
fi
if [ -d "$data/kitti_odometry/seq06_frames000000-000050" ]; then
  printf "%-44s %s\n" "ingest real KITTI seq 06 (51 pairs)" \
    "$(measure "$seamap" -q ingest "$data/kitti_odometry/seq06_frames000000-000050" --out "$work/out_kitti")"
fi

echo
echo "prior trajectory of the small survey against ground truth (left-camera positions)"
drift=$(grep '^dr_drift_fraction:' "$work/small/gt/simulation.yaml" | awk '{printf "%.2f", 100 * $2}')
echo "simulated dead-reckoning drift: $drift % of distance travelled"
for run in out_small_dr out_small; do
  "$seamap" -q evaluate --gt "$work/small/gt" --products "$work/$run/products" --output "$work/$run/eval.json" >/dev/null
  /usr/bin/python3 - "$work/$run/eval.json" "$run" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))["trajectory"]
label = "DR only (--no-fixes)" if sys.argv[2].endswith("_dr") else "DR + USBL fixes"
c = m["horizontal_consistency"]
print(f"  {label:22s} ATE rms {m['ate']['rms_m']:.3f} m (max {m['ate']['max_m']:.3f}), aligned rms "
      f"{m['ate_aligned']['rms_m']:.3f} m, RPE/10 m {m['rpe']['translation_pct']:.2f} %, "
      f"NEES/dof {c['mean_nees_per_dof']:.2f}, within 2 sigma {100 * c['fraction_within_2sigma']:.0f} %")
PY
done
