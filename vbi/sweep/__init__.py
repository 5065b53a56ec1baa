"""Sweeps: a Hydra grid -> Dask tasks -> a chunked, resumable Zarr store.

- :mod:`vbi.sweep.compose` - the Hydra config (pkg://vbi.conf plus a user's directories)
- :mod:`vbi.sweep.axes` - axis values (lists, range strings)
- :mod:`vbi.sweep.grid` - the grid, its chunks, scenarios built per chunk
- :mod:`vbi.sweep.plan` - validation of every scenario before any work
- :mod:`vbi.sweep.store` - the Zarr store (template, resume check, region writes)
- :mod:`vbi.sweep.runner` - the cluster start, one Dask task per chunk, progress, summary
- :mod:`vbi.sweep.estimate` - the dry run's estimates of run time and store size
- :mod:`vbi.sweep.cluster` - local / address / slurm / pbs clusters

The command line is ``vbi-sweep`` (:mod:`vbi.cli.sweep`); see docs/sweep.md.
"""

from vbi.sweep.grid import Axis, Grid
from vbi.sweep.plan import Plan, build_plan, resolved_config
from vbi.sweep.runner import Summary, execute, open_or_create, prepare_store, run

__all__ = ["Axis", "Grid", "Plan", "Summary", "build_plan", "execute", "open_or_create",
           "prepare_store", "resolved_config", "run"]
