# Snakemake profile for a Slurm cluster: `seamap run --profile slurm`.
# Each job is submitted with sbatch with the resources of its rule (from the run
# config's `resources` section); `seamap run` adds --jobs and --retries from
# `cluster`, and --cluster-status with status.sh beside this file (so that a job
# Slurm kills is seen to fail). A job that fails after its retries stops the
# run with its log paths.
cluster: >-
  sbatch --parsable --job-name=seamap-{rule} --cpus-per-task={threads}
  --mem={resources.mem_mb} --time={resources.runtime}
  --output=logs/slurm/{rule}-%j.out
cluster-cancel: scancel
rerun-triggers: [mtime, params, input, software-env, code]
rerun-incomplete: true
keep-going: false
