"""Imported by tests/test_sweep_lock.py's forkserver before it forks its sweeps: loads
numba's cached kernel once (vbi.sweep.preload.warm_up, as a Dask worker does at start), so
that each forked sweep does not load it again (about a second, 40 times)."""

from vbi.sweep.preload import warm_up

warm_up()
