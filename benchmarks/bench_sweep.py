"""Sweep throughput, store size and driver memory.

Measures, on one grid (default 1250 speeds x n_modes [1, 2, 4, 8] x tmd [none, paper]
= 10,000 scenarios):

- the engine's single-process throughput: one warm ``run_batch`` per structure, in
  this process (the baseline), and the same work split over plain processes (no Dask,
  no I/O: what the machine's cores give);
- the sweep on ``cluster=local`` (2 worker processes x 1 thread), run as ``vbi-sweep``
  runs it after composing the config: the task phase (submit -> all chunks written) and
  end to end (plan + cluster start with the workers' warm-up, the template written
  meanwhile + tasks, until the store is complete; the cluster's shutdown after that is
  reported beside it), as scenarios/s and as a ratio to the baseline;
- store bytes per scenario;
- the driver's peak Python memory (tracemalloc) for planning + writing the template of
  10^4, 10^5 and 10^6 scenario grids (template only: no integration), and during the
  10^4 run (the in-process scheduler included).

With ``--checks N`` it measures instead what the store lock and the integrity records
cost: N rounds of the end-to-end sweep with them (the store locked around the run, each
task recording its chunks' sizes and hashes) and without, interleaved, best of N each;
plus the records' own cost per task (one chunk's region written with and without its
record, interleaved, best of 30) and the lock's acquire + release.

Usage::

    .venv/bin/python benchmarks/bench_sweep.py [--speeds 1250] [--chunk-sizes 2000]
    .venv/bin/python benchmarks/bench_sweep.py --speeds 12500 --chunk-sizes 2000 --checks 2
    .venv/bin/python benchmarks/bench_sweep.py --speeds 1000 --seeds 100 --chunk-sizes 2000 --no-memory

With ``--seeds S`` the grid is the Monte Carlo one of docs/roughness.md instead (speeds x S
seeds of a class C road, quarter car, 2 modes, no TMD, passive).
"""

from __future__ import annotations

import argparse
import gc
import math
import shutil
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
from _timing import machine

from vbi.engine import run_batch
from vbi.sweep import build_plan, resolved_config
from vbi.sweep.plan import file_option_loader
from vbi.sweep.runner import open_or_create, prepare_store

LOAD = file_option_loader()


#: with --seeds S: the Monte Carlo grid of docs/roughness.md (speeds x S seeds of a class
#: C road, the quarter car on the paper's bridge, 2 modes, no TMD, passive)
SEEDS = 0


def config(speeds: int, path: Path, chunk_size: int, n_modes=(1, 2, 4, 8)) -> dict:
    if SEEDS:
        return {"road": {"kind": "iso8608", "class": "C"},
                "sweep": {"axes": {"vehicle": {"speed": f"linspace(10,100,{speeds})"},
                                   "road": {"seed": f"range(0,{SEEDS})"},
                                   "bridge": {"n_modes": [2]}, "tmd": ["none"],
                                   "controller": ["passive"]},
                          "chunk_size": chunk_size, "progress": False},
                "store": {"path": str(path), "mode": "overwrite"}}
    return {"sweep": {"axes": {"vehicle": {"speed": f"linspace(10,200,{speeds})"},
                               "bridge": {"n_modes": list(n_modes)},
                               "tmd": ["none", "paper"], "controller": ["passive"]},
                      "chunk_size": chunk_size, "progress": False},
            "store": {"path": str(path), "mode": "overwrite"}}


def _groups(cfg: dict, part: int = 0, parts: int = 1) -> list[list]:
    """The grid's scenarios grouped by structure (every ``parts``-th one from ``part``)."""
    grid = build_plan(cfg, LOAD).grid
    structural = [k for k, a in enumerate(grid.axes) if a.structural]
    groups: dict[tuple, list] = {}
    for c in range(grid.n_chunks):
        region = grid.chunk_region(c)
        key = tuple(region[k].start for k in structural)
        groups.setdefault(key, []).extend(grid.scenarios(region))
    return [v[part::parts] for v in groups.values()]


def _timed_batches(groups: list[list], batch: int | None = None) -> float:
    """Seconds of warm run_batch calls over each group (in slices of ``batch`` scenarios)."""
    seconds = 0.0
    for scenarios in groups:
        size = batch or len(scenarios)
        # numba's cache loads, not timed: a first slice (at most a default chunk), so that
        # the paths the timed slices take (the unrolled fine grid, the lanes) are loaded
        # too, not only the generic ones that two scenarios take
        run_batch(scenarios[:min(size, 2000)])
        start = time.perf_counter()
        for i in range(0, len(scenarios), size):
            run_batch(scenarios[i:i + size])
        seconds += time.perf_counter() - start
    return seconds


def _batch(cfg: dict) -> int | None:
    """A rough-road grid runs in slices of the chunk size (the superposition holds the
    smooth run's states of a whole batch); a smooth one in one call per structure."""
    return cfg["sweep"]["chunk_size"] if "road" in cfg else None


def baseline(cfg: dict) -> tuple[float, int]:
    """Seconds of warm run_batch calls, one per structure, over the whole grid."""
    groups = _groups(cfg)
    return _timed_batches(groups, _batch(cfg)), sum(len(v) for v in groups)


def _half(args: tuple) -> float:
    cfg, part, parts = args
    return _timed_batches(_groups(cfg, part, parts), _batch(cfg))


def parallel_baseline(cfg: dict, workers: int) -> float:
    """Plain multiprocessing, no Dask, no I/O: each process runs an interleaved share of
    every structure; the slowest process's run_batch seconds (the hardware's ceiling)."""
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(workers) as pool:
        return max(pool.map(_half, [(cfg, p, workers) for p in range(workers)]))


def sweep(cfg: dict, n_workers: int = 2, trace: bool = False, checks: bool = True) -> dict:
    """What ``vbi-sweep`` does after composing the config: plan, check the store, start
    the local cluster (workers warm up while starting) while the template is written,
    run the tasks. End to end runs until the store is complete (nothing excluded); the
    cluster's shutdown after that is timed apart. With ``trace`` the driver's peak memory
    is measured too (tracemalloc slows the driver: not for timing). Without ``checks``
    the store is not locked and the tasks record nothing (to measure what they cost)."""
    import contextlib

    import vbi.sweep.runner as runner
    from vbi.sweep.runner import run_with_cluster

    finished = []
    execute = runner.execute

    def timed_execute(*args, **kwargs):  # when the store is complete, before the shutdown
        summary = execute(*args, **kwargs, record=checks)
        finished.append(time.perf_counter())
        return summary

    if trace:
        tracemalloc.start()
    t0 = time.perf_counter()
    plan = build_plan(cfg, LOAD)
    held = runner.locked(plan) if checks else contextlib.nullcontext()
    runner.execute = timed_execute
    try:
        with held:
            plan, found = prepare_store(plan)
            t_plan = time.perf_counter()
            summary = run_with_cluster(plan, found, resolved_config(cfg),
                           {"kind": "local", "n_workers": n_workers}, None)
    finally:
        runner.execute = execute
    t_done = time.perf_counter()
    peak = math.nan
    if trace:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    path = Path(cfg["store"]["path"])
    size = sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return {"n": summary.scenarios, "done": summary.done, "chunks": plan.grid.n_chunks,
            "tasks_s": summary.wall, "busy_s": summary.busy, "end_to_end_s": finished[0] - t0, "plan_s": t_plan - t0,
            "start_s": finished[0] - t_plan - summary.wall, "shutdown_s": t_done - finished[0],
            "bytes": size, "peak": peak}


def record_cost(cfg: dict, rounds: int = 30) -> tuple[float, float, float, int]:
    """(best s of one chunk's write without its record, with it, lock acquire+release,
    chunks): the same region rewritten, interleaved."""
    from vbi.sweep import lock, store
    from vbi.sweep.runner import chunk_arrays

    plan = build_plan(cfg, LOAD)
    plan, found = prepare_store(plan)
    open_or_create(plan, found, resolved_config(cfg))
    grid, path = plan.grid, cfg["store"]["path"]
    chunk = grid.n_chunks - 1  # 8 modes, 3 TMDs: every variable written
    region = grid.chunk_region(chunk)
    arrays, status = chunk_arrays(grid, region)
    plain, recorded, locking = [], [], []
    for _ in range(rounds):
        for out, record in ((plain, None), (recorded, chunk)):
            start = time.perf_counter()
            store.write_region(path, grid, region, arrays, status, record)
            out.append(time.perf_counter() - start)
        start = time.perf_counter()
        lock.StoreLock(path).acquire().release()
        locking.append(time.perf_counter() - start)
    shutil.rmtree(path)
    return min(plain), min(recorded), min(locking), grid.n_chunks


def checks_cost(args: argparse.Namespace, where: Path) -> None:
    """End to end with and without the lock and the records, interleaved; best of N."""
    chunk = int(args.chunk_sizes.split(",")[-1])
    times: dict[bool, list[float]] = {True: [], False: []}
    for _ in range(args.checks):
        for checks in (False, True):
            r = sweep(config(args.speeds, where / "c.zarr", chunk), args.workers, checks=checks)
            assert r["done"] == r["n"]
            times[checks].append(r["end_to_end_s"])
            shutil.rmtree(where / "c.zarr")
            print(f"  {'with' if checks else 'without'} lock + records: "
                  f"{r['end_to_end_s']:.2f} s end to end ({r['n']} scenarios, {r['chunks']} chunks)")
    best = {k: min(v) for k, v in times.items()}
    print(f"end to end, best of {args.checks}: without {best[False]:.2f} s, with "
          f"{best[True]:.2f} s: ratio {best[True] / best[False]:.4f}")
    plain, recorded, locking, n_chunks = record_cost(config(args.speeds, where / "r.zarr", chunk))
    total = (recorded - plain) * n_chunks + locking
    print(f"one chunk's write (best of 30): {plain * 1e3:.2f} ms without its record, "
          f"{recorded * 1e3:.2f} ms with it (+{(recorded - plain) * 1e3:.2f} ms a task); lock "
          f"acquire + release {locking * 1e3:.2f} ms; x {n_chunks} chunks + one lock = "
          f"{total:.3f} s of task time = {total / best[False] * 100:.2f} % of the run without "
          f"them (spread over {args.workers} workers: {total / args.workers / best[False] * 100:.2f} %)")


def planning_memory(speeds: int, where: Path) -> tuple[int, float, float]:
    """(scenarios, peak MiB, seconds) of plan + template of a grid, nothing integrated."""
    cfg = config(speeds, where / f"plan{speeds}.zarr", 2000)
    gc.collect()
    tracemalloc.start()
    start = time.perf_counter()
    plan = build_plan(cfg, LOAD)
    plan, found = prepare_store(plan)
    open_or_create(plan, found, resolved_config(cfg))
    seconds = time.perf_counter() - start
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    shutil.rmtree(cfg["store"]["path"])
    return plan.grid.size, peak / 2**20, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=int, default=1250, help="speeds (x 8 = scenarios)")
    parser.add_argument("--chunk-sizes", default="1000,2000",
                        help="comma-separated sweep.chunk_size values")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--checks", type=int, default=0,
                        help="measure the lock + integrity records over N interleaved rounds")
    parser.add_argument("--seeds", type=int, default=0,
                        help="rough roads: speeds x SEEDS seeds of a class C road, 2 modes, "
                        "no TMD (the Monte Carlo grid of docs/roughness.md)")
    parser.add_argument("--no-memory", action="store_true",
                        help="skip the driver-memory runs after the throughput table")
    args = parser.parse_args()
    global SEEDS
    SEEDS = args.seeds
    print(machine())
    where = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    if args.checks:
        try:
            checks_cost(args, where)
        finally:
            shutil.rmtree(where, ignore_errors=True)
        return
    try:
        base_s, n = baseline(config(args.speeds, where / "x.zarr", 2000))
        base_rate = n / base_s
        axes = (f"{args.seeds} seeds of a class C road, n_modes [2], tmd [none]" if SEEDS
                else "n_modes [1,2,4,8] x tmd [none,paper]")
        print(f"grid: {n} scenarios = {args.speeds} speeds x {axes}; {args.workers} workers")
        print(f"baseline run_batch (1 process, warm): {base_s:.2f} s, {base_rate:.0f} scenarios/s")
        par_s = parallel_baseline(config(args.speeds, where / "x.zarr", 2000), args.workers)
        par_rate = n / par_s
        print(f"plain {args.workers}-process run_batch (no Dask, no I/O): {par_s:.2f} s, "
              f"{par_rate:.0f} scenarios/s = {par_rate / base_rate:.2f} x baseline "
              "(the machine's ceiling)")
        print()
        print("| chunk_size | chunks | tasks s | scen/s | x baseline | x plain parallel | "
              "end-to-end s | x baseline | x plain parallel | bytes/scen |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for chunk in (int(c) for c in args.chunk_sizes.split(",")):
            r = sweep(config(args.speeds, where / f"s{chunk}.zarr", chunk), args.workers)
            assert r["done"] == r["n"] == n
            rate, e2e = n / r["tasks_s"], n / r["end_to_end_s"]
            print(f"| {chunk} | {r['chunks']} | {r['tasks_s']:.2f} | {rate:.0f} | "
                  f"{rate / base_rate:.2f} | {rate / par_rate:.2f} | {r['end_to_end_s']:.2f} | "
                  f"{e2e / base_rate:.2f} | {e2e / par_rate:.2f} | {r['bytes'] / n:.0f} |")
            print(f"|   (tasks busy {r['busy_s']:.2f} s in the workers against {base_s:.2f} s of "
                  f"baseline run_batch: x{r['busy_s'] / base_s:.2f}; plan {r['plan_s']:.2f} s, "
                  f"cluster start with worker warm-up and "
                  f"the template beside it {r['start_s']:.2f} s; then the cluster's shutdown "
                  f"{r['shutdown_s']:.2f} s, after the store is complete: with it "
                  f"{n / (r['end_to_end_s'] + r['shutdown_s']) / base_rate:.2f} x baseline) "
                  "||||||||||")
            shutil.rmtree(where / f"s{chunk}.zarr")
        if args.no_memory:
            return
        chunk = int(args.chunk_sizes.split(",")[-1])
        r = sweep(config(args.speeds, where / "mem.zarr", chunk), args.workers, trace=True)
        print(f"\ndriver peak during a traced run of the same grid (chunk_size {chunk}, the "
              f"in-process scheduler included): {r['peak'] / 2**20:.1f} MiB")
        shutil.rmtree(where / "mem.zarr")
        print()
        print("| scenarios | driver peak MiB (plan + template) | seconds |")
        print("|---|---|---|")
        for speeds in (1250, 12500, 125000):
            size, peak, seconds = planning_memory(speeds, where)
            print(f"| {size} | {peak:.1f} | {seconds:.2f} |")
    finally:
        shutil.rmtree(where, ignore_errors=True)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
