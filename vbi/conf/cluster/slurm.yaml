# SLURM via dask-jobqueue: `jobs` batch jobs, each running `processes` workers of one
# thread on `cores` cores. The workers run the same Python (sys.executable), so the
# venv must be on a shared file system (or set job_script_prologue).
kind: slurm
jobs: 2                     # jobs to scale to (workers = jobs x processes)
cores: 8                    # cores per job
processes: 8                # worker processes per job
memory: 16GB                # per job
walltime: "01:00:00"        # quoted: YAML reads 01:00:00 as a number
queue: null                 # partition (-p)
account: null               # -A
interface: null             # network interface, e.g. ib0
local_directory: null       # worker scratch, e.g. $TMPDIR
log_directory: null         # where the job logs go
job_extra_directives: []    # e.g. ['--qos=normal']
job_script_prologue: []     # e.g. ['module load python', 'source .venv/bin/activate']
worker_extra_args: []       # extra `dask worker` arguments (--preload vbi.sweep.preload is added)
job_directives_skip: []     # directives to drop from the job header, e.g. ['--mem']
lifetime: null              # e.g. 55m: workers retire before the walltime (a bit less than it)
lifetime_stagger: null      # e.g. 4m: so that they do not all retire at once
adapt: null                 # e.g. {minimum_jobs: 0, maximum_jobs: 16}: adaptive scaling
# any other dask-jobqueue keyword: +cluster.KEY=VALUE (checked against dask-jobqueue)
wait_timeout: 600           # [s] to wait for the first worker
dashboard_address: null     # scheduler dashboard, e.g. ':8787' (its URL is printed); null = none
