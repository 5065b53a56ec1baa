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
wait_timeout: 600
dashboard_address: null
