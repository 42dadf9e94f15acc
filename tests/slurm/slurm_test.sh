#!/usr/bin/env bash
# A real single-node Slurm cluster on localhost (slurmctld + slurmd + munged, all
# state in a scratch folder): the tiny survey through `seamap run --profile
# slurm` must give the products of a local run. Daemons are stopped on exit.
# Usage: slurm_test.sh SEAMAP TINY_SURVEY WORK_DIR
set -euo pipefail
seamap="$1" tiny="$2" work="$3"
timeout_s=120

rm -rf "$work"
mkdir -p "$work"/{state,spool,log}
cleanup() {
  scancel --quiet --user=root 2>/dev/null || true
  for pid in "$work"/slurmd.pid "$work"/slurmctld.pid "$work"/munged.pid; do
    [ -f "$pid" ] || continue
    p=$(cat "$pid")
    kill "$p" 2>/dev/null || true
    for ((k = 0; k < 50; k++)); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
}
trap cleanup EXIT
fail() { echo "slurm test: FAILED: $*" >&2; for f in "$work"/log/*.log; do echo "--- $f"; tail -20 "$f"; done >&2; exit 1; }

command -v slurmctld >/dev/null && command -v munged >/dev/null || fail "slurm-wlm and munge are not installed"

# munge: a private key and socket (no /run/munge here).
mungekey --create --keyfile="$work/munge.key" >/dev/null 2>&1 || fail "mungekey"
munged --socket="$work/munge.sock" --key-file="$work/munge.key" --pid-file="$work/munged.pid" \
  --log-file="$work/log/munged.log" --seed-file="$work/munge.seed" || fail "munged did not start"

# Ports below the kernel's ephemeral range (32768+), so no client socket holds them.
port=$((12000 + RANDOM % 18000))
cpus=$(nproc)
mem_mb=$(( $(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo) * 8 / 10 ))
[ "$mem_mb" -gt 4000 ] && mem_mb=4000
cat > "$work/slurm.conf" <<CONF
ClusterName=seamaptest
SlurmctldHost=localhost
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge.sock
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=1000
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
slurmctld -f "$SLURM_CONF" || fail "slurmctld did not start"
slurmd -f "$SLURM_CONF" -N localhost || fail "slurmd did not start"

# Wait (bounded) for the node to be idle.
for ((i = 0; i < timeout_s; i++)); do
  state=$(sinfo -h -N -o %t 2>/dev/null | head -1 || true)
  [ "$state" = "idle" ] && break
  sleep 1
done
[ "$state" = "idle" ] || fail "the node is not idle after ${timeout_s} s (state '$state')"
echo "slurm test: node idle after ${i} s"

"$seamap" run "$tiny" --out "$work/local" --cores 2 || fail "local run"
start=$(date +%s)
timeout 600 "$seamap" run "$tiny" --out "$work/slurm" --profile slurm || fail "slurm run"
echo "slurm test: the Slurm run took $(( $(date +%s) - start )) s"
ls "$work"/slurm/logs/slurm/ingest-*.out >/dev/null 2>&1 || fail "no Slurm job log: the job did not go through sbatch"

for f in products/trajectory.csv products/trajectory.geojson products/loops.csv products/graph.g2o \
         products/report.html products/manifest.json \
         work/ingest/pose_priors.csv work/ingest/images.csv work/ingest/fixes.csv work/ingest/rig.yaml \
         work/ingest/mission_info.yaml; do
  cmp -s "$work/local/$f" "$work/slurm/$f" || fail "$f differs between the local and the Slurm run"
done
echo "slurm test: products identical to the local run"

# A job the cluster cannot take (more memory than the node has) fails the run
# loudly: nonzero exit, the submission error shown, nothing silently skipped.
if "$seamap" run "$tiny" --out "$work/refused" --profile slurm --set resources.ingest.mem_mb=64000 \
     --set cluster.retries=0 > "$work/refused.log" 2>&1; then
  fail "a job that Slurm refuses did not fail the run"
fi
grep -q "Error submitting jobscript" "$work/refused.log" || { cat "$work/refused.log"; fail "the submission error is not shown"; }
grep -q "the workflow failed" "$work/refused.log" || { cat "$work/refused.log"; fail "the run did not report its failure"; }
echo "slurm test: a refused job fails the run loudly"

# A job that Slurm kills (here: cancelled while it waits on a drained node) is
# seen to fail through the status script, and the run stops naming it.
scontrol update nodename=localhost state=drain reason=seamap-test
"$seamap" run "$tiny" --out "$work/killed" --profile slurm --set cluster.retries=0 > "$work/killed.log" 2>&1 &
run_pid=$!
for ((i = 0; i < 60; i++)); do
  job=$(squeue -h -o %i 2>/dev/null | head -1)
  [ -n "$job" ] && break
  sleep 1
done
[ -n "$job" ] || fail "no job was submitted for the kill test"
scancel "$job"
for ((i = 0; i < 120; i++)); do kill -0 "$run_pid" 2>/dev/null || break; sleep 1; done
if kill -0 "$run_pid" 2>/dev/null; then
  kill "$run_pid"
  fail "the run did not notice its cancelled job within 120 s"
fi
if wait "$run_pid"; then fail "a run whose job was cancelled succeeded"; fi
scontrol update nodename=localhost state=resume
grep -q "job 'ingest' failed" "$work/killed.log" || { cat "$work/killed.log"; fail "the failed job is not named"; }
grep -q "its Slurm log" "$work/killed.log" || { cat "$work/killed.log"; fail "the Slurm log is not named"; }
echo "slurm test: a cancelled job fails the run within $i s, naming the job and its logs"
echo "1 passed, 0 failed"
