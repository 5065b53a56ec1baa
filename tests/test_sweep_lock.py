"""One writer per store (vbi.sweep.lock): two sweeps that reach the lock of one new store
within 0.2 s (different physics, the issue's race) end, 20 times out of 20, with a store
equal array for array to one sweep's clean run and the other refused in one line naming the
owner; a lock whose owner is dead on this host, or silent for too long on another host, or that
was never completely written, is taken over; a live owner's is not; a kill during the
template write leaves nothing behind once the next sweep holds the lock, and an overwrite
killed between its two renames gets its old store back.

The race is real: each sweep process starts its client and plans first, then both are let go
0-0.2 s apart (the issue started whole commands within 0.2 s; aligning the moment they reach
the lock makes the window exact), and the test asserts that in most trials the loser was
refused by the lock itself (the winner still held it), not by the finished store's
fingerprint."""

from __future__ import annotations

import json
import multiprocessing
import os
import random
import socket
import subprocess
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from vbi.sweep import lock
from vbi.sweep.lock import StoreLock, StoreLocked, read_owner

#: 2 chunks (a sweep without a lock could interleave them with the other sweep's), small
#: enough that a sweep holds its lock for a few tenths of a second
AXES = {"vehicle": {"speed": "linspace(10,200,40)"}}
CHUNK = 20
#: the ways the loser is refused: by the lock (naming the owner, or, when the owner has
#: created the lock file but not yet written it, "a sweep that is starting"), or, when the
#: winner had already finished, by the store's fingerprint
BY_LOCK = ("is locked by another sweep (host ", "is locked by another sweep (a sweep that is starting)")
BY_FINGERPRINT = "holds a different sweep"


def config(path, **physics):
    return {**physics, "sweep": {"axes": AXES, "chunk_size": CHUNK, "progress": False},
            "store": {"path": str(path)}}


def _sweep(path, physics, out, go):
    """A whole sweep in a child process: plan and client first, then (once ``go`` is set)
    lock, template, tasks (threaded client)."""
    from distributed import Client

    from vbi.errors import ConfigError
    from vbi.sweep import build_plan, resolved_config, run
    from vbi.sweep.plan import file_option_loader

    try:
        cfg = config(path, **physics)
        plan = build_plan(cfg, file_option_loader())
        with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None,
                    scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as client:
            out.send(("ready", None))
            if not go.wait(600):
                raise TimeoutError("never let go")
            summary = run(plan, client, resolved_config(cfg))
        out.send(("done", summary.done))
    except ConfigError as exc:
        out.send(("refused", str(exc)))
    except BaseException as exc:  # reported to the test, which fails on it
        out.send(("error", f"{type(exc).__name__}: {exc}"))


def _context():
    """Processes forked from a clean server with vbi and the kernel loaded: quick to start,
    and free of this process's threads (zarr's event loop, earlier tests' clusters)."""
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["vbi.sweep.preload", "distributed", "test_sweep_lock"])
    return ctx


class Sweep:
    """A sweep in a child process, ready (client up, plan built) when the constructor
    returns; :meth:`go` lets it lock and run, :meth:`finish` waits for its result."""

    def __init__(self, path, physics):
        ctx = _context()
        self.pipe, there = ctx.Pipe(duplex=False)
        self._go = ctx.Event()
        self.proc = ctx.Process(target=_sweep, args=(path, physics, there, self._go))
        self.proc.start()
        there.close()

    def ready(self):
        # generous: after a kernel change the forkserver compiles it first (a minute or more)
        answer = self.pipe.recv() if self.pipe.poll(600) else ("error", "not ready in 600 s")
        assert answer[0] == "ready", answer

    def go(self):
        self._go.set()

    def finish(self):
        result = self.pipe.recv() if self.pipe.poll(600) else ("error", "no answer in 600 s")
        self.proc.join(30)
        return result


def load(path):
    return xr.open_zarr(path, consolidated=True).load()


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    """The two sweeps, each run alone."""
    root = tmp_path_factory.mktemp("reference")
    out = {}
    for name, physics in (("a", {}), ("b", {"bridge": {"damping": 2000.0}})):
        sweep = Sweep(root / f"{name}.zarr", physics)
        sweep.ready()
        sweep.go()
        result = sweep.finish()
        assert result[0] == "done", result
        out[name] = load(root / f"{name}.zarr")
    assert not np.array_equal(out["a"]["daf"].values, out["b"]["daf"].values)
    return out


def test_concurrent_sweeps_never_mix(references, tmp_path):
    rng = random.Random(15)
    winners = {"a": 0, "b": 0}
    by_lock = 0
    for trial in range(20):
        path = tmp_path / f"race{trial}.zarr"
        order = [("a", {}), ("b", {"bridge": {"damping": 2000.0}})]
        rng.shuffle(order)
        first, second = (Sweep(path, physics) for _, physics in order)
        first.ready()
        second.ready()
        first.go()
        time.sleep(rng.uniform(0.0, 0.2))
        second.go()
        results = {order[0][0]: first.finish(), order[1][0]: second.finish()}
        kinds = sorted(r[0] for r in results.values())
        assert kinds == ["done", "refused"], results
        winner = next(k for k, r in results.items() if r[0] == "done")
        loser = results["b" if winner == "a" else "a"][1]
        assert any(m in loser for m in BY_LOCK) or BY_FINGERPRINT in loser, loser
        by_lock += any(m in loser for m in BY_LOCK)
        store, reference = load(path), references[winner]
        for name in reference.variables:
            np.testing.assert_array_equal(store[name].values, reference[name].values,
                                          err_msg=f"trial {trial}: {name}")
        assert store.attrs["fingerprint"] == reference.attrs["fingerprint"]
        assert not lock.lock_path(path).exists()
        winners[winner] += 1
    assert sum(winners.values()) == 20
    # a race, not two sweeps one after the other: mostly the loser met the winner's lock
    print(f"{by_lock} of 20 losers met the lock")
    assert by_lock >= 15, f"only {by_lock} of 20 losers met the lock"


def test_a_live_lock_is_refused_naming_its_owner(tmp_path):
    store = tmp_path / "s.zarr"
    with StoreLock(store) as held:
        owner = read_owner(lock.lock_path(store))
        assert owner == held.owner and owner.pid == os.getpid()
        with pytest.raises(StoreLocked) as err:
            StoreLock(store).acquire()
        message = str(err.value)
        assert message.startswith(f"store.path='{store}': is locked by another sweep (host "
                                  f"{socket.gethostname()}, pid {os.getpid()}, since ")
        assert "\n" not in message
    assert not lock.lock_path(store).exists()
    StoreLock(store).acquire().release()  # free again


def _write_lock(store, **changes):
    owner = replace(lock._me(), **changes)
    path = lock.lock_path(store)
    path.write_text(json.dumps(asdict(owner)))
    return owner, path


def test_a_dead_owner_on_this_host_is_taken_over(tmp_path):
    store = tmp_path / "s.zarr"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    _write_lock(store, pid=dead.pid)
    held = StoreLock(store).acquire()
    try:
        assert held.taken_over == f"pid {dead.pid} is gone"
        assert read_owner(lock.lock_path(store)).pid == os.getpid()
    finally:
        held.release()


def test_a_reused_pid_is_taken_over(tmp_path):
    store = tmp_path / "s.zarr"
    _write_lock(store, process_start=1.0)  # this pid, but a process that started in 1970
    with StoreLock(store) as held:
        assert held.taken_over == f"pid {os.getpid()} is gone"


def test_another_hosts_lock_is_stale_after_its_heartbeat_age(tmp_path):
    store = tmp_path / "s.zarr"
    _, path = _write_lock(store, host="elsewhere", pid=1)
    with pytest.raises(StoreLocked, match="host elsewhere, pid 1"):
        StoreLock(store, stale_after=60).acquire()
    old = time.time() - 120
    os.utime(path, (old, old))
    with StoreLock(store, stale_after=60) as held:
        assert held.taken_over.startswith("no heartbeat from elsewhere for 1")


def test_the_heartbeat_refreshes_the_lock(tmp_path):
    store = tmp_path / "s.zarr"
    with StoreLock(store, heartbeat=0.05) as held:
        old = time.time() - 500
        os.utime(held.path, (old, old))
        time.sleep(0.3)
        assert time.time() - held.path.stat().st_mtime < 5


def test_an_unreadable_lock_is_taken_over_once_old(tmp_path):
    store = tmp_path / "s.zarr"
    path = lock.lock_path(store)
    path.write_text('{"host": ')  # an owner killed while writing it
    with pytest.raises(StoreLocked, match="a sweep that is starting"):
        StoreLock(store).acquire()
    old = time.time() - 2 * lock.PARTIAL_AGE
    os.utime(path, (old, old))
    with StoreLock(store) as held:
        assert held.taken_over.startswith("unreadable")


def test_a_dead_writers_temporary_template_is_removed(tmp_path):
    store = tmp_path / "s.zarr"
    leftover = tmp_path / ".s.zarr.tmp-999999"
    (leftover / "daf").mkdir(parents=True)
    with StoreLock(store):
        assert not leftover.exists()


def test_an_overwrite_killed_between_its_renames_gets_its_store_back(tmp_path):
    store = tmp_path / "s.zarr"
    old = tmp_path / ".s.zarr.old-999999"
    old.mkdir()
    (old / "zarr.json").write_text("{}")
    with StoreLock(store) as held:
        assert held.restored == old
        assert (store / "zarr.json").read_text() == "{}" and not old.exists()


def test_a_lock_without_a_store_leaves_no_directories(tmp_path):
    store = tmp_path / "new" / "deeper" / "s.zarr"
    with StoreLock(store):
        assert lock.lock_path(store).exists()
    assert not (tmp_path / "new").exists()  # released with no store written: removed
    assert Path(tmp_path).exists()
