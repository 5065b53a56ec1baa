"""notebooks/explore_sweep.ipynb and vbi-report run against a small real sweep store with
histories (written by vbi-sweep): the notebook opens the store, plots a curve and a map
and loads one scenario's history; the report writes its figures and tables."""

import os
import subprocess
import sys
from pathlib import Path

import nbformat
import pandas as pd
import pytest
from nbclient import NotebookClient

from pipelines.report import main as report_main

ROOT = Path(__file__).resolve().parents[1]
SWEEP = Path(sys.executable).with_name("vbi-sweep")


@pytest.fixture(scope="module")
def smoke_store(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("smoke")
    store = tmp / "smoke.zarr"
    run = subprocess.run(
        [str(SWEEP), "sweep=smoke", "output.histories=true", f"store.path={store}",
         "sweep.progress=false", "sweep.axes.controller=[passive,fuzzy]"],
        cwd=tmp, capture_output=True, text=True, timeout=600,
    )
    assert run.returncode == 0, run.stderr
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
    client = NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    # the figures rendered and the history was read
    assert any("image/png" in o.get("data", {}) for o in outputs)
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert "midspan_disp" in text and "pending" in text
    assert os.environ["VBI_STORE"] == str(store)
