# SLURM cluster profile: snakemake --profile profiles/slurm
# Needs the executor plugin: pip install snakemake-executor-plugin-slurm
# Resources are per job; adjust slurm_partition / slurm_account to your site.
executor: slurm
jobs: 20
cores: 256           # upper bound on the threads a job may ask for (the cluster enforces cpus_per_task)
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
latency-wait: 60
default-resources:
  mem_mb: 4000
  runtime: 60          # minutes
  cpus_per_task: 1
  # slurm_partition: "compute"
  # slurm_account: "myproject"
set-threads:
  - simulate=8
set-resources:
  simulate:
    runtime: 2880      # minutes (48 h): a 0.02 m 3D run is long; it resumes from its checkpoint
    mem_mb: 16000
    cpus_per_task: 8
