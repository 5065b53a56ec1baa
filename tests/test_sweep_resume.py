"""Resume and overwrite: rerunning on an existing store skips finished chunks and ends
identical (array for array) to an uninterrupted run, also after `kill -9` of a real
`vbi-sweep` process mid-run (its LocalCluster workers die with it); a changed grid or
physics is refused with a one-line message that names what differs, leaving the store
untouched; store.mode=overwrite replaces it; cluster/chunk settings are not part of the
fingerprint."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
import xarray as xr
import zarr
from distributed import Client, LocalCluster

from vbi.cli.sweep import main as sweep_main
from vbi.errors import ConfigError
from vbi.sweep import build_plan, resolved_config, run
from vbi.sweep.plan import file_option_loader

LOAD = file_option_loader()
AXES = {"vehicle": {"speed": "linspace(20,200,9)"}, "bridge": {"n_modes": [1, 2]},
        "tmd": ["none", "paper"]}
SWEEP = Path(sys.executable).with_name("vbi-sweep")


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as c:
        yield c


def config(path, axes=AXES, chunk_size=3, mode="resume", **sections):
    return {**sections, "sweep": {"axes": axes, "chunk_size": chunk_size, "progress": False},
            "store": {"path": str(path), "mode": mode}}


def sweep(client, cfg):
    return run(build_plan(cfg, LOAD), client, resolved_config(cfg))


def assert_same_store(a, b):
    x, y = xr.open_zarr(a, consolidated=True).load(), xr.open_zarr(b, consolidated=True).load()
    assert set(x.variables) == set(y.variables)
    for name in x.variables:
        np.testing.assert_array_equal(x[name].values, y[name].values, err_msg=name)
    assert x.attrs["fingerprint"] == y.attrs["fingerprint"]


def snapshot(path):
    return {p: (p.stat().st_mtime_ns, p.stat().st_size) for p in Path(path).rglob("*")}


@pytest.fixture(scope="module")
def reference(client, tmp_path_factory):
    path = tmp_path_factory.mktemp("ref") / "ref.zarr"
    summary = sweep(client, config(path))
    assert summary.done == 36 and summary.pending == 0
    return path


def test_resume_rewrites_only_pending_chunks(client, reference, tmp_path):
    path = tmp_path / "partial.zarr"
    sweep(client, config(path))
    group = zarr.open_group(str(path), mode="r+")
    group["status"][3:6, 1, 0] = 0          # one chunk lost its status ...
    group["daf"][3:6, 1, 0] = -1.0          # ... and holds garbage
    group["status"][6:9, 0, 1] = [1, 0, 1]  # a chunk that was half written
    group["midspan_acc_max"][6:9, 0, 1] = 123.0
    summary = sweep(client, config(path))
    assert summary.chunks_run == 2 and summary.ran == 6
    assert summary.chunks_skipped == 10 and summary.done == 36
    assert_same_store(path, reference)


def test_rerun_of_a_finished_store_does_nothing(client, reference):
    before = snapshot(reference)
    summary = sweep(client, config(reference))
    assert summary.chunks_run == 0 and summary.done == 36
    assert snapshot(reference) == before


def test_settings_outside_the_fingerprint_still_resume(client, reference):
    summary = sweep(client, {**config(reference, chunk_size=50), "cluster": {"kind": "local"}})
    assert summary.chunks_run == 0 and summary.done == 36


@pytest.mark.parametrize(("change", "message"), [
    ({"axes": {**AXES, "vehicle": {"speed": [60.0, 90.0]}}},
     "sweep.axes.vehicle.speed: linspace(20,200,9) -> [60, 90]"),
    ({"axes": {**AXES, "tmd": ["none"]}}, "sweep.axes.tmd: [none, paper] -> [none]"),
    ({"bridge": {"damping": 2000.0}}, "bridge.damping: 1750.0 -> 2000.0"),
    ({"output": {"histories": True}}, "output.histories: False -> True"),
])
def test_a_different_sweep_is_refused_and_the_store_untouched(reference, change, message):
    axes = change.pop("axes", AXES)
    cfg = config(reference, axes=axes, **change)
    before = snapshot(reference)
    with pytest.raises(ConfigError) as err:
        from vbi.sweep import prepare_store

        prepare_store(build_plan(cfg, LOAD))
    assert err.value.key == "store.path"
    assert message in str(err.value) and "store.mode=overwrite" in str(err.value)
    assert "\n" not in str(err.value)
    assert snapshot(reference) == before


def test_overwrite_replaces_the_store(client, reference, tmp_path):
    path = tmp_path / "over.zarr"
    sweep(client, config(path, axes={"vehicle": {"speed": [60.0, 90.0]}}))
    summary = sweep(client, config(path, mode="overwrite"))
    assert summary.done == 36
    assert_same_store(path, reference)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_a_foreign_directory_is_never_replaced(client, tmp_path):
    path = tmp_path / "notes"
    path.mkdir()
    (path / "keep.txt").write_text("mine")
    for mode in ("resume", "overwrite"):
        with pytest.raises(ConfigError, match=r"store\.path"):
            sweep(client, config(path, mode=mode))
    assert (path / "keep.txt").read_text() == "mine"


# -- kill -9 of a real vbi-sweep ---------------------------------------------------------
def _status(path):
    try:
        return zarr.open_group(str(path), mode="r")["status"][...]
    except Exception:
        return None


def test_kill_9_mid_run_then_resume_equals_uninterrupted(client, tmp_path, capsys):
    axes = "sweep.axes.vehicle.speed='linspace(10,200,24)'"
    args = [str(SWEEP), "sweep=smoke", axes, "sweep.axes.bridge.n_modes=[1,8]",
            "sweep.axes.tmd=[none]", "sweep.chunk_size=1", "sweep.progress=false"]
    killed = tmp_path / "killed.zarr"
    proc = subprocess.Popen([*args, f"store.path={killed}"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    status = None
    while time.monotonic() < deadline:
        status = _status(killed)
        if status is not None and 4 <= np.count_nonzero(status) < status.size // 2:
            break
        if proc.poll() is not None:
            pytest.fail(f"vbi-sweep ended before it could be killed: {proc.communicate()}")
        time.sleep(0.02)
    children = psutil.Process(proc.pid).children(recursive=True)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    _, alive = psutil.wait_procs(children, timeout=20)
    assert not alive, "LocalCluster workers outlived the killed vbi-sweep"
    status = _status(killed)
    assert 0 < np.count_nonzero(status) < status.size, "not killed mid-run"

    # the rerun: the same command, through vbi-sweep's main() in this process (the kill is
    # what needs a real process; the resume is the same code either way)
    assert sweep_main([*args[1:], f"store.path={killed}"]) == 0
    out = capsys.readouterr().out
    assert "already done" in out and "0 pending" in out
    assert (_status(killed) == 1).all()

    fresh = tmp_path / "fresh.zarr"
    cfg = config(fresh, axes={"vehicle": {"speed": "linspace(10,200,24)"},
                              "bridge": {"n_modes": [1, 8]}, "tmd": ["none"]}, chunk_size=1)
    cfg["sweep"]["axes"]["controller"] = ["passive"]
    sweep(client, cfg)
    assert_same_store(killed, fresh)
