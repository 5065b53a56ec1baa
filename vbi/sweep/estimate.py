"""What a planned sweep will cost, for ``vbi-sweep --dry-run``: run time and store size.

The run time comes from a **short timed sample**, not a cost model: :data:`SAMPLE`
scenarios drawn uniformly at random from the grid (a fixed seed) are integrated on the
driver, grouped by structure as the tasks group them; their mean CPU time per scenario
times the grid's size, divided by the workers, is the estimate. The kernel is loaded
(or compiled, if its cache is cold) by one scenario first, so that the sample times the
integration only. A random sample is unbiased for the mean whatever the axes; its
error is that of a mean of :data:`SAMPLE` values (a few tens of percent when the
scenarios' costs spread widely), plus the tasks' overheads (store writes, scheduling),
which it leaves out. The store size is exact for the uncompressed data: the bytes of
one scenario's variables (from the template of a one-point grid) times the grid's
size, plus the coordinates; Zstd usually shrinks the peaks several fold.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from vbi.sweep.axes import AxisValues
from vbi.sweep.grid import Grid

#: Scenarios integrated to time a grid.
SAMPLE = 32


@dataclass(frozen=True)
class Estimate:
    """The estimated cost of a sweep.

    Attributes
    ----------
    seconds_per_scenario : mean CPU time of one scenario in the sample [s]
    cpu_seconds : over the whole grid [s]
    workers : the workers the wall time assumes
    wall_seconds : ``cpu_seconds / workers`` [s]
    sampled : scenarios integrated for the estimate
    warmup_seconds : loading (or compiling) the kernel before the sample [s]
    store_bytes : uncompressed size of the store's variables and coordinates [bytes]
    """

    seconds_per_scenario: float
    cpu_seconds: float
    workers: int
    wall_seconds: float
    sampled: int
    warmup_seconds: float
    store_bytes: int

    def lines(self, prog: str = "vbi-sweep") -> list[str]:
        """The ``--dry-run`` lines.

        Parameters
        ----------
        prog : the prefix of each line
        """
        return [
            f"{prog}: estimated run time {_duration(self.wall_seconds)} on {self.workers} "
            f"worker{'s' if self.workers != 1 else ''} ({_duration(self.cpu_seconds)} of CPU; "
            f"{self.seconds_per_scenario * 1e3:.3g} ms a scenario, timed on {self.sampled} "
            "random scenarios; store writes and scheduling not included)",
            f"{prog}: estimated store size {_size(self.store_bytes)} uncompressed "
            "(the Zstd-compressed store is usually smaller)",
        ]


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.3g} h"
    return f"{seconds / 86400:.3g} days"


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} TB"  # pragma: no cover


def workers_of(cluster_cfg: Mapping[str, Any]) -> int:
    """Worker processes a ``cluster`` section starts (1 thread each; ``address``: unknown,
    taken as 1).

    Parameters
    ----------
    cluster_cfg : the checked ``cluster`` section
    """
    kind = cluster_cfg.get("kind", "local")
    if kind == "local":
        return int(cluster_cfg.get("n_workers", 1)) * int(cluster_cfg.get("threads_per_worker", 1))
    if kind in ("slurm", "pbs"):
        return int(cluster_cfg.get("jobs", 1)) * int(cluster_cfg.get("processes", 1))
    return 1


def _one_point(grid: Grid) -> Grid:
    axes = tuple(replace(a, values=tuple(a.values[:1])) for a in grid.axes)
    return replace(grid, axes=axes, chunks=(1,) * len(axes))


def store_bytes(grid: Grid) -> int:
    """Uncompressed bytes of the store a grid writes.

    Parameters
    ----------
    grid : the planned grid
    """
    from vbi.sweep.store import template

    ds, _ = template(_one_point(grid), {})
    per_scenario = fixed = 0
    for var in ds.data_vars.values():
        if set(grid.dims) <= set(var.dims):
            per_scenario += var.dtype.itemsize * int(np.prod([var.sizes[d] for d in var.dims
                                                              if d not in grid.dims]))
        else:
            fixed += int(var.nbytes)
    coords = sum(np.asarray(a.values).nbytes if isinstance(a.values, AxisValues)
                 else 8 * a.size for a in grid.axes)
    return per_scenario * grid.size + fixed + coords


def sample_points(grid: Grid, n: int = SAMPLE, seed: int = 0) -> list[tuple[int, ...]]:
    """``n`` grid points drawn uniformly (with replacement) with a fixed seed.

    Parameters
    ----------
    grid : the planned grid
    n : how many
    seed : of numpy's default generator
    """
    rng = np.random.default_rng(seed)
    columns = [rng.integers(0, size, n) for size in grid.shape]
    return [tuple(int(c[i]) for c in columns) for i in range(n)]


def time_sample(grid: Grid, n: int = SAMPLE) -> tuple[float, float]:
    """(mean seconds a scenario, seconds to load the kernel) from ``n`` random scenarios.

    Parameters
    ----------
    grid : the planned grid
    n : scenarios to integrate
    """
    from vbi.engine import run_batch

    scenarios = [grid.scenario(index) for index in sample_points(grid, n)]
    groups: dict[tuple, list[Any]] = {}
    for s in scenarios:
        groups.setdefault(s.structure(), []).append(s)
    band = grid.base["output"].get("acceleration_band")  # it sets a force train's step
    start = time.perf_counter()
    for group in groups.values():  # loads (or compiles) each structure's kernel
        run_batch(group[:1], histories=grid.histories, points=grid.points,
                  acceleration_band=band, vehicle_window=grid.vehicle_window)
    warmup = time.perf_counter() - start
    start = time.perf_counter()
    for group in groups.values():
        run_batch(group, histories=grid.histories, points=grid.points, acceleration_band=band,
                  vehicle_window=grid.vehicle_window)
    return (time.perf_counter() - start) / len(scenarios), warmup


def estimate(grid: Grid, cluster_cfg: Mapping[str, Any], n: int = SAMPLE) -> Estimate:
    """Run time (timed sample) and store size of a planned grid.

    Parameters
    ----------
    grid : the planned grid
    cluster_cfg : the checked ``cluster`` section (for the number of workers)
    n : scenarios to time
    """
    per, warmup = time_sample(grid, n)
    workers = max(1, workers_of(cluster_cfg))
    cpu = per * grid.size
    return Estimate(per, cpu, workers, cpu / workers, n, warmup, store_bytes(grid))
