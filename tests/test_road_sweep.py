"""A Monte Carlo sweep over rough roads end to end (issue 10): ``speed x seed`` with
``road=iso8608 road.class=C`` through vbi-sweep, then vbi-report.

- 5 speeds x 10 seeds (the 100-seed version with VBI_SLOW=1): the store has the ``seed``
  dimension, every scenario is done and finite;
- the same grid in chunks of 7 and in one chunk of 50 gives bit-identical peaks (same
  seed, same road, whatever the chunk or the worker);
- vbi-report draws the band figures of the body acceleration and of the deck (mid-span)
  acceleration against speed (figures.json, the PNGs), and what they draw is the mean over
  the seeds with the central 95 % band around it (vbi.analysis.band_curve on the store).
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import xarray as xr

from vbi.analysis import band_curve
from vbi.cli import report
from vbi.cli.sweep import main

VARIABLES = ("body_acc_max", "midspan_acc_max")


def sweep_args(n_seeds: int) -> list[str]:
    return ["sweep=smoke", "road=iso8608", "road.class=C",
            "sweep.axes.vehicle.speed=linspace(20,100,5)",
            f"sweep.axes.road.seed=range(0,{n_seeds})", "sweep.axes.bridge.n_modes=[1]",
            "sweep.axes.tmd=[none]", "solver.free_vibration=0.2", "sweep.progress=false"]


def run_and_report(tmp_path, monkeypatch, n_seeds: int) -> None:
    monkeypatch.chdir(tmp_path)
    args = sweep_args(n_seeds)
    assert main([*args, "store.path=results/chunked.zarr", "sweep.chunk_size=7"]) == 0
    assert main([*args, "store.path=results/whole.zarr",
                 f"sweep.chunk_size={5 * n_seeds}"]) == 0
    chunked = xr.open_zarr(tmp_path / "results/chunked.zarr")
    whole = xr.open_zarr(tmp_path / "results/whole.zarr")
    assert chunked.sizes["seed"] == n_seeds
    assert (chunked["status"].values == 1).all()
    for var in VARIABLES:
        got = chunked[var].values
        assert np.isfinite(got).all()
        np.testing.assert_array_equal(got, whole[var].values)
    out = tmp_path / "report"
    assert report.main([str(tmp_path / "results/chunked.zarr"), "--out", str(out), "--var",
                        *VARIABLES]) == 0
    figs = json.loads((out / "figures.json").read_text())
    for var in VARIABLES:
        (name,) = [k for k in figs if k.startswith("band_") and var in k]
        assert f"over the {n_seeds} road seeds" in figs[name]["caption"]
        assert (out / f"{name}.png").stat().st_size > 0
        # what the figure draws: the mean over seeds and the central 95 % band
        curve = band_curve(chunked, var)
        values = chunked[var].values.reshape(5, n_seeds)  # speed x seed (other dims 1)
        np.testing.assert_allclose(np.ravel(curve["mean"].values), values.mean(axis=1),
                                   rtol=1e-12)
        assert (np.ravel(curve["lower"].values) <= values.mean(axis=1)).all()
        assert (np.ravel(curve["upper"].values) >= values.mean(axis=1)).all()


def test_speed_by_seed_sweep_and_band_report(tmp_path, monkeypatch):
    run_and_report(tmp_path, monkeypatch, 10)


@pytest.mark.skipif(not os.environ.get("VBI_SLOW"), reason="100 seeds: set VBI_SLOW=1")
def test_speed_by_hundred_seeds(tmp_path, monkeypatch):
    run_and_report(tmp_path, monkeypatch, 100)
