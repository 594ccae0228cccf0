# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm).
# Usage: snakemake --profile profiles/slurm
# Set your account/partition below or with --default-resources on the command line
# (which replaces this whole default-resources list: repeat its other entries).
# On a cluster without accounting storage (`sacct` says "Slurm accounting storage is
# disabled") add `slurm-status-command: squeue` (needs MinJobAge >= 120 s): with sacct the
# plugin (2.8.0) waits for ever. Tested on a one-node cluster: scripts/slurm_local.sh,
# tests/test_infra.py, docs/infrastructure.md.
executor: slurm
jobs: 100
latency-wait: 60
retries: 1
# After a killed run: `snakemake --unlock`, then the same command (README "After an
# interruption"); this setting remakes the jobs that were running when it was killed.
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
