#!/usr/bin/env bash
# Recovery after SIGKILL: `seamap run` on the tiny survey, SIGKILLed at random
# moments: the `seamap run` process, its Snakemake, or a running job (a
# `seamap <stage>` process), TRIALS times each. After each kill the same
# command must complete, with no manual clean-up, and give products
# byte-identical (cmp of every file under products/) to an uninterrupted run.
# A moment at which the run had already ended is drawn again, earlier.
# Prints one line per trial and a summary. Not part of ctest.
# Note: the runs are started in the background of this script, where a
# shell starts them ignoring SIGINT (POSIX, for asynchronous lists).
# Usage: scripts/bench-recovery.sh [WORK_DIR] [TRIALS=10] [SEED=1]; env TARGETS (default "run snakemake job").
. "$(dirname "$0")/bench-common.sh" bench-recovery "${1:-}"
trials="${2:-10}" seed="${3:-1}"
RANDOM="$seed"
survey="$work/tiny"
[ -f "$survey/gt/simulation.yaml" ] || "$seamap" -q simulate --preset tiny --out "$survey"
run() { "$seamap" -q run "$survey" --out "$1" --cores 2; }
start=$(date +%s.%N)
rm -rf "$work/clean"
run "$work/clean" > "$work/clean.log" 2>&1
length=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN {printf "%d", b - a}')
echo "seamap recovery benchmark ($(nproc) cores, $(date -u +%Y-%m-%d)): tiny survey, an uninterrupted run takes" \
     "$length s; $trials kills of each target at random moments"

# The pid of the target in the process tree of `seamap run` (pid $1), or "".
target_pid() {
  local run="$1" what="$2" snakemake
  snakemake=$(pgrep -P "$run" -f snakemake | head -1)
  case "$what" in
    run) echo "$run" ;;
    snakemake) echo "$snakemake" ;;
    job) [ -n "$snakemake" ] && pgrep -f "^$seamap (ingest|odometry|loops|optimize|dense|dem|ortho|mesh|report) " | head -1 ;;
  esac
}

ok=0 bad=0 kills=0
for what in ${TARGETS:-run snakemake job}; do
  for trial in $(seq "$trials"); do
    out="$work/killed"
    span="$length"
    for draw in 1 2 3 4 5; do
      rm -rf "$out"
      # A moment in the span (tenths of a second).
      moment=$(awk -v r="$RANDOM" -v l="$span" 'BEGIN {printf "%.1f", (r % int(l * 10 + 1)) / 10}')
      "$seamap" -q run "$survey" --out "$out" --cores 2 > "$work/killed.log" 2>&1 &
      pid=$!  # seamap run itself (not a subshell)
      sleep "$moment"
      victim=""
      for _ in $(seq 50); do  # a job may be between stages: wait for one (up to 5 s)
        victim=$(target_pid "$pid" "$what")
        [ -n "$victim" ] && break
        kill -0 "$pid" 2>/dev/null || break
        sleep 0.1
      done
      if [ -n "$victim" ]; then kill -9 "$victim" 2>/dev/null || true; fi
      wait "$pid" 2>/dev/null || true
      [ -n "$victim" ] && break
      span="$moment"  # the run had ended by then: draw an earlier moment
    done
    [ -z "$victim" ] || kills=$((kills + 1))
    # The same command again, nothing cleaned by hand.
    if ! run "$out" > "$work/rerun.log" 2>&1; then
      echo "  $what #$trial at ${moment} s: the rerun FAILED: $(tail -1 "$work/rerun.log")"
      bad=$((bad + 1)); continue
    fi
    differ=0
    while IFS= read -r f; do
      cmp -s "$work/clean/products/$f" "$out/products/$f" || { differ=$((differ + 1)); echo "    differs: $f"; }
    done < <(cd "$work/clean/products" && find . -type f | sort)
    if [ "$differ" -eq 0 ]; then
      ok=$((ok + 1)); echo "  $what #$trial at ${moment} s (killed ${victim:-nothing: the run had ended}): rerun identical"
    else
      bad=$((bad + 1)); echo "  $what #$trial at ${moment} s: $differ products differ"
    fi
  done
done
echo "  $ok of $((ok + bad)) trials ($kills of them killed their target): the rerun completed with byte-identical products"
[ "$bad" -eq 0 ]
