"""vbi-report draws the TMD envelope (vbi.analysis.tmd.plot_tmd_envelope) where a store has
a ``tmd`` dim with ``none`` and another layout.

Validates, on the synthetic store of tests/test_report.py (the ``paper`` layout is 0.9 x
``none`` everywhere): ``tmd_envelope_<var>.png`` is written and listed; its top panel has
the ``--limit`` line at the given value and one envelope per layout, its bottom panel the
reduction of ``paper`` against ``none``, 10 % at every complete speed; no such figure
without a ``tmd`` dim, and no limit line without ``--limit``.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from test_report import make_store

from vbi.cli.report import _figure_specs, main, make_plan

pytestmark = pytest.mark.filterwarnings(
    "ignore::zarr.errors.UnstableSpecificationWarning", "ignore::zarr.errors.ZarrUserWarning"
)
VAR = "midspan_acc_max"


def _tmd_figure(ds, limits):
    plan = make_plan(ds, [VAR], "speed", False, None, {}, limits)
    specs = {stem: make for stem, make, _ in _figure_specs(ds, plan, VAR)}
    make = specs.get(f"tmd_envelope_{VAR}")
    return None if make is None else make()


def test_report_writes_the_tmd_envelope_with_the_limit(tmp_path):
    store = make_store(tmp_path / "sweep.zarr")
    out = tmp_path / "out"
    assert main([str(store), "--out", str(out), "--var", VAR, "--limit", "0.012"]) == 0
    assert (out / f"tmd_envelope_{VAR}.png").stat().st_size > 5000
    assert f"tmd_envelope_{VAR}.png" in (out / "summary.md").read_text()

    ds = xr.open_zarr(store)
    top, bottom = _tmd_figure(ds, ["0.012"]).axes
    flat = [line for line in top.lines if np.ptp(line.get_ydata()) == 0.0]
    assert [float(line.get_ydata()[0]) for line in flat] == [0.012]
    assert len(top.lines) == 3  # none, paper, the limit
    (reduction,) = [line for line in bottom.lines if line.get_label() == "paper"]
    values = np.asarray(reduction.get_ydata(), dtype=float)
    assert np.isfinite(values).sum() >= 30
    np.testing.assert_allclose(values[np.isfinite(values)], 10.0, rtol=1e-9)


def test_no_tmd_envelope_without_a_tmd_dim_or_limit(tmp_path):
    without = xr.open_zarr(make_store(tmp_path / "a.zarr", dims=("speed", "n_modes")))
    assert _tmd_figure(without, []) is None
    ds = xr.open_zarr(make_store(tmp_path / "b.zarr"))
    top, _ = _tmd_figure(ds, []).axes
    assert len(top.lines) == 2  # the two layouts, no limit line
