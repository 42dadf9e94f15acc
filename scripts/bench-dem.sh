#!/usr/bin/env bash
# Dense stereo, DEM and orthomosaic on the simulated small survey (seed 1), full pipeline:
# the DEM against the true seafloor (vertical error RMS, median, 95th
# percentile; raw and after the best horizontal shift), its sigma against the
# measured error, completeness over the surveyed footprint; dense pairs/s and
# gridding points/s on this machine; the orthomosaic's coverage and the
# disagreement of its two best views; each stage's peak memory.
# Targets (issue 7): RMS <= 1 cm aligned, completeness >= 95 %, RMS/sigma in
# [0.5, 2]; dense >= 4 pairs/s (640x480, 64 disparities), gridding >= 5 M points/s.
# Prints figures; not part of ctest.
# Usage: scripts/bench-dem.sh [WORK_DIR] (default: build/bench-dem; the survey and
# the optimised poses are kept there and reused)
. "$(dirname "$0")/bench-common.sh" bench-dem "${1:-}"
preset="${SEAMAP_BENCH_PRESET:-small}"
mission="$work/$preset" out="$work/$preset-out"
if [ ! -f "$mission/gt/dem.tif" ]; then
  "$seamap" -q simulate --preset "$preset" --seed 1 --out "$mission"
fi
if [ ! -f "$out/work/optimize/poses.csv" ]; then
  for stage in ingest odometry loops optimize; do
    if [ $stage = ingest ]; then "$seamap" -q ingest "$mission" --out "$out"; else "$seamap" -q $stage --out "$out"; fi
  done
fi
/usr/bin/time -v "$seamap" dense --out "$out" ${DENSE_ARGS:-} >"$work/dense.log" 2>&1
/usr/bin/time -v "$seamap" dem --out "$out" ${DEM_ARGS:-} >"$work/dem.log" 2>&1
# The DEM again as the workflow's jobs (seamap run): the bins, then the
# tiles, each a process, $(nproc) at a time; the products must be the same bytes.
mkdir -p "$work/dem-alone" && cp "$out/products/"{dem.tif,traversability.tif} "$work/dem-alone/"
jobs_start=$(date +%s%N)
ls "$out/work/dense/" | sed -n 's/^cloud_\([0-9]*\)\.ply$/chunk_\1/p' |
  xargs -P "$(nproc)" -I{} "$seamap" -q dem --out "$out" ${DEM_ARGS:-} --bin {}
"$seamap" -q dem --out "$out" ${DEM_ARGS:-} --plan
/usr/bin/python3 -c "import json,sys; print('\n'.join(json.load(open(sys.argv[1]))['tile_ids']))" "$out/work/dem/plan.json" |
  xargs -P "$(nproc)" -I{} "$seamap" -q dem --out "$out" ${DEM_ARGS:-} --tile {}
"$seamap" -q dem --out "$out" ${DEM_ARGS:-} --merge
jobs_ms=$(( ($(date +%s%N) - jobs_start) / 1000000 ))
same=identical
for f in dem.tif traversability.tif; do cmp -s "$out/products/$f" "$work/dem-alone/$f" || same=DIFFERENT; done
/usr/bin/time -v "$seamap" ortho --out "$out" ${ORTHO_ARGS:-} >"$work/ortho.log" 2>&1
"$seamap" -q evaluate --gt "$mission/gt" --products "$out/products" >"$work/evaluate.json"
echo "seamap dense + dem, simulated $preset survey (seed 1), $(nproc) cores, $(date -u +%Y-%m-%d)"
grep -o "dense: .*" "$work/dense.log" | sed "s/^/  /;s/\$/ (peak $(peak "$work/dense.log"))/"
grep -o "dem: [0-9].*" "$work/dem.log" | sed "s/^/  /;s/\$/ (peak $(peak "$work/dem.log"))/"
echo "  dem alone $(grep -o 'Elapsed.*: .*' "$work/dem.log" | awk '{print $NF}') (m:ss); as the workflow's jobs, $(nproc) at a time: $((jobs_ms / 1000)).$(( (jobs_ms % 1000) / 100 )) s, products $same"
grep -o "ortho: [0-9].*" "$work/ortho.log" | sed "s/^/  /;s/\$/ (peak $(peak "$work/ortho.log"))/"
/usr/bin/python3 - "$work/evaluate.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))["dem"]
for k in ("raw", "aligned"):
    a = d[k]
    print(f"  DEM {k:<8} RMS {1000 * a['rms_m']:6.2f} mm, median |e| {1000 * a['median_abs_m']:6.2f} mm, "
          f"p95 {1000 * a['p95_abs_m']:6.2f} mm, bias {1000 * a['bias_m']:+6.2f} mm, RMS(e/sigma) {a['rms_error_over_sigma']:.2f}")
s = d["horizontal_shift_m"]
print(f"  best horizontal shift ({s[0]:+.3f}, {s[1]:+.3f}) m; {d['cells']} cells of {d['cell_size_m']:.3f} m; "
      f"completeness {100 * d['completeness']['fraction']:.1f} % of {d['completeness']['footprint_cells']} footprint cells")
PY
