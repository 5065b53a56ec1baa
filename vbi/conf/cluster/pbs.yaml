# PBS via dask-jobqueue: `jobs` batch jobs, each running `processes` workers of one
# thread on `cores` cores (see cluster/slurm.yaml).
kind: pbs
jobs: 2
cores: 8
processes: 8
memory: 16GB
walltime: "01:00:00"
queue: null                 # -q
account: null               # -A
resource_spec: null         # -l, e.g. select=1:ncpus=8:mem=16GB
interface: null
local_directory: null
log_directory: null
job_extra_directives: []
job_script_prologue: []
worker_extra_args: []       # extra `dask worker` arguments (--preload vbi.sweep.preload is added)
job_directives_skip: []     # directives to drop from the job header, e.g. ['--mem']
lifetime: null              # e.g. 55m: workers retire before the walltime (a bit less than it)
lifetime_stagger: null      # e.g. 4m: so that they do not all retire at once
adapt: null                 # e.g. {minimum_jobs: 0, maximum_jobs: 16}: adaptive scaling
# any other dask-jobqueue keyword: +cluster.KEY=VALUE (checked against dask-jobqueue)
wait_timeout: 600
dashboard_address: null
