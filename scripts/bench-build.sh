#!/usr/bin/env bash
# Build and test time of two revisions, in alternating rounds on this machine:
# per round and revision a clean configure + build (-j JOBS) and a ctest run
# (-j JOBS), wall and CPU (user + sys) seconds. CPU seconds vary less than wall
# on a shared machine; the rounds alternate so that drift hits both alike.
# Usage: scripts/bench-build.sh REV_A REV_B [ROUNDS=2] [WORK=build/bench-build]
# (revisions of this checkout: commits, or WORKTREE for the working tree as
# it is). Prints one line per run and a median per revision. TESTS=0: the
# builds only (no ctest runs).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
a="${1:?REV_A}" b="${2:?REV_B}" rounds="${3:-2}"
work="$(realpath -m "${4:-$root/build/bench-build}")"
jobs="${JOBS:-2}"
export SEAMAP_DATA="${SEAMAP_DATA:-$root/../shared/data}"
"$root/scripts/install-deps.sh"
mkdir -p "$work"

# The sources of REV in DIR (a fresh export: no build tree).
export_rev() {
  local rev="$1" dir="$2"
  rm -rf "$dir" && mkdir -p "$dir"
  if [ "$rev" = WORKTREE ]; then
    (cd "$root" && git ls-files -co --exclude-standard -z |
      while IFS= read -r -d '' f; do [ -e "$f" ] && printf '%s\0' "$f"; done | xargs -0 cp --parents -t "$dir")
  else
    git -C "$root" archive "$rev" | tar -x -C "$dir"
  fi
}

# Runs "$@" and prints "WALL CPU" seconds.
timed() {
  local log
  log="$(mktemp)"
  /usr/bin/time -f "%e %U %S" -o "$log" "$@" >/dev/null 2>&1 || { echo "failed: $*" >&2; cat "$log" >&2; exit 1; }
  awk '{printf "%.0f %.0f\n", $1, $2 + $3}' "$log"
  rm -f "$log"
}

for rev in "$a" "$b"; do export_rev "$rev" "$work/src-$(echo "$rev" | tr '/' '_')"; done
results="$work/results.txt"
: >"$results"
for round in $(seq 1 "$rounds"); do
  for rev in "$a" "$b"; do
    src="$work/src-$(echo "$rev" | tr '/' '_')"
    build="$src/build"
    rm -rf "$build"
    read -r bw bc < <(timed bash -c "cmake -S '$src' -B '$build' -G Ninja -DCMAKE_BUILD_TYPE=Release && cmake --build '$build' -j $jobs")
    tw=0 tc=0 passed="not run"
    if [ "${TESTS:-1}" != 0 ]; then
      # A failing test is reported, not fatal: its time still counts.
      read -r tw tc < <(timed bash -c "ctest --test-dir '$build' -j $jobs > '$work/ctest.log' 2>&1; true")
      passed="$(grep -o '[0-9]*% tests passed.*' "$work/ctest.log" || echo 'no summary')"
    fi
    echo "round $round $rev: build ${bw} s wall, ${bc} s CPU; ctest ${tw} s wall, ${tc} s CPU ($passed)" | tee -a "$results"
  done
done
# The median of the numbers in field F of REV's lines.
median() {
  grep " $1: " "$results" | awk -v f="$2" '{print $f}' | sort -n | awk '{x[NR] = $1} END {print NR % 2 ? x[(NR + 1) / 2] : (x[NR / 2] + x[NR / 2 + 1]) / 2}'
}
for rev in "$a" "$b"; do
  echo "$rev median of $rounds: build $(median "$rev" 5) s wall, $(median "$rev" 8) s CPU;" \
    "ctest $(median "$rev" 12) s wall, $(median "$rev" 15) s CPU"
done
