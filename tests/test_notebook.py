"""notebooks/explore_sweep.ipynb runs top to bottom against a small sweep store with
histories (written by the real vbi-sweep): it opens the store, plots a curve and a map
and loads one scenario's history."""

import os
import subprocess
import sys
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[1]
SWEEP = Path(sys.executable).with_name("vbi-sweep")


def test_notebook_executes_against_a_small_sweep(tmp_path, monkeypatch):
    store = tmp_path / "smoke.zarr"
    run = subprocess.run(
        [str(SWEEP), "sweep=smoke", "output.histories=true", f"store.path={store}",
         "sweep.progress=false"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600,
    )
    assert run.returncode == 0, run.stderr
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
