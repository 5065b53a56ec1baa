"""Dask worker preload: import the sweep's task code and load the compiled kernel at worker
start, so that the first chunk does not pay about a second for it.

``cluster=local`` passes it to its workers; for workers you start yourself::

    dask worker tcp://scheduler:8786 --nthreads 1 --preload vbi.sweep.preload
"""

from __future__ import annotations

from typing import Any


def warm_up() -> None:
    """Import the task's modules and run one tiny scenario (loads numba's cache)."""
    import vbi.sweep.runner  # noqa: F401  (zarr and the store code)
    from vbi.config import scenario_from_config
    from vbi.engine import run_batch

    run_batch([scenario_from_config({"vehicle": {"speed": 200.0},
                                     "solver": {"free_vibration": 0.0}})])


def dask_setup(worker: Any) -> None:
    """Called by distributed when the worker starts."""
    warm_up()
