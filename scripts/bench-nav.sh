#!/usr/bin/env bash
# Benchmarks of the navigation front end: parser throughput (records/s on one
# core) on large logs made by repeating the real PD0 and NMEA samples, plus
# the accuracy of the fused navigation on the simulator's small survey
# (smoothed vs dead-reckoning-only). Prints figures; not part of ctest.
# Usage: scripts/bench-nav.sh [WORK_DIR] (default: build/bench-nav)
. "$(dirname "$0")/bench-common.sh" bench-nav "${1:-}"
data="$data/nav_logs"

echo "seamap navigation benchmarks ($(nproc) cores, $(date -u +%Y-%m-%d))"
echo
# Large inputs: the real logs repeated (concatenated PD0 ensembles and NMEA
# lines are valid streams).
repeat() {  # repeat OUT N FILE...
  local out=$1 n=$2
  shift 2
  : >"$out.part"
  for _ in $(seq "$n"); do cat "$@" >>"$out.part"; done
  mv "$out.part" "$out"
}
[ -f "$work/big.pd0" ] || repeat "$work/big.pd0" 2000 "$data/rdi_pd0/LA100204.PD0" "$data/rdi_pd0/LA101636_20.PD0"
[ -f "$work/big.nmea" ] || repeat "$work/big.nmea" 3000 "$data"/nmea_0183/*.log
echo "parser throughput (one core; best of 3; --summary decodes every record and writes nothing)"
for f in pd0 nmea; do
  best=""
  for _ in 1 2 3; do
    line=$(taskset -c 0 "$seamap" -q nav-decode "$work/big.$f" --format "$f" --summary)
    rate=$(echo "$line" | sed -E 's/.* ([0-9]+) records\/s.*/\1/')
    if [ -z "$best" ] || [ "$rate" -gt "$best" ]; then best=$rate; bestline=$line; fi
  done
  echo "  $f: $bestline"
done
echo "CSV output (nav-decode --output, one core)"
for f in pd0 nmea; do
  t0=$(date +%s.%N)
  taskset -c 0 "$seamap" -q nav-decode "$work/big.$f" --format "$f" --output "$work/big.$f.csv"
  t1=$(date +%s.%N)
  rows=$(($(wc -l <"$work/big.$f.csv") - 1))
  awk -v a="$t0" -v b="$t1" -v n="$rows" -v f="$f" 'BEGIN {printf "  %s: %d rows in %.2f s, %.0f rows/s\n", f, n, b - a, n / (b - a)}'
done

# Fused navigation vs dead reckoning on the small survey, over several seeds:
# the raw logs (PD0 DVL, NMEA attitude, depth CSV, USBL CSV with outliers)
# through seamap ingest, with and without the fixes, scored by seamap evaluate.
seeds="${SEAMAP_BENCH_SEEDS:-$(seq -s " " 1 16)}"
for usbl in "1.5 15" "0.5 5"; do
  set -- $usbl
  echo
  echo "small survey, USBL sigma $1 m every ~$2 s, 1 in 12 fixes an 8-20 m outlier (simulate --usbl-sigma-h-m $1 --usbl-period-s $2)"
  printf "  %-5s %10s %10s %7s %9s %9s %8s %8s %8s\n" seed "DR ATE m" "fused ATE" ratio "NEES DR" "NEES fus" outliers rejected "good rej"
  /usr/bin/python3 - "$seamap" "$work" "$1" "$2" $seeds <<'PY'
import json, subprocess, sys
seamap, work, sigma, period, seeds = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5:]
def run(*args):
    return subprocess.run(args, check=True, capture_output=True, text=True).stdout
def score(mission, out, *flags):
    run(seamap, "-q", "ingest", mission, "--out", out, "--no-check-images", *flags)
    t = json.loads(run(seamap, "evaluate", "--gt", mission + "/gt", "--products", out + "/products"))["trajectory"]
    return t["ate"]["horizontal_rms_m"], t["horizontal_consistency"]["mean_nees_per_dof"]
tot = dict(dr=0, fu=0, nd=0, nf=0, out=0, rej=0, good=0, fixes=0, ratio=[])
for seed in seeds:
    m = f"{work}/small_u{sigma}_{period}_s{seed}"
    run(seamap, "-q", "simulate", "--preset", "small", "--seed", seed, "--out", m, "--no-images",
        "--usbl-sigma-h-m", sigma, "--usbl-period-s", period)
    dr, nd = score(m, m + "_out_dr", "--no-fixes")
    fu, nf = score(m, m + "_out")
    diag = json.load(open(m + "_out/work/ingest/nav_diagnostics.json"))
    fixes = [l.split(",") for l in open(m + "_out/work/ingest/fixes.csv") if l[0].isdigit()]
    info = open(m + "/gt/simulation.yaml").read()
    outliers = json.loads(info.split("usbl_outlier_times_s:")[1].split("\n")[0].strip())
    rejected = {round(float(f[0]), 3) for f in fixes if f[-1].strip() == "0"}
    out_set = {round(t, 3) for t in outliers}
    missed = len(out_set - rejected)
    good_rej = len(rejected - out_set)
    print(f"  {seed:<5} {dr:10.3f} {fu:10.3f} {dr / fu:7.1f} {nd:9.2f} {nf:9.2f} {len(out_set):8d} {len(out_set) - missed:8d} {good_rej:8d}")
    tot["dr"] += dr; tot["fu"] += fu; tot["nd"] += nd; tot["nf"] += nf; tot["ratio"].append(dr / fu)
    tot["out"] += len(out_set); tot["rej"] += len(out_set) - missed; tot["good"] += good_rej; tot["fixes"] += len(fixes) - len(out_set)
n = len(seeds)
r = sorted(tot["ratio"])
print(f"  mean  {tot['dr'] / n:10.3f} {tot['fu'] / n:10.3f} {tot['dr'] / tot['fu']:7.1f} {tot['nd'] / n:9.2f} {tot['nf'] / n:9.2f} {tot['out']:8d} {tot['rej']:8d} {tot['good']:8d}")
print(f"  ratio of mean ATEs {tot['dr'] / tot['fu']:.1f}x, per-seed ratio min {r[0]:.1f}x median {r[len(r) // 2]:.1f}x;"
      f" outliers rejected {tot['rej']}/{tot['out']}; good fixes rejected {tot['good']}/{tot['fixes']}"
      f" ({100.0 * tot['good'] / max(tot['fixes'], 1):.2f} %, expected 0.27 %)")
PY
done
