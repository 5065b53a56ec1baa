# An existing Dask scheduler: cluster=address cluster.address=tcp://10.0.0.1:8786
kind: address
address: null               # required, e.g. tcp://127.0.0.1:8786
timeout: 30                 # [s] to connect
