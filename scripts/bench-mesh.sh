#!/usr/bin/env bash
# The terrain mesh on the simulated small survey (seed 1): seamap mesh after
# the dense, dem and ortho stages of scripts/bench-dem.sh (run first if its
# products are missing), timed with its peak memory, scored by seamap
# evaluate: the distance to the true surface at vertices and face centroids
# (raw and after the DEM's horizontal shift), the faces against the
# full-resolution grid mesh's, the texture's completeness and seam levelling.
# Targets (issue 8): RMS <= 1 cm, at least 10x fewer faces than the grid mesh,
# >= 98 % of faces textured. Prints figures; not part of ctest.
# Usage: scripts/bench-mesh.sh [WORK_DIR] (default: build/bench-dem)
. "$(dirname "$0")/bench-common.sh" bench-dem "${1:-}"
preset="${SEAMAP_BENCH_PRESET:-small}"
mission="$work/$preset" out="$work/$preset-out"
if [ ! -f "$out/products/ortho.tif" ]; then "$root/scripts/bench-dem.sh" "$work"; fi
/usr/bin/time -v "$seamap" mesh --out "$out" ${MESH_ARGS:-} >"$work/mesh.log" 2>&1
"$seamap" -q evaluate --gt "$mission/gt" --products "$out/products" >"$work/evaluate-mesh.json"
# The mesh again as the workflow's jobs (seamap run): the plan, the build
# tiles, each a process, $(nproc) at a time (SEAMAP_BENCH_TILE_JOBS), then
# the merge, timed each, and compared with the products above byte for byte.
rm -rf "$work/mesh-alone" && mkdir -p "$work/mesh-alone"
( cd "$out/products" && cp --parents mesh.ply mesh.obj mesh_preview.png $(find tiles -type f) "$work/mesh-alone/" )
ms() { echo $(( $(date +%s%N) / 1000000 )); }
t0=$(ms)
"$seamap" -q mesh --out "$out" ${MESH_ARGS:-} --plan
t1=$(ms)
/usr/bin/python3 -c "import json,sys; print('\n'.join(json.load(open(sys.argv[1]))['build_tiles']))" "$out/work/mesh/plan.json" |
  xargs -P "${SEAMAP_BENCH_TILE_JOBS:-$(nproc)}" -I{} "$seamap" -q mesh --out "$out" ${MESH_ARGS:-} --tile {}
t2=$(ms)
/usr/bin/time -v "$seamap" -q mesh --out "$out" ${MESH_ARGS:-} --merge >"$work/mesh-merge.log" 2>&1
t3=$(ms)
same=identical
( cd "$work/mesh-alone" && find . -type f ) | while read -r f; do
  cmp -s "$work/mesh-alone/$f" "$out/products/$f" || echo "$f"
done >"$work/mesh-differs.txt"
[ -s "$work/mesh-differs.txt" ] && same="DIFFERENT ($(wc -l <"$work/mesh-differs.txt") files, listed in $work/mesh-differs.txt)"
sec() { echo "$(( $1 / 1000 )).$(( ($1 % 1000) / 100 ))"; }
echo "seamap mesh, simulated $preset survey (seed 1), $(nproc) cores, $(date -u +%Y-%m-%d)"
grep -o "mesh: texture.*" "$work/mesh.log" | sed "s/^/  /"
grep -o "mesh: [0-9].*" "$work/mesh.log" | sed "s/^/  /;s/\$/ (peak $(peak "$work/mesh.log"))/"
echo "  as the workflow's jobs: plan $(sec $((t1 - t0))) s, $(wc -l <<<"$(ls "$out/work/mesh/tiles")") build tiles $(sec $((t2 - t1))) s (${SEAMAP_BENCH_TILE_JOBS:-$(nproc)} at a time), merge $(sec $((t3 - t2))) s (peak $(peak "$work/mesh-merge.log")); products $same"
/usr/bin/python3 - "$work/evaluate-mesh.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
d, m = j["dem"], j["mesh"]
for name, s in (("mesh raw    ", m["raw"]), ("mesh aligned", m["aligned"])):
    print(f"  {name} RMS {1000 * s['rms_m']:6.2f} mm, median |d| {1000 * s['median_abs_m']:6.2f} mm, "
          f"p95 {1000 * s['p95_abs_m']:6.2f} mm, bias {1000 * s['bias_m']:+6.2f} mm ({s['count']} samples)")
a = d["aligned"]
print(f"  DEM aligned  RMS {1000 * a['rms_m']:6.2f} mm (the full-resolution grid mesh's vertices)")
print(f"  {m['faces']} faces, {m['vertices']} vertices")
t = m["texture"]
print(f"  textured: {100 * t['textured_fraction']:.2f} % of faces ({t['textured_faces']}), "
      f"{100 * t['textured_area_fraction']:.2f} % of the surface")
PY
