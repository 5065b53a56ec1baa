"""Shared fixtures.

``in_process_cluster``: vbi-sweep's ``cluster=local`` (two worker processes, each starting
an interpreter and loading the kernel: seconds on a loaded machine) replaced by one
in-process Dask client (threads) for the tests whose subject is not the cluster but what a
small sweep writes or prints; the cluster itself is tested in tests/test_sweep_cluster.py,
and real worker processes in the sweeps of tests/test_sweep_resume.py,
tests/test_sweep_store.py, tests/test_notebook.py and tests/test_install.py. Other cluster
kinds (``cluster=address``, ...) still go to the real :func:`vbi.sweep.cluster.client_for`.

``_compiled_kernels`` (autouse, once per xdist worker): on a fresh checkout numba compiles the
engine's kernels on first use (minutes each on a loaded 2-core machine) and every process
that needs one before it is cached compiles it again: both xdist workers and the
subprocess sweeps their tests start. Each kernel is compiled once, under a lock file, by
the first worker to reach it (the workers take them in different orders); the other
waits and loads it from numba's cache, and no test starts before all are cached. The
rough-road warm-up runs with the RK4 kernel replaced by a no-op (its peaks are NaN, only
the compile matters), so that the superposition compiles while the other worker compiles
the kernel, instead of after it; so do the seeds as lanes (8 seeds of the same road
kind at one speed).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from pathlib import Path
from unittest import mock

import pytest

#: one tiny run per compiled kernel: the RK4 kernel, the rough-road superposition, the
#: moving-force trains (and the seeds as lanes, below)
WARM_UPS = {
    "kernel": {"bridge": {"length": 10.0}, "solver": {"free_vibration": 0.1}},
    "rough": {"bridge": {"length": 10.0}, "controller": {"kind": "passive"},
              "road": {"kind": "iso8608", "class": "A", "seed": 0, "band": [0.011, 0.2],
                       "approach": 1.0}, "solver": {"free_vibration": 0.1}},
    "force_train": {"bridge": {"length": 10.0}, "vehicle": {"model": "moving_force"},
                    "solver": {"free_vibration": 0.1}},
}
#: the rough warm-up's road at 8 seeds of one speed: the seeds as lanes (vbi.engine.lanes),
#: which any rough test with as many seeds a speed runs
LANE_SEEDS = 8


@contextlib.contextmanager
def _held(path: Path):
    """An exclusive lock on ``path`` across processes (none where fcntl is missing)."""
    try:
        import fcntl
    except ImportError:  # Windows: each worker compiles what it needs, as without this
        yield
        return
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


@pytest.fixture(scope="session", autouse=True)
def _compiled_kernels():
    """Compile (or load from numba's cache) each kernel of WARM_UPS once per machine."""
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    if worker is None:  # one process (-n0, a single test): compile on first use, as ever
        return
    import vbi
    from vbi.config import scenario_from_config
    from vbi.engine import kernel, run_batch

    # the slowest compile (kernel) on one worker, the next three (rough, lanes, force
    # trains) on the other
    names = ["kernel", "rough", "lanes", "force_train"]
    if worker[2:].isdigit() and int(worker[2:]) % 2:
        names = ["rough", "lanes", "force_train", "kernel"]
    # one set of locks per checkout (each has its own numba cache next to its package)
    checkout = hashlib.sha1(str(Path(vbi.__file__).resolve().parent).encode()).hexdigest()[:12]
    where = Path(tempfile.gettempdir())
    for name in names:
        rough = WARM_UPS["rough"]
        batch = ([scenario_from_config({**rough, "road": {**rough["road"], "seed": seed}})
                  for seed in range(LANE_SEEDS)] if name == "lanes"
                 else [scenario_from_config(WARM_UPS[name])])
        skip_kernel = (mock.patch.object(kernel, "integrate_batch", lambda *args: None)
                       if name in ("rough", "lanes") else contextlib.nullcontext())
        with _held(where / f"vbi-tests-compile-{checkout}-{name}.lock"), skip_kernel:
            run_batch(batch)


#: the files that take longest (a fresh clone's run, 2026-12-23: 30-210 s each), run first:
#: ``--dist loadfile`` gives a file to the first free worker in collection order, so a long
#: file left to the end keeps one worker busy while the other idles (94 s of 919 in that run)
LONGEST_FIRST = ("test_control_accuracy.py", "test_sweep_lock.py", "test_notebook.py",
                 "test_unrolled.py", "test_install.py", "test_sweep_cli.py",
                 "test_road_ride.py", "test_engine_reference.py", "test_sweep_resume.py",
                 "test_sweep_cluster.py", "test_sweep_integrity.py", "test_report_figures.py")


def pytest_collection_modifyitems(config, items):
    """Collect the :data:`LONGEST_FIRST` files first (a stable sort: files stay whole and
    the rest keep their order)."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(LONGEST_FIRST)))


@pytest.fixture(scope="session")
def _threaded_client():
    """One in-process Dask client (a scheduler and a worker of two threads) for the session."""
    from distributed import Client

    with Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None,
                scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as client:
        yield client


@pytest.fixture
def in_process_cluster(_threaded_client, monkeypatch):
    """Make ``cluster=local`` use the session's in-process client (not closed after use).

    Parameters
    ----------
    _threaded_client : the session's ``distributed.Client``
    monkeypatch : pytest's, to replace :func:`vbi.sweep.cluster.client_for` for one test
    """
    from vbi.sweep import cluster

    real = cluster.client_for

    @contextlib.contextmanager
    def client_for(cfg):
        if cluster.check(cfg)["kind"] != "local":
            with real(cfg) as client:
                yield client
            return
        yield _threaded_client

    monkeypatch.setattr(cluster, "client_for", client_for)
    return _threaded_client
