# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm).
# Usage: snakemake --profile profiles/slurm
# Set your account/partition below or with --default-resources on the command line.
executor: slurm
jobs: 100
latency-wait: 60
retries: 1
rerun-incomplete: true
printshellcmds: true
default-resources:
  slurm_account: "your_account"
  slurm_partition: "standard"
  mem_mb: 2000
  runtime: 30
  cpus_per_task: 1
# Per-rule resources come from each rule's threads:/resources: (mem_mb, runtime in
# minutes); override single rules here, e.g. to give training more time:
set-resources:
  train_ma_dqn:
    runtime: 60
  solve_opt:
    runtime: 30
