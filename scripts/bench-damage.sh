#!/usr/bin/env bash
# A damaged dive: the simulator's small survey with a fraction of its frames
# damaged at random (cut short, black, no partner) and of its navigation
# records (NaN, empty, out of range, corrupted ensembles, a fix jump), by
# scripts/damage-survey.py. `seamap run` on it and on the clean survey; prints
# whether the run completed, whether every damaged item is listed in the
# report, and the trajectory and DEM errors against the truth, damaged over
# clean (targets: completes, all listed, trajectory RMS <= 1.2x, DEM RMS <= 1.1x;
# the DEM raw, after the best shift, and after the best shift and yaw).
# Not part of ctest.
# Usage: scripts/bench-damage.sh [WORK_DIR] [SEED=1] [FRAMES=0.01] [RECORDS=0.005]
. "$(dirname "$0")/bench-common.sh" bench-damage "${1:-}"
seed="${2:-1}" frames="${3:-0.01}" records="${4:-0.005}"
survey="$work/small"
[ -f "$survey/gt/simulation.yaml" ] || "$seamap" -q simulate --preset small --out "$survey"
python3 "$root/scripts/damage-survey.py" "$survey" "$work/damaged" --seed "$seed" --frames "$frames" \
  --records "$records" > "$work/damage.txt"
echo "seamap damaged-dive benchmark ($(nproc) cores, $(date -u +%Y-%m-%d)): small survey, seed $seed," \
     "$(grep -c '^frame' "$work/damage.txt") frames and $(grep -c '^record' "$work/damage.txt") navigation records damaged"
status=0
for run in clean damaged; do
  mission="$survey"
  [ "$run" = damaged ] && mission="$work/damaged"
  rm -rf "$work/out_$run"
  if "$seamap" -q run "$mission" --out "$work/out_$run" > "$work/run_$run.log" 2>&1; then
    echo "  $run: seamap run completed"
  else
    echo "  $run: seamap run FAILED (exit $?): $(tail -1 "$work/run_$run.log")"
    status=1
  fi
  "$seamap" -q evaluate --gt "$mission/gt" --products "$work/out_$run/products" --output "$work/eval_$run.json" \
    > /dev/null 2>&1 || true
done
# Every damaged item must be named in the report (the frame's index line, the
# record's line or ensemble); the moved fix must be rejected.
report="$work/out_damaged/products/report.html"
missing=0 listed=0
while read -r kind where _; do
  [ "$kind" = record-fix ] && continue
  case "$kind" in
    record-dvl) key="${where%:}" ;;  # the ensemble: its file; the byte offsets are checked by the tests
    *) key="$where" ;;
  esac
  if grep -qF "$key" "$report" 2>/dev/null; then listed=$((listed + 1)); else missing=$((missing + 1)); echo "  not in the report: $kind $where"; fi
done < "$work/damage.txt"
rejected() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['fixes']['rejected'])" "$1"; }
echo "  damaged items named in the report: $listed, missing: $missing;" \
     "fixes rejected: clean $(rejected "$work/out_clean/work/ingest/nav_diagnostics.json")," \
     "damaged $(rejected "$work/out_damaged/work/ingest/nav_diagnostics.json")"
python3 - "$work/eval_clean.json" "$work/eval_damaged.json" <<'EOF'
import json, sys
c, d = (json.load(open(p)) for p in sys.argv[1:3])
def line(name, a, b, target):
    print("  %s: clean %.4f m, damaged %.4f m, ratio %.3f (target <= %.1f)" % (name, a, b, b / a, target))
line("trajectory RMS (ATE)", c["trajectory"]["ate"]["rms_m"], d["trajectory"]["ate"]["rms_m"], 1.2)
line("trajectory RMS (ATE after alignment)", c["trajectory"]["ate_aligned"]["rms_m"], d["trajectory"]["ate_aligned"]["rms_m"], 1.2)
line("DEM RMS (raw)", c["dem"]["raw"]["rms_m"], d["dem"]["raw"]["rms_m"], 1.1)
line("DEM RMS (after the best horizontal shift)", c["dem"]["aligned"]["rms_m"], d["dem"]["aligned"]["rms_m"], 1.1)
line("DEM RMS (after the best horizontal shift and yaw)", c["dem"]["rigid_horizontal"]["errors"]["rms_m"],
     d["dem"]["rigid_horizontal"]["errors"]["rms_m"], 1.1)
print("  DEM best yaw: clean %.3f deg, damaged %.3f deg" % (c["dem"]["rigid_horizontal"]["yaw_deg"],
      d["dem"]["rigid_horizontal"]["yaw_deg"]))
print("  pairs scored: clean %d, damaged %d (%d without an estimate)" % (
    c["trajectory"]["pairs"], d["trajectory"]["pairs"], d["trajectory"]["pairs_without_estimate"]))
EOF
exit "$status"
