# SLURM clusters (snakemake-executor-plugin-slurm: `.venv/bin/pip install -r environment-slurm.txt`):
#   snakemake --profile profiles/slurm tables
# Set your account and partition below (or via SBATCH defaults); each rule's resources
# are sized from measurements of the default study (results/benchmarks/).
executor: slurm
jobs: 100
scheduler: greedy
rerun-incomplete: true
latency-wait: 60
max-jobs-per-second: 10
default-resources:
  slurm_account: ""
  slurm_partition: ""
  runtime: 10
  mem_mb: 1000
  cpus_per_task: 1
set-resources:
  roads:
    mem_mb: 500
    runtime: 5
  responses:
    mem_mb: 1000
    runtime: 10
  noisy:
    mem_mb: 1000
    runtime: 5
  estimates:
    mem_mb: 1500
    runtime: 20
  errors:
    mem_mb: 1000
    runtime: 10
  errors_table:
    mem_mb: 4000
    runtime: 20
  tables:
    mem_mb: 4000
    runtime: 20
  figures:
    mem_mb: 4000
    runtime: 20
