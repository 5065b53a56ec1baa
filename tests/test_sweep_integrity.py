"""Integrity of a finished store: each task records the size and hash of every chunk file
it wrote; a resume checks the finished chunks (sizes always, hashes with verify) and the
metadata against the template, recomputes what is damaged and reports it, ending
identical (every variable, every file) to the clean store; before that, open_store and
vbi-report refuse the damaged store in one line naming the file, so they never return a
wrong number (the issue: a deleted daf chunk gave a wrong critical speed, a truncated one a
Zstd traceback, a deleted daf/zarr.json was hidden by the consolidated metadata and then
broke every rerun)."""

from __future__ import annotations

import filecmp
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml
from distributed import Client, LocalCluster

from vbi.analysis.store_reader import StoreError, open_store
from vbi.cli.report import main as report
from vbi.cli.sweep import main as sweep_cli
from vbi.sweep import build_plan, resolved_config, run
from vbi.sweep.plan import file_option_loader

AXES = {"vehicle": {"speed": "linspace(10,200,40)"}, "tmd": ["none", "paper"]}


def config(path):
    return {"sweep": {"axes": AXES, "chunk_size": 10, "progress": False},
            "store": {"path": str(path)}}


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                      scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster, \
            Client(cluster) as c:
        yield c


def sweep(client, path, verify=False):
    cfg = config(path)
    return run(build_plan(cfg, file_option_loader()), client, resolved_config(cfg), verify=verify)


@pytest.fixture(scope="module")
def clean(client, tmp_path_factory):
    path = tmp_path_factory.mktemp("clean") / "s.zarr"
    summary = sweep(client, path)
    assert summary.done == 80 and summary.chunks_run == 8
    return path


@pytest.fixture
def store(clean, tmp_path):
    path = tmp_path / "s.zarr"
    shutil.copytree(clean, path)
    return path


#: the files holding the root attributes, whose creation time and store path (in the
#: config) differ between two runs
ROOT_FILES = ("zarr.json", ".vbi/attributes.json")


def _without_created(path: Path) -> dict:
    meta = json.loads(path.read_text())
    attrs = meta.get("attributes", meta)
    attrs.pop("created")
    attrs["config"] = yaml.safe_load(attrs["config"])
    attrs["config"]["store"].pop("path")
    return meta


def same_tree(a: Path, b: Path) -> None:
    """Every file of a in b with the same bytes, and no others (the root attributes'
    creation time aside)."""
    files = lambda p: sorted(str(f.relative_to(p)) for f in p.rglob("*") if f.is_file())  # noqa: E731
    assert files(a) == files(b)
    _, mismatch, errors = filecmp.cmpfiles(a, b, files(a), shallow=False)
    assert not errors and set(mismatch) <= set(ROOT_FILES), (mismatch, errors)
    for name in ROOT_FILES:
        assert _without_created(a / name) == _without_created(b / name), name
    x, y = xr.open_zarr(a).load(), xr.open_zarr(b).load()
    for name in x.variables:
        np.testing.assert_array_equal(x[name].values, y[name].values, err_msg=name)


def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[:10])


def overwrite_same_size(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[-8:] = bytes(8)
    path.write_bytes(bytes(data))


DAMAGE = {
    "deleted chunk": ("daf/c/0/0", Path.unlink, "daf/c/0/0 is missing"),
    "truncated chunk": ("midspan_disp_max/c/2/1", truncate,
                        "midspan_disp_max/c/2/1 has 10 bytes"),
    "truncated status": ("status/c/1/0", truncate, "status/c/1/0 has 10 bytes"),
    "deleted record": (".vbi/chunks/3.json", Path.unlink, None),
}


@pytest.mark.parametrize("case", list(DAMAGE))
def test_a_damaged_chunk_is_refused_then_recomputed(client, clean, store, tmp_path, case):
    key, damage, reason = DAMAGE[case]
    damage(store / key)
    if reason is not None:  # a chunk without a record is not damage to a reader
        with pytest.raises(StoreError) as err:
            open_store(store)
        assert str(err.value).startswith(f"{store}: damaged chunk ")
        assert reason in str(err.value) and "\n" not in str(err.value)
    summary = sweep(client, store)
    assert summary.chunks_run == 1 and summary.ran == 10, summary
    assert len(summary.repaired) == 1 and summary.repaired[0].startswith("chunk ")
    same_tree(clean, store)
    open_store(store)


def test_a_changed_chunk_of_the_same_size_needs_verify(client, clean, store):
    overwrite_same_size(store / "daf" / "c" / "3" / "0")
    open_store(store, hashes=False)  # sizes cannot see it
    with pytest.raises(StoreError, match=r"daf/c/3/0 differs from what was written \(hash\)"):
        open_store(store)  # small store: "auto" hashes
    assert sweep(client, store).chunks_run == 0  # a resume checks sizes only ...
    summary = sweep(client, store, verify=True)  # ... and hashes with verify
    assert summary.chunks_run == 1 and "differs from what was written" in summary.repaired[0]
    same_tree(clean, store)


def test_deleted_array_metadata_is_rebuilt_not_hidden(client, clean, store):
    (store / "daf" / "zarr.json").unlink()
    with pytest.raises(StoreError, match=r"damaged metadata: daf/zarr.json \(missing\)"):
        open_store(store)
    summary = sweep(client, store)
    assert summary.chunks_run == 0
    assert summary.repaired == ["daf/zarr.json (missing or wrong; rebuilt from the template)"]
    same_tree(clean, store)


def test_corrupt_metadata_and_coordinates_are_rebuilt(client, clean, store):
    (store / "status" / "zarr.json").write_text("{not json")
    (store / "speed" / "c" / "0").write_bytes(b"junk")
    summary = sweep(client, store)
    assert sorted(summary.repaired) == [
        "speed/c/0 (missing or wrong; rebuilt from the template)",
        "status/zarr.json (missing or wrong; rebuilt from the template)"]
    same_tree(clean, store)


def test_vbi_report_refuses_then_reports(client, clean, store, tmp_path, capsys):
    """The issue's case: a deleted daf chunk made vbi-report print a wrong critical speed."""
    (store / "daf" / "c" / "0" / "0").unlink()
    out = tmp_path / "report"
    with pytest.raises(SystemExit) as exit_:
        report([str(store), "--out", str(out)])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err == (f"vbi-report: error: {store}: damaged chunk 0: daf/c/0/0 is missing; rerun "
                   "the vbi-sweep command that wrote it to repair it\n")
    assert not out.exists()
    sweep(client, store)
    assert report([str(store), "--out", str(out)]) == 0
    clean_out = tmp_path / "clean_report"
    assert report([str(clean), "--out", str(clean_out)]) == 0
    assert (out / "critical_speeds.csv").read_text() == \
        (clean_out / "critical_speeds.csv").read_text()


def test_the_command_line_reports_what_it_repaired(clean, tmp_path, capsys, monkeypatch,
                                                    in_process_cluster):
    monkeypatch.chdir(tmp_path)
    store = tmp_path / "s.zarr"
    shutil.copytree(clean, store)
    (store / "daf" / "c" / "1" / "1").unlink()
    overwrite_same_size(store / "daf" / "c" / "2" / "0")
    args = ["sweep.axes.vehicle.speed=linspace(10,200,40)", "sweep.axes.tmd=[none,paper]",
            "~sweep.axes.bridge", "~sweep.axes.controller", "sweep.chunk_size=10",
            "sweep.progress=false", "store.path=s.zarr", "cluster.n_workers=1", "--verify"]
    assert sweep_cli(args) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == ["vbi-sweep: damaged: chunk 3 (daf/c/1/1 is missing; recomputed)",
                   "vbi-sweep: damaged: chunk 4 (daf/c/2/0 differs from what was written "
                   "(hash); recomputed)"]
    same_tree(clean, store)
