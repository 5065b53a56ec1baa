"""notebooks/explore_sweep.ipynb and vbi-report run against a small real sweep store with
histories (written by vbi-sweep): the notebook, executed from its own folder, opens the
store with plain xarray first (open_zarr, .sel, .plot), then with the vbi helpers, and
plots one scenario's history; it finds the store through VBI_STORE or the repository
root (vbi.analysis.locate); the report writes its figures and tables."""

import os
from pathlib import Path

import nbformat
import pandas as pd
import pytest
from nbclient import NotebookClient

from vbi.analysis.locate import default_store
from vbi.cli.report import main as report_main
from vbi.cli.sweep import main as sweep_main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def smoke_store(tmp_path_factory):
    """A small real store with histories, written by vbi-sweep's own code (in this process:
    the test is about the store and what reads it, not about the process boundary)."""
    tmp = tmp_path_factory.mktemp("smoke")
    store = tmp / "smoke.zarr"
    assert sweep_main(["sweep=smoke", "output.histories=true", f"store.path={store}",
                       "sweep.progress=false", "sweep.axes.controller=[passive,fuzzy]"]) == 0
    return store


def test_report_on_a_real_sweep(smoke_store, tmp_path):
    out = tmp_path / "report"
    assert report_main([str(smoke_store), "--out", str(out)]) == 0
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert "curves_daf.png" in pngs
    assert any(p.startswith("reduction_") and "fuzzy_vs_passive" in p for p in pngs)
    table = pd.read_csv(out / "critical_speeds.csv")
    assert set(table["controller"]) == {"passive", "fuzzy"}
    assert "## Critical speeds" in (out / "summary.md").read_text()


def test_notebook_executes_against_a_small_sweep(smoke_store, tmp_path, monkeypatch):
    store = smoke_store
    nb = nbformat.read(ROOT / "notebooks" / "explore_sweep.ipynb", as_version=4)
    monkeypatch.setenv("VBI_STORE", str(store))
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the notebook uses the inline backend
    # executed from its own folder, as CI and a user opening it in Jupyter do
    client = NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(ROOT / "notebooks")}})
    client.execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    outputs = [o for c in code for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    # plain xarray comes first: open_zarr, .sel and .plot before any vbi.analysis helper
    first_helper = next(i for i, c in enumerate(code) if "from vbi.analysis import" in c.source)
    plain = "".join(c.source for c in code[:first_helper])
    assert "xr.open_zarr(store)" in plain and ".sel(" in plain and ".plot" in plain
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 5  # xarray line plot, curves, map, convergence, history
    assert "image/png" in code[-1].outputs[-1]["data"]  # the history is plotted
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert "pending" in text and "history at" in text and "(stored)" in text
    assert os.environ["VBI_STORE"] == str(store)


def test_default_store_is_found_from_the_root_or_a_subfolder(tmp_path, monkeypatch):
    monkeypatch.delenv("VBI_STORE", raising=False)
    assert default_store(ROOT / "notebooks") == ROOT / "results" / "sweep.zarr"
    assert default_store(ROOT) == ROOT / "results" / "sweep.zarr"
    assert default_store(tmp_path) == tmp_path / "results" / "sweep.zarr"  # not a checkout
    monkeypatch.setenv("VBI_STORE", str(tmp_path / "x.zarr"))
    assert default_store(ROOT / "notebooks") == tmp_path / "x.zarr"
