"""Stores at fsspec URLs (issue 12, item 4), without an object store (tests/test_s3.py has
S3 on a moto server):

- `store.path=memory://x.zarr` with the command line's worker processes, an unknown or a
  chained protocol, and a bucket without a key are refused in one line (exit 2) before any
  work, writing nothing (they used to create a local folder `memory:` / `s3:`);
- `store.path=file:///abs/x.zarr` writes the store at /abs/x.zarr and `vbi-report
  file:///abs/x.zarr` reports it (it said "no such file");
- a `memory://` store with an in-process client: a run interrupted after two chunks, then
  rerun, equals a local run array for array; its lock refuses a second writer; a deleted
  chunk is refused by `open_store` in one line naming it and recomputed by a rerun;
- an object-store template copy cut short (as `store.write_template` leaves it on a kill:
  the attributes' copy there, the root `zarr.json` and some arrays' metadata not yet) is
  completed by the next run, which then equals the local run.
"""

from __future__ import annotations

import fsspec
import numpy as np
import pytest
import xarray as xr
from distributed import Client

from vbi.analysis import open_store
from vbi.analysis.store_reader import StoreError
from vbi.sweep import build_plan, resolved_config, run
from vbi.sweep.lock import StoreLock, StoreLocked
from vbi.sweep.plan import file_option_loader

AXES = {"vehicle": {"speed": "linspace(20,200,6)"}, "tmd": ["none", "paper"]}


def _config(path):
    return {"sweep": {"axes": AXES, "chunk_size": 2, "progress": False},
            "store": {"path": str(path)}}


def _sweep(path, client, on_chunk=None):
    config = _config(path)
    return run(build_plan(config, file_option_loader()), client, resolved_config(config),
               on_chunk=on_chunk)


@pytest.fixture(scope="module")
def client():
    with _in_process(2) as c:
        yield c


def _in_process(threads):
    return Client(processes=False, n_workers=1, threads_per_worker=threads,
                  dashboard_address="127.0.0.1:0")


@pytest.fixture(scope="module")
def reference(client, tmp_path_factory):
    path = tmp_path_factory.mktemp("ref") / "ref.zarr"
    assert _sweep(path, client).pending == 0
    return path


@pytest.mark.parametrize(("url", "reason"), [
    ("memory://x.zarr", "memory:// lives in one process"),
    ("ftp://host/x.zarr", "protocol ftp:// is not supported"),
    ("simplecache::s3://bucket/x.zarr", "chained fsspec URLs are not supported"),
    ("s3://bucket", "give a key inside the bucket"),
])
def test_urls_that_cannot_be_handled_are_refused_before_any_work(url, reason, tmp_path,
                                                                 monkeypatch, capsys):
    from vbi.cli.sweep import main

    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(["sweep=smoke", f"store.path={url}"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2
    assert err.startswith(f"vbi-sweep: error: store.path='{url}': {reason}"), err
    assert err.count("\n") == 1, err
    assert list(tmp_path.iterdir()) == []  # no folder named memory: / ftp: / s3:


def test_file_url_store_and_report(client, reference, tmp_path, capsys):
    from vbi.cli.report import main as report

    target = tmp_path / "f.zarr"
    summary = _sweep(f"file://{target}", client)
    assert summary.pending == 0 and target.is_dir()
    assert not (tmp_path / "file:").exists()
    out = tmp_path / "report"
    assert report([f"file://{target}", "--out", str(out)]) == 0
    assert (out / "summary.md").is_file()
    theirs = xr.open_zarr(reference)
    np.testing.assert_array_equal(xr.open_zarr(target)["daf"].values, theirs["daf"].values)


class Interrupt(Exception):
    """Stands for a driver killed after some chunks."""


def test_memory_store_resumes_locks_and_checks_like_a_local_one(client, reference):
    url = "memory://vbi-tests/m.zarr"
    fs = fsspec.filesystem("memory")
    done = []

    def stop_after_two(chunk):
        done.append(chunk)
        if len(done) == 2:
            raise Interrupt

    # a driver stopped after two chunks: its client goes with it, cancelling the rest
    with pytest.raises(Interrupt), _in_process(1) as first:
        _sweep(url, first, on_chunk=stop_after_two)
    assert not fs.exists("/vbi-tests/.m.zarr.lock")  # released on the way out
    with StoreLock(url), pytest.raises(StoreLocked, match="locked by another sweep"):
        StoreLock(url).acquire()

    summary = _sweep(url, client)
    assert summary.pending == 0 and summary.chunks_skipped >= 2 and summary.chunks_run >= 1
    theirs = xr.open_zarr(reference)
    ours = open_store(url, hashes=True)
    for name in theirs.data_vars:
        np.testing.assert_array_equal(ours[name].values, theirs[name].values, err_msg=name)

    fs.rm("/vbi-tests/m.zarr/daf/c/0/0")
    with pytest.raises(StoreError, match=r"damaged chunk 0: daf/c/0/0 is missing"):
        open_store(url)
    again = _sweep(url, client)
    assert again.chunks_run == 1 and any("daf/c/0/0 is missing" in r for r in again.repaired)
    np.testing.assert_array_equal(open_store(url)["daf"].values, theirs["daf"].values)


def test_an_interrupted_template_copy_is_completed_by_the_next_run(client, reference):
    url, root = "memory://vbi-tests/t.zarr", "/vbi-tests/t.zarr"
    fs = fsspec.filesystem("memory")
    config = _config(url)
    plan = build_plan(config, file_option_loader())
    from vbi.sweep import store

    ds, encoding = store.template(plan.grid, store.root_attributes(resolved_config(config),
                                                                   plan.spec()))
    store.write_template(url, ds, encoding)
    for key in ("zarr.json", "daf/zarr.json", "status/zarr.json"):  # not copied yet
        fs.rm(f"{root}/{key}")
    summary = _sweep(url, client)
    assert summary.pending == 0 and summary.chunks_skipped == 0
    assert {"zarr.json (missing or wrong; rebuilt from the template)",
            "daf/zarr.json (missing or wrong; rebuilt from the template)"} <= set(
        summary.repaired)
    theirs = xr.open_zarr(reference)
    ours = open_store(url, hashes=True)
    for name in theirs.data_vars:
        np.testing.assert_array_equal(ours[name].values, theirs[name].values, err_msg=name)
