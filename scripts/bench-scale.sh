#!/usr/bin/env bash
# Dive scale: seamap's stages one after another on simulated surveys of
# growing size, each stage under /usr/bin/time -v. Prints one table: per
# size and stage the pairs, wall time, time per pair, peak memory, and for
# each size the accuracy (trajectory RMS after rigid alignment, DEM RMS after
# the best horizontal shift) against the ground truth. Targets (issue 23):
# time per pair of every stage on large <= 1.3x small's, the whole pipeline
# <= 1.1 s per pair, every stage's peak <= 4 GB.
# Not part of ctest; large takes hours on 2 cores.
# Usage: scripts/bench-scale.sh [WORK_DIR] [SIZES="small medium"]
#   a size is a preset (tiny, small, medium, large) or LINESxLENGTH (strips of
#   LENGTH m: 2 pairs per metre of track), e.g. "small 12x60 medium".
. "$(dirname "$0")/bench-common.sh" bench-scale "${1:-}"
sizes="${2:-small medium}"
stages="ingest odometry loops optimize dense dem ortho mesh report"

echo "seamap dive-scale benchmark ($(nproc) cores, $(date -u +%Y-%m-%d), $(git -C "$root" rev-parse --short HEAD))"
printf "  %-10s %-9s %6s %9s %10s %9s\n" size stage pairs "wall s" "ms/pair" "peak MB"
for size in $sizes; do
  survey="$work/survey-$size"
  if [ ! -f "$survey/gt/simulation.yaml" ]; then
    case "$size" in
      *x*) args=(--preset medium --lines "${size%x*}" --line-length-m "${size#*x}") ;;
      *) args=(--preset "$size") ;;
    esac
    /usr/bin/time -v "$seamap" -q simulate "${args[@]}" --out "$survey" 2> "$work/simulate-$size.time" > /dev/null
  fi
  pairs=$(grep -c ',' "$survey/images/index.csv" || true)
  pairs=$((pairs - 1))
  out="$work/out-$size"
  rm -rf "$out"
  total=0
  for stage in $stages; do
    log="$work/$size-$stage"
    if [ "$stage" = ingest ]; then
      cmd=("$seamap" -q ingest "$survey" --out "$out")
    else
      cmd=("$seamap" -q "$stage" --out "$out")
    fi
    if ! /usr/bin/time -v "${cmd[@]}" > "$log.log" 2> "$log.time"; then
      echo "  $size: $stage FAILED: $(grep -v '^\s' "$log.time" | tail -1)"
      continue 2
    fi
    wall=$(/usr/bin/python3 - "$log.time" <<'PY'
import re, sys
t = open(sys.argv[1]).read()
m = re.search(r"Elapsed \(wall clock\) time.*: (?:(\d+):)?(\d+):([\d.]+)", t)
print(int(m.group(1) or 0) * 3600 + int(m.group(2)) * 60 + float(m.group(3)))
PY
)
    total=$(/usr/bin/python3 -c "print($total + $wall)")
    printf "  %-10s %-9s %6d %9.1f %10.1f %9s\n" "$size" "$stage" "$pairs" "$wall" \
      "$(/usr/bin/python3 -c "print(1000 * $wall / $pairs)")" "$(peak "$log.time" | cut -d' ' -f1)"
  done
  printf "  %-10s %-9s %6d %9.1f %10.1f\n" "$size" all "$pairs" "$total" "$(/usr/bin/python3 -c "print(1000 * $total / $pairs)")"
  "$seamap" -q evaluate --gt "$survey/gt" --products "$out/products" --output "$work/eval-$size.json" > /dev/null 2>&1 || true
  /usr/bin/python3 - "$work/eval-$size.json" "$size" <<'PY'
import json, sys
try:
    e = json.load(open(sys.argv[1]))
    t, d = e["trajectory"], e["dem"]
    print("  %-10s accuracy: trajectory RMS after alignment %.2f mm (ATE %.3f m), DEM RMS after the shift %.2f mm, "
          "after shift and yaw %.2f mm" % (sys.argv[2], 1000 * t["ate_aligned"]["rms_m"], t["ate"]["rms_m"],
                                          1000 * d["aligned"]["rms_m"], 1000 * d["rigid_horizontal"]["errors"]["rms_m"]))
except Exception as x:  # no products: the failure is printed above
    print("  %-10s accuracy: not evaluated (%s)" % (sys.argv[2], x))
PY
done
