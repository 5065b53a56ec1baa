# A LocalCluster on this machine: worker processes of one thread each.
kind: local
n_workers: 2
threads_per_worker: 1
memory_limit: auto          # per worker, e.g. 4GB; auto = the machine's share
dashboard_address: null     # null = no dashboard; ':0' = any free port
