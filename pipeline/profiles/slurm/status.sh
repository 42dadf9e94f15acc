#!/usr/bin/env bash
# Snakemake --cluster-status for Slurm: prints running, success or failed for a
# job id, from scontrol (sacct when accounting is configured and scontrol has
# already forgotten the job). Without it a job that Slurm kills (time limit,
# memory, pre-emption, scancel) would never be seen to end.
id="${1%%;*}"
state=$(scontrol show job "$id" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -1 | cut -d= -f2)
if [ -z "$state" ] && command -v sacct >/dev/null 2>&1; then
  state=$(sacct -j "$id" -X -n -o State 2>/dev/null | head -1 | tr -d ' +')
fi
case "$state" in
  COMPLETED) echo success ;;
  PENDING | RUNNING | CONFIGURING | COMPLETING | SUSPENDED | REQUEUED | REQUEUE_HOLD | RESIZING | SIGNALING | STAGE_OUT)
    echo running ;;
  "") echo success ;;  # forgotten by Slurm: Snakemake then checks the job's outputs
  *) echo failed ;;
esac
