"""Dask worker preload: import the sweep's task code and load the compiled kernel at worker
start, so that the first chunk does not pay about a second for it.

``cluster=local`` passes it to its workers; for workers you start yourself::

    dask worker tcp://scheduler:8786 --nthreads 1 --preload vbi.sweep.preload
"""

from __future__ import annotations

import logging
from typing import Any

HEARTBEAT_FAILED = "Failed to communicate with scheduler during heartbeat"


class _HeartbeatAsWarning(logging.Filter):
    """A failed heartbeat is transient (distributed retries it, and a worker that stays
    unreachable is removed and its tasks resubmitted), but distributed logs it as an
    error with a traceback. It happens when the scheduler closes at the end of a run,
    just before this worker is told to: a traceback after a successful sweep. Logged as a
    warning instead, it falls under the cluster's silenced level like every other
    distributed warning."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno >= logging.ERROR and str(record.msg).startswith(HEARTBEAT_FAILED):
            record.levelno, record.levelname = logging.WARNING, "WARNING"
            record.exc_info = record.exc_text = None
        return True


def warm_up() -> None:
    """Import the task's modules and run one tiny scenario (loads numba's cache)."""
    import vbi.sweep.runner  # noqa: F401  (zarr and the store code)
    from vbi.config import scenario_from_config
    from vbi.engine import run_batch

    run_batch([scenario_from_config({"vehicle": {"speed": 200.0},
                                     "solver": {"free_vibration": 0.0}})])


def dask_setup(worker: Any) -> None:
    """Called by distributed when the worker starts."""
    logging.getLogger("distributed.worker").addFilter(_HeartbeatAsWarning())
    warm_up()
