#!/usr/bin/env bash
# Benchmarks of seamap's global optimisation. Pose graphs: the SE-Sync
# benchmark files in $SEAMAP_DATA/pose_graph/se_sync_g2o optimised by
# `seamap optimize-graph` from the files' own data (chordal initialisation),
# scored under SE-Sync's objective against its certified optimum f* (target:
# within 0.1 %, in no more time than SE-Sync's, measured on one thread here).
# Prints figures; not part of ctest.
# Usage: scripts/bench-slam.sh [WORK_DIR] (default: build/bench-slam)
. "$(dirname "$0")/bench-common.sh" bench-slam "${1:-}"
data="$data/pose_graph/se_sync_g2o"

echo "seamap pose-graph benchmarks ($(nproc) cores, $(date -u +%Y-%m-%d)); one thread"
echo "f*: SE-Sync's certified optimum (IJRR 2019, tables 1-2); SE-Sync's time measured here: solve / whole process"
printf "  %-15s %6s %6s %12s %12s %12s %9s %6s %8s %8s %8s  %s\n" dataset poses edges "start F" "chordal F" "final F" \
  "gap %" iters "init s" "refine s" "total s" "SE-Sync s"
# dataset, f*, SE-Sync solve / whole (s)
while read -r name fstar sesync; do
  json="$work/$name.json"
  "$seamap" -q optimize-graph "$data/$name.g2o" --output "$work/$name.out.g2o" --threads 1 ${SLAM_ARGS:-} >"$json"
  /usr/bin/python3 - "$json" "$name" "$fstar" "$sesync" <<'PY'
import json, sys
j = json.load(open(sys.argv[1])); fstar = float(sys.argv[3])
gap = 100 * (j["sesync_objective"] - fstar) / fstar
print(f"  {sys.argv[2]:<15} {j['poses']:6d} {j['edges']:6d} {j['given_objective']:12.6g} {j['initialized_objective']:12.6g} "
      f"{j['sesync_objective']:12.6g} {gap:9.3f} {j['iterations']:6d} {j['initialization_s']:8.2f} {j['refinement_s']:8.2f} "
      f"{j['total_s']:8.2f}  {sys.argv[4]}")
PY
done <<'TABLE'
CSAIL 31.70 0.04/0.08
intel 52.35 0.09/0.15
manhattan 6432 0.23/0.38
city10000 638.6 1.18/1.73
ais2klinik 188.5 5.10/5.58
sphere2500 1687 0.81/1.06
torus3D 24230 1.40/1.88
parking-garage 1.263 0.56/0.73
cubicle 717.1 1.97/2.50
TABLE

# Scale: a synthetic 3-D graph of 100 000 poses (target: optimised in under a minute).
echo
synthetic="$work/helix100000.g2o"
[ -f "$synthetic" ] || /usr/bin/python3 "$root/scripts/synthetic-pose-graph.py" 100000 "$synthetic" 1
"$seamap" -q optimize-graph "$synthetic" --output "$work/helix100000.out.g2o" --threads 1 >"$work/helix100000.json"
/usr/bin/python3 - "$work/helix100000.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
print(f"synthetic helix, {j['poses']} poses, {j['edges']} edges (scripts/synthetic-pose-graph.py), one thread: "
      f"F {j['given_objective']:.6g} (chained) -> {j['initialized_objective']:.6g} (chordal) -> {j['final_objective']:.6g} "
      f"in {j['iterations']} iterations; initialise {j['initialization_s']:.1f} s, refine {j['refinement_s']:.1f} s, "
      f"whole run {j['total_s']:.1f} s")
PY

# Marginal covariances of every pose (target: 10 000 poses in under a minute).
echo
echo "marginal covariances, city10000 (10 000 poses, full objective; CHOLMOD LDL' inverted on its pattern, $(nproc) threads)"
"$seamap" -q optimize-graph "$data/city10000.g2o" --output "$work/city10000.cov.g2o" --objective full --threads "$(nproc)" \
  --covariances "$work/city10000.cov.csv" >"$work/city10000.cov.json"
/usr/bin/python3 - "$work/city10000.cov.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
print(f"  {j['poses']} poses: optimise {j['initialization_s'] + j['refinement_s']:.2f} s, covariances {j['covariance_s']:.2f} s, "
      f"whole run {j['total_s']:.2f} s")
PY

# Bundle adjustment: BAL problem-49-7776 (Ladybug). Ceres' own bundle_adjuster
# example settings are Levenberg-Marquardt, SPARSE_SCHUR on SuiteSparse, no
# robust loss, one thread (run to convergence here); seamap's default picks
# DENSE_SCHUR for so few cameras.
bal="${SEAMAP_DATA:-$root/../shared/data}/bal/problem-49-7776-pre.txt"
echo
echo "bundle adjustment, BAL problem-49-7776-pre (49 cameras, 7776 points, 31843 observations), one thread"
printf "  %-32s %14s %14s %6s %8s %8s\n" settings "initial cost" "final cost" iters "solve s" "total s"
for config in "Ceres-example:sparse_schur" "seamap-default:auto" "iterative:iterative_schur"; do
  label="${config%%:*}"
  solver="${config##*:}"
  "$seamap" -q bundle-adjust-bal "$bal" --solver "$solver" --threads 1 >"$work/bal-$label.json"
  /usr/bin/python3 - "$work/bal-$label.json" "$label" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
print(f"  {sys.argv[2] + ' (' + j['solver'] + ')':<32} {j['initial_cost']:14.8g} {j['final_cost']:14.8g} {j['iterations']:6d} "
      f"{j['solve_s']:8.2f} {j['total_s']:8.2f}")
PY
done

# The mission pipeline on simulated surveys (ground truth exact): ingest,
# odometry, loops and optimize, each timed; the loop closures and the final
# trajectory scored by `seamap evaluate`. Targets (issue 6): no false loop,
# >= 90 % of the truly overlapping non-consecutive pairs accepted, <= 5 mm RMS
# after rigid alignment on small, 10x better than dead reckoning, pose NEES
# per dof within [0.5, 2]. SEAMAP_BENCH_SURVEYS="small medium" (default: small).
echo
echo "mission pipeline on simulated surveys (seed 1, 2 threads)"
printf "  %-7s %5s %9s %9s %9s %7s %6s %6s %6s %6s %7s %7s %7s %7s %7s %7s %7s\n" survey pairs "nav mm" "odo mm" \
  "final mm" ratio tested accept false recall "NEES/6" "ingest" "odo s" "loops s" "opt s" "total s" "peak MB"
for preset in ${SEAMAP_BENCH_SURVEYS:-small}; do
  mission="$work/sim-$preset"
  [ -f "$mission/mission.yaml" ] || "$seamap" -q simulate --preset "$preset" --seed 1 --out "$mission"
  out="$work/run-$preset"
  rm -rf "$out"
  declare -A secs=()
  peak=0
  for stage in ingest odometry loops optimize; do
    args=(--out "$out")
    [ "$stage" = ingest ] && args=("$mission" --out "$out")
    start=$(date +%s.%N)
    /usr/bin/time -f "%M" -o "$work/time.txt" "$seamap" -q "$stage" "${args[@]}"
    secs[$stage]=$(echo "$(date +%s.%N) - $start" | bc)
    kb=$(tail -1 "$work/time.txt")
    [ "$kb" -gt "$peak" ] && peak=$kb
  done
  for t in trajectory_navigation.csv trajectory_odometry.csv trajectory.csv; do
    "$seamap" -q evaluate --gt "$mission/gt" --products "$out/products" --trajectory "$t" --output "$out/eval-$t.json" >/dev/null
  done
  /usr/bin/python3 - "$out" "$preset" "${secs[ingest]}" "${secs[odometry]}" "${secs[loops]}" "${secs[optimize]}" "$peak" <<'PY'
import json, sys
out, preset = sys.argv[1], sys.argv[2]
t = [float(x) for x in sys.argv[3:7]]
ev = lambda n: json.load(open(f"{out}/eval-{n}.json"))
nav, odo, fin = ev("trajectory_navigation.csv"), ev("trajectory_odometry.csv"), ev("trajectory.csv")
a = lambda j: 1000 * j["trajectory"]["ate_aligned"]["rms_m"]
l = fin["loops"]
print(f"  {preset:<7} {fin['trajectory']['pairs']:5d} {a(nav):9.1f} {a(odo):9.1f} {a(fin):9.2f} {a(nav) / a(fin):6.0f}x "
      f"{l['hypotheses']:6d} {l['accepted']:6d} {l['false_accepted']:6d} {100 * l['recall']:5.1f}% "
      f"{fin['pose_consistency']['mean_nees_per_dof']:7.2f} {t[0]:7.1f} {t[1]:7.1f} {t[2]:7.1f} {t[3]:7.1f} {sum(t):7.1f} "
      f"{int(sys.argv[7]) / 1024:7.0f}")
print(f"          loops: {l['true_overlapping_pairs']} truly overlapping pairs, {l['true_overlapping_tested']} tested, "
      f"{l['inconsistent_accepted']} accepted beyond their covariance; accepted errors {1000 * l['translation_rms_m']:.1f} mm / "
      f"{l['rotation_rms_deg']:.3f} deg RMS (max {1000 * l['translation_max_m']:.1f} mm), NEES/dof {l['mean_nees_per_dof']:.2f}; "
      f"final raw ATE {fin['trajectory']['ate']['rms_m']:.3f} m (the fixes' georeference)")
PY
done
