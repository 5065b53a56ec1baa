"""Run a planned sweep: one Dask task per chunk, a progress bar, a summary.

The driver holds the plan, the done mask and the futures; each task builds its own
scenarios on the worker (:meth:`vbi.sweep.grid.Grid.scenarios`), integrates them in one
:func:`vbi.engine.run_batch` call, writes its region of the store and returns counts.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import sys
import time
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from vbi.config import to_plain
from vbi.engine import run_batch
from vbi.errors import ConfigError
from vbi.results import (
    BODY_PEAKS,
    ENVELOPES,
    PEAKS,
    STATUS_DONE,
    STATUS_FAILED,
    STATUS_PENDING,
    per_body,
    tmd_constants,
)
from vbi.sweep import lock, store
from vbi.sweep.grid import Grid, with_chunks
from vbi.sweep.location import locate
from vbi.sweep.plan import Plan


@dataclass
class Summary:
    """What a sweep run did.

    ``scenarios`` is the grid size; ``done``/``failed``/``pending`` count the whole store
    after the run; ``ran`` the scenarios integrated by this run, in ``chunks_run`` tasks;
    ``busy`` the tasks' own seconds in their workers (against ``wall`` x workers it says
    how much of the cluster the tasks kept busy).
    """

    path: str
    scenarios: int
    done: int = 0
    failed: int = 0
    pending: int = 0
    ran: int = 0
    chunks_run: int = 0
    chunks_skipped: int = 0
    wall: float = 0.0
    busy: float = 0.0  # seconds the tasks of this run spent in their workers, summed
    errors: list[str] = field(default_factory=list)
    repaired: list[str] = field(default_factory=list)  # what a resume found damaged

    @property
    def rate(self) -> float:
        """Scenarios integrated per second of wall time in this run."""
        return self.ran / self.wall if self.wall > 0 else math.nan

    def lines(self) -> list[str]:
        lines = [
            f"vbi-sweep: {self.scenarios} scenarios: {self.done} done, {self.failed} failed, "
            f"{self.pending} pending",
            f"vbi-sweep: this run: {self.ran} scenarios in {self.chunks_run} chunks "
            f"({self.chunks_skipped} already done), {self.wall:.1f} s wall, "
            f"{self.rate:.1f} scenarios/s",
            f"vbi-sweep: store {self.path}",
        ]
        for line in self.repaired[:5]:
            lines.append(f"vbi-sweep: repaired: {line}")
        if len(self.repaired) > 5:
            lines.append(f"vbi-sweep: repaired: and {len(self.repaired) - 5} more")
        for error in self.errors[:3]:
            lines.append(f"vbi-sweep: task error: {error}")
        if self.pending:
            lines.append("vbi-sweep: rerun the same command to finish the pending scenarios")
        return lines


# ---------------------------------------------------------------------------------------
# worker side
def _pad(values: np.ndarray, width: int) -> np.ndarray:
    out = np.full((values.shape[0], width), np.nan)
    out[:, : values.shape[1]] = values
    return out


def chunk_arrays(grid: Grid, region: tuple[slice, ...]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Integrate one region; its variables (region shape) and status."""
    shape = tuple(s.stop - s.start for s in region)
    scenarios = grid.scenarios(region)
    result = run_batch(scenarios, histories=grid.histories, points=grid.points,
                       acceleration_band=grid.base["output"].get("acceleration_band"),
                       vehicle_window=grid.vehicle_window)
    arrays = {name: np.asarray(result.peaks[name], dtype=float).reshape(shape)
              for name in (*PEAKS, *ENVELOPES)}
    for name, values in (("deck_disp_max", result.deck_disp_max),
                         ("deck_acc_max", result.deck_acc_max)):
        arrays[name] = values.reshape((*shape, len(grid.points)))
    if grid.n_body:
        body = np.full((len(scenarios), grid.n_body, 4), np.nan)
        if per_body(scenarios[0]):  # one structure per chunk
            body[:, : result.body_peaks.shape[1]] = result.body_peaks
        for k, name in enumerate(BODY_PEAKS):
            arrays[name] = body[:, :, k].reshape((*shape, grid.n_body))
    if grid.n_tmd:
        arrays["tmd_stroke_max"] = _pad(result.tmd_stroke_max, grid.n_tmd).reshape(
            (*shape, grid.n_tmd))
        for name, values in tmd_constants(scenarios, grid.n_tmd).items():
            arrays[name] = values.reshape((*shape, grid.n_tmd))
    if grid.histories:
        arrays.update(_histories(grid, result, shape))
    status = np.where(result.ok, STATUS_DONE, STATUS_FAILED).astype(np.int8)
    return arrays, status.reshape(shape)


def _histories(grid: Grid, result: Any, shape: tuple[int, ...]) -> dict[str, np.ndarray]:
    """Each scenario's series interpolated onto the common time axis (NaN after its end)."""
    t = np.arange(grid.n_time) * grid.time_step
    nb = len(result.time)
    out = {name: np.full((nb, grid.n_time), np.nan) for name in store.SERIES}
    tmd = np.full((nb, grid.n_tmd, grid.n_time), np.nan) if grid.n_tmd else None
    for b in range(nb):
        tb = result.time[b]
        for name in store.SERIES:
            out[name][b] = np.interp(t, tb, result.histories[name][b], right=np.nan)
        if tmd is not None:
            for k, series in enumerate(result.tmd_disp[b]):
                tmd[b, k] = np.interp(t, tb, series, right=np.nan)
    arrays = {name: v.reshape((*shape, grid.n_time)) for name, v in out.items()}
    if tmd is not None:
        arrays["tmd_disp"] = tmd.reshape((*shape, grid.n_tmd, grid.n_time))
    for name, size in store.part_series(grid).items():
        arrays[name] = _part_history(t, result, name, size).reshape((*shape, grid.n_time, size))
    return arrays


def _part_history(t: np.ndarray, result: Any, name: str, size: int) -> np.ndarray:
    """One per-part history (B, T, size) on the common time axis; NaN where a scenario
    has fewer parts, ends earlier or has no per-part histories (one structure a chunk)."""
    out = np.full((len(result.time), t.shape[0], size), np.nan)
    if result.vehicle_histories is None:
        return out
    for b, tb in enumerate(result.time):
        series = result.vehicle_histories[name][b]
        for k in range(min(size, series.shape[1])):
            out[b, :, k] = np.interp(t, tb, series[:, k], right=np.nan)
    return out


def _share(grid: Grid) -> Grid:
    """The grid as a task result, which the chunks of a run depend on."""
    return grid


def run_chunk(grid: Grid, path: str, chunk: int, record: bool = True
              ) -> tuple[int, int, int, float]:
    """One Dask task: integrate chunk ``chunk`` and write it (and, with ``record``, its
    record of sizes and hashes); returns (chunk, done, failed, seconds)."""
    start = time.perf_counter()
    region = grid.chunk_region(chunk)
    arrays, status = chunk_arrays(grid, region)
    store.write_region(path, grid, region, arrays, status, chunk if record else None)
    done = int(np.count_nonzero(status == STATUS_DONE))
    return chunk, done, int(status.size - done), time.perf_counter() - start


# ---------------------------------------------------------------------------------------
# driver side
def _progress(total: int, initial: int, enabled: bool) -> Any:
    from tqdm import tqdm

    tty = sys.stderr.isatty()
    return tqdm(total=total, initial=initial, unit="scenario", desc="vbi-sweep",
                file=sys.stderr, disable=not enabled, mininterval=0.5 if tty else 30.0,
                dynamic_ncols=tty, smoothing=0.1)


def execute(plan: Plan, client: Any, pending: list[int], status: np.ndarray | None,
            on_chunk: Callable[[int], None] | None = None, record: bool = True,
            repaired: Sequence[str] = ()) -> Summary:
    """Submit the pending chunks, most expensive first; wait; count.

    Parameters
    ----------
    plan : the validated plan (its grid has the store's chunks)
    client : a ``distributed.Client``
    pending : chunk numbers to run
    status : the store's status before the run (None for a new store)
    on_chunk : called with each finished chunk number (tests use it)
    record : tasks record their chunks' sizes and hashes (off only to measure their cost)
    repaired : what the store check found damaged (for the summary)
    """
    grid, path = plan.grid, os.fspath(plan.store["path"])
    summary = Summary(path=path, scenarios=grid.size, chunks_skipped=grid.n_chunks - len(pending),
                      repaired=list(repaired))
    done_before = 0
    if status is not None:
        pending_set = set(pending)
        for c in range(grid.n_chunks):
            if c not in pending_set:
                block = status[grid.chunk_region(c)]
                summary.done += int(np.count_nonzero(block == STATUS_DONE))
                summary.failed += int(np.count_nonzero(block == STATUS_FAILED))
        done_before = summary.done + summary.failed
    order = sorted(pending, key=plan.chunk_cost, reverse=True)
    # unique per run: a key the scheduler still remembers from an earlier run (or an
    # orphaned task of a killed driver) must never stand in for this run's write
    token = f"{store.fingerprint({'spec': plan.spec(), 'path': path})[:8]}-{uuid.uuid4().hex[:8]}"
    bar = _progress(grid.size, done_before, bool(plan.settings.get("progress", True)))
    start = time.perf_counter()
    futures = []
    if order:
        # the grid (its axis values: 1 MB for 10^5 speeds) goes to the cluster once, as a
        # task of its own, not with every chunk, so the driver's memory does not grow with
        # chunks x axis size; unlike scattered data a task result is recomputed if the
        # worker holding it dies, and it waits for workers instead of needing one now
        shared = client.submit(_share, grid, key=f"vbi-grid-{token}", pure=False)
        futures = [
            client.submit(run_chunk, shared, path, c, record, key=f"vbi-chunk-{token}-{c}",
                          retries=int(plan.settings.get("retries", 2)),
                          priority=len(order) - rank, pure=False)
            for rank, c in enumerate(order)
        ]
    try:
        for future in _as_completed(futures):
            chunk = None
            try:
                chunk, n_done, n_failed, seconds = future.result()
            except Exception as exc:  # the task failed after its retries
                summary.errors.append(f"{type(exc).__name__}: {exc}".splitlines()[0])
            else:
                summary.done += n_done
                summary.failed += n_failed
                summary.ran += n_done + n_failed
                summary.chunks_run += 1
                summary.busy += seconds
                bar.update(n_done + n_failed)
                if on_chunk is not None:
                    on_chunk(chunk)
            future.release()
    finally:
        summary.wall = time.perf_counter() - start
        bar.close()
    summary.pending = grid.size - summary.done - summary.failed
    return summary


def _as_completed(futures: list[Any]) -> Any:
    if not futures:
        return iter(())
    from distributed import as_completed

    return as_completed(futures)


@dataclass(frozen=True)
class StoreCheck:
    """What a resume found in an existing store.

    ``pending`` the chunks to run (unfinished plus damaged), ``status`` the status before
    the run, ``damaged`` chunk -> what is wrong with it, ``metadata`` the metadata keys
    found missing or wrong and rebuilt from the template.
    """

    pending: list[int]
    status: np.ndarray
    damaged: Mapping[int, str]
    metadata: Sequence[str]

    def lines(self) -> list[str]:
        """One line per problem found (for the summary)."""
        out = [f"{key} (missing or wrong; rebuilt from the template)" for key in self.metadata]
        out += [f"chunk {c} ({why}; recomputed)" for c, why in sorted(self.damaged.items())]
        return out


@contextlib.contextmanager
def locked(plan: Plan) -> Iterator[lock.StoreLock]:
    """Hold the lock of the plan's store (refused if another sweep holds it)."""
    with lock.store_lock(plan.store["path"], plan.store.get("lock_stale_after",
                                                            lock.STALE_AFTER)) as held:
        yield held


def run(plan: Plan, client: Any, config: Mapping[str, Any],
        on_chunk: Callable[[int], None] | None = None, verify: bool = False) -> Summary:
    """Lock the store, prepare it (new, resumed or overwritten), execute the pending chunks.

    The compatibility check happens in :func:`prepare_store`, which the CLI calls before
    starting a cluster; calling :func:`run` directly does all of it under the lock.
    ``verify`` hashes the finished chunks of a resumed store (sizes are always checked).
    """
    with locked(plan):
        plan, found = prepare_store(plan, in_process=workers_in_process(client))
        if found is None:
            pending, status = open_or_create(plan, found, config)
            return execute(plan, client, pending, status, on_chunk)
        check = check_store(plan, found, verify)
        return execute(plan, client, check.pending, check.status, on_chunk,
                       repaired=check.lines())


def workers_in_process(client: Any) -> bool:
    """Whether every worker of a ``distributed.Client`` runs in this process (then a
    ``memory://`` store is visible to the tasks).

    Parameters
    ----------
    client : a ``distributed.Client`` (anything else counts as not in process)
    """
    try:
        pids = client.run(os.getpid).values()
        return bool(pids) and all(pid == os.getpid() for pid in pids)
    except Exception:  # not a distributed client (e.g. None for nothing to run)
        return False


def prepare_store(plan: Plan, in_process: bool = False) -> tuple[Plan, dict[str, Any] | None]:
    """Check an existing store against the plan without writing anything.

    Returns the plan (with the store's chunks when resuming) and the store's attrs
    (None when a new template must be written).

    Parameters
    ----------
    plan : the validated plan
    in_process : the tasks run in this process (``memory://`` stores are refused otherwise)

    Raises
    ------
    ConfigError
        ``store.path`` is a URL that cannot be handled (:func:`vbi.sweep.location.locate`),
        holds something else, a different sweep in resume mode, or an unfinished store
        from an older vbi that lacks variables this one writes.
    """
    path = plan.store["path"]
    where = locate(path, workers_in_process=in_process)
    found = store.read_attrs(path) if plan.store["mode"] == "resume" else None
    if plan.store["mode"] == "overwrite" and where.exists():
        try:
            store.read_attrs(path)
        except ConfigError:
            raise ConfigError("store.path", path, "exists and is not a vbi sweep store; "
                              "store.mode=overwrite only replaces sweep stores") from None
    if found is not None:
        store.check_compatible(path, found, plan.spec())
        # a store with chunk records is this version's: a variable missing there is damage
        # (or an object-store template copy cut short), which check_store rebuilds
        missing = [] if store.has_records(found) else store.missing_variables(path, plan.grid)
        if missing and not (store.read_status(path) != STATUS_PENDING).all():
            raise ConfigError("store.path", path, f"was written by an older vbi (no "
                              f"{', '.join(missing)}); finish it with that version, or "
                              "rerun with store.mode=overwrite")
        chunks = store.store_chunks(path)
        if chunks is not None and chunks != plan.grid.chunks:
            plan = replace(plan, grid=with_chunks(plan.grid, chunks))
    return plan, found


def check_store(plan: Plan, found: Mapping[str, Any], hashes: bool = False,
                repair: bool = True) -> StoreCheck:
    """Check an existing store (metadata, finished chunks) and list what to run.

    With records (stores written since the integrity records), the metadata is compared
    with the template and rebuilt where it is missing or wrong, and every finished chunk
    is checked against its record (file sizes, and hashes with ``hashes``); damaged
    chunks join the pending ones and their records are deleted (``repair``), so a rerun
    recomputes them even if it is killed.
    """
    path = plan.store["path"]
    grid = plan.grid
    if not store.has_records(found):  # a store of the first wave: status only
        status = store.read_status(path)
        return StoreCheck(store.pending_chunks(grid, status), status, {}, [])
    metadata = store.check_metadata(path, grid, found, repair=repair)
    status, damaged = store.read_status_safely(path, grid)
    pending = store.pending_chunks(grid, status)
    waiting = set(pending)
    finished = [c for c in range(grid.n_chunks) if c not in waiting]
    damaged.update(store.verify_chunks(path, finished, hashes))
    if repair:
        store.forget_chunks(path, sorted(damaged))
    return StoreCheck(sorted(waiting | set(damaged)), status, damaged, metadata)


def read_pending(plan: Plan) -> tuple[list[int], np.ndarray]:
    """Pending chunks and the status of an existing store (reads only)."""
    status = store.read_status(plan.store["path"])
    return store.pending_chunks(plan.grid, status), status


def open_or_create(plan: Plan, found: dict[str, Any] | None, config: Mapping[str, Any]
                   ) -> tuple[list[int], np.ndarray | None]:
    """Write the template if needed; the pending chunks and the status before the run."""
    if found is None:
        ds, encoding = store.template(plan.grid, store.root_attributes(to_plain(config),
                                                                      plan.spec()))
        store.write_template(plan.store["path"], ds, encoding)
        return list(range(plan.grid.n_chunks)), None
    return read_pending(plan)


def run_with_cluster(plan: Plan, found: Mapping[str, Any] | None, config: Mapping[str, Any],
                     cluster_cfg: Mapping[str, Any], check: StoreCheck | None) -> Summary:
    """Start the cluster and execute; a new store's template is written meanwhile.

    Starting worker processes and writing the template take a second or so each; for a
    store that does not exist yet they overlap (a thread writes the template), and if the
    cluster cannot start, the new store (and any parent directory it created, if empty)
    is removed again so that bad input writes nothing.
    An existing store (store.mode=overwrite) is only replaced once the cluster is up.
    The caller holds the store's lock (:func:`locked`).

    Parameters
    ----------
    plan : the plan, as :func:`prepare_store` returned it
    found : the existing store's attrs (None: a new template is written)
    config : the resolved config, stored in the template's ``config`` attribute
    cluster_cfg : the checked ``cluster`` section (:func:`vbi.sweep.cluster.check`)
    check : what :func:`check_store` found in a resumed store (None for a new one)
    """
    import distributed  # noqa: F401  (see below)

    from vbi.sweep import cluster as clusters

    # distributed is imported above, in this thread, before the template thread imports
    # xarray: two threads importing dask at once can be handed a half-initialised module
    # ("cannot import name 'import_required' from partially initialized module
    # 'dask.utils'"), seen once in a vbi-sweep run of the test suite
    where = locate(plan.store["path"])
    path = Path(where.root).absolute()
    new_store = found is None and not where.exists()
    parents = []  # the store's parent directories this run creates, innermost first
    parent = path.parent
    while where.local and not parent.exists():
        parents.append(parent)
        parent = parent.parent
    with ThreadPoolExecutor(1, thread_name_prefix="vbi-template") as pool:
        template = pool.submit(open_or_create, plan, found, config) if new_store else None
        stack = contextlib.ExitStack()
        try:
            client = stack.enter_context(clusters.client_for(cluster_cfg))
        except BaseException:
            if template is not None:
                template.exception()  # wait for it
                if where.local:
                    shutil.rmtree(path, ignore_errors=True)
                else:
                    where.delete(where.list(""))
                for directory in parents:  # only while empty: a job's logs may be there
                    with contextlib.suppress(OSError):
                        directory.rmdir()
            raise
        with stack:
            link = clusters.dashboard_link(client, cluster_cfg)
            if link:
                print(f"vbi-sweep: dashboard {link}", file=sys.stderr)
            if template is not None:
                pending, status = template.result()
            elif found is None:
                pending, status = open_or_create(plan, found, config)
            else:
                pending, status = check.pending, check.status
            return execute(plan, client, pending, status,
                           repaired=check.lines() if check is not None else ())
