# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm).
#   pip install -e '.[cluster]'
#   snakemake --profile profiles/slurm
# Set your account and partition below (or override on the command line with
# --default-resources slurm_account=... slurm_partition=...).
executor: slurm
jobs: 64
latency-wait: 60
retries: 1
rerun-incomplete: true
printshellcmds: true
default-resources:
  slurm_account: "my_account"
  slurm_partition: "compute"
  runtime: 30          # minutes per job
  mem_mb: 4000
  cpus_per_task: 1
set-resources:
  simulate:
    runtime: 240
    mem_mb: 8000
    cpus_per_task: 1   # the rule runs one numba thread (workflow/rules/simulate.smk)
