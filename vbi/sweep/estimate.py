"""What a planned sweep will cost, for ``vbi-sweep --dry-run``: run time and store size.

The run time comes from a **short timed sample**, not a cost model: :data:`SAMPLE`
scenarios drawn uniformly at random from the grid (a fixed seed) are integrated on the
driver, grouped by structure as the tasks group them; their mean CPU time per scenario
times the grid's size, divided by the workers, is the estimate. A sampled scenario that
a task would run among the seeds of its chunk as lanes (vbi.engine.lanes: a passive car
on a rough road, at least ``lanes.MIN_LANES`` seeds of its speed in the chunk, or
``lanes.MIN_LANES_GENERIC`` in a chunk too small for the unrolled fine grid) is timed in
such a batch, its chunk's seeds at its point and at a few more of the chunk's speeds,
and costs the batch's time over its size (:func:`sample_batches`); each sampled scenario
carries its share of its road table's build, timed apart (:func:`table_share`: once per
chunk, or once per worker when the grid's roads fit a worker's cache). The kernels are
loaded (or compiled, if their cache is cold) by a first batch of each kind, so that the
sample times the integration only. A random sample is unbiased for the mean whatever the
axes; its error is that of a mean of :data:`SAMPLE` values (a few tens of percent when
the scenarios' costs spread widely), plus the tasks' overheads (store writes,
scheduling), which it leaves out, and the unrolled fine grid that a task's 500 or more
passive rough scenarios run when they do not make lanes (vbi.engine.unrolled, about 1.8x
faster than the sample's path, after a compile per layout). The store size is exact for
the uncompressed data: the bytes of one scenario's variables (from the template of a
one-point grid) times the grid's size, plus the coordinates; Zstd usually shrinks the
peaks several fold.
"""

from __future__ import annotations

import math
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
    sampled : scenarios drawn for the estimate
    warmup_seconds : loading (or compiling) the kernels before the sample [s]
    store_bytes : uncompressed size of the store's variables and coordinates [bytes]
    in_lanes : how many of the drawn scenarios were timed among their chunk's seeds
    """

    seconds_per_scenario: float
    cpu_seconds: float
    workers: int
    wall_seconds: float
    sampled: int
    warmup_seconds: float
    store_bytes: int
    in_lanes: int = 0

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
            f"random scenarios{self._lanes_note()}; store writes and scheduling not included)",
            f"{prog}: estimated store size {_size(self.store_bytes)} uncompressed "
            "(the Zstd-compressed store is usually smaller)",
        ]

    def _lanes_note(self) -> str:
        if not self.in_lanes:
            return ""
        return f", {self.in_lanes} of them among their chunk's seeds as lanes"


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


def _region_of(grid: Grid, point: tuple[int, ...]) -> tuple[range, ...]:
    """The index ranges of the chunk that holds ``point``."""
    chunks = grid.chunks or grid.shape
    return tuple(range(i // c * c, min(i // c * c + c, n))
                 for i, c, n in zip(point, chunks, grid.shape, strict=True))


def sample_batches(grid: Grid, n: int = SAMPLE, seed: int = 0) -> list[list[tuple[int, ...]]]:
    """The sample's points (:func:`sample_points`), each in the batch it is timed in: alone,
    or, when a task would run it as a lane (a passive car on a rough road with at least
    ``lanes.MIN_LANES`` seeds of its point in its chunk, ``lanes.MIN_LANES_GENERIC`` in a
    chunk smaller than ``unrolled.BATCH``), with those seeds at its point and
    at up to :data:`LANE_ROWS` - 1 next points of its chunk (wrapping) along the chunk's
    first other dim wider than one, its own point first (a task's batch holds many such
    rows, which share its fixed costs).

    Parameters
    ----------
    grid : the planned grid
    n : how many points
    seed : of numpy's default generator
    """
    from vbi.engine import lanes, unrolled
    from vbi.engine.rough import superposable

    dims = [k for k, a in enumerate(grid.axes) if a.path == ("road", "seed")]
    batches = []
    for point in sample_points(grid, n, seed):
        batch = [point]
        if dims and not grid.histories:
            k = dims[0]
            region = _region_of(grid, point)
            fewest = lanes.fewest_lanes(math.prod(map(len, region)) >= unrolled.BATCH)
            if len(region[k]) >= fewest and superposable(grid.scenario(point)):
                batch = [(*row[:k], j, *row[k + 1:]) for row in _rows(point, region, k)
                         for j in region[k]]
                batch.remove(point)
                batch.insert(0, point)
        batches.append(batch)
    return batches


#: the most rows (points of a chunk but for the seed) of a sampled lane batch: 4 speeds of
#: 50 seeds cost 1.09x a chunk's 40 x 50 a scenario, 1 speed 1.40x, the batch's fixed
#: costs shared by fewer (run_batch, best of 3, the 10^5-scenario Monte Carlo grid of
#: docs/roughness.md, 2026-12-24)
LANE_ROWS = 4


def _rows(point: tuple[int, ...], region: tuple[range, ...], k: int) -> list[tuple[int, ...]]:
    """``point`` and the next points of ``region`` along its first dim (not ``k``) wider
    than one, wrapping: at most :data:`LANE_ROWS` in all."""
    wide = [d for d, r in enumerate(region) if d != k and len(r) > 1]
    if not wide:
        return [point]
    d, r = wide[0], region[wide[0]]
    at = point[d] - r.start
    return [(*point[:d], r[(at + i) % len(r)], *point[d + 1:])
            for i in range(min(LANE_ROWS, len(r)))]


def table_share(grid: Grid, point: tuple[int, ...], workers: int = 1) -> float:
    """The part of a road table's build that one scenario at ``point`` carries: a task
    builds each road of its chunk (the roads its ``road.*`` dims make) once for all its
    scenarios, and a worker keeps up to ``vbi.road.TABLE_CACHE`` roads, so a grid with no
    more roads than that costs each worker one build a road at most.

    Parameters
    ----------
    grid : the planned grid
    point : the scenario's grid index
    workers : the sweep's worker processes
    """
    from vbi.road import TABLE_CACHE

    road_dims = [d for d, a in enumerate(grid.axes) if a.path[0] == "road"]
    region = _region_of(grid, point)
    per_chunk = math.prod(len(region[d]) for d in road_dims) / math.prod(map(len, region))
    roads = math.prod(grid.shape[d] for d in road_dims)
    if roads > TABLE_CACHE:
        return per_chunk
    return min(per_chunk, workers * roads / grid.size)


def _place_roads(scenarios: list[Any], cost: dict[Any, float]) -> None:
    """Build the scenarios' road tables and place them in the engine's pool (as a task
    does once per chunk), recording the seconds each new road took in ``cost``."""
    from vbi.engine.ride import road_tables

    for road in {s.road for s in scenarios if s.road.kind != "smooth"}:
        if road not in cost:
            start = time.perf_counter()
            road_tables([road])
            cost[road] = time.perf_counter() - start
    road_tables([s.road for s in scenarios])


def time_sample(grid: Grid, n: int = SAMPLE, workers: int = 1) -> tuple[float, float, int]:
    """(mean seconds a scenario, seconds to load the kernels, points timed as lanes) from
    ``n`` random scenarios, each in its batch (:func:`sample_batches`) and carrying its
    share (:func:`table_share`) of its road table's build, which is timed apart.

    Parameters
    ----------
    grid : the planned grid
    n : scenarios to draw
    workers : the sweep's worker processes (:func:`table_share`)
    """
    from vbi.engine import run_batch

    alone: dict[tuple, list[Any]] = {}
    together = []
    shares = []
    for batch in sample_batches(grid, n):
        scenarios = [grid.scenario(index) for index in batch]
        shares.append((scenarios[0].road, table_share(grid, batch[0], workers)))
        if len(batch) == 1:
            alone.setdefault(scenarios[0].structure(), []).append(scenarios[0])
        else:
            together.append(scenarios)
    band = grid.base["output"].get("acceleration_band")  # it sets a force train's step
    options = {"histories": grid.histories, "points": grid.points, "acceleration_band": band,
               "vehicle_window": grid.vehicle_window}
    cost: dict[Any, float] = {}
    warm = [group[:1] for group in alone.values()] + together[:1]
    for batch in warm:
        _place_roads(batch, cost)
    start = time.perf_counter()
    for batch in warm:  # loads (or compiles) each structure's kernel, and the lanes'
        run_batch(batch, **options)
    warmup = time.perf_counter() - start
    total = 0.0
    for group in alone.values():
        _place_roads(group, cost)
        start = time.perf_counter()
        run_batch(group, **options)
        total += time.perf_counter() - start
    for batch in together:  # one point's share of its batch
        _place_roads(batch, cost)
        start = time.perf_counter()
        run_batch(batch, **options)
        total += (time.perf_counter() - start) / len(batch)
    total += sum(cost.get(road, 0.0) * share for road, share in shares)
    return total / n, warmup, len(together)


def estimate(grid: Grid, cluster_cfg: Mapping[str, Any], n: int = SAMPLE) -> Estimate:
    """Run time (timed sample) and store size of a planned grid.

    Parameters
    ----------
    grid : the planned grid
    cluster_cfg : the checked ``cluster`` section (for the number of workers)
    n : scenarios to time
    """
    workers = max(1, workers_of(cluster_cfg))
    per, warmup, in_lanes = time_sample(grid, n, workers)
    cpu = per * grid.size
    return Estimate(per, cpu, workers, cpu / workers, n, warmup, store_bytes(grid), in_lanes)
