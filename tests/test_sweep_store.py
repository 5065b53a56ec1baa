"""The sweep store written through a real LocalCluster (2 worker processes): it opens with
xarray.open_zarr (consolidated), dims/variables/attrs follow DESIGN.md, every variable has
units and long_name, chunks follow the plan, the numbers equal vbi.simulate scenario by
scenario, a non-finite scenario is marked failed with NaN peaks while the others finish,
and opt-in histories sit on a common time axis in one-scenario chunks."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
import xarray as xr
import yaml
import zarr
from distributed import Client, LocalCluster

import vbi
from vbi.results import HISTORIES, PEAKS
from vbi.sweep import build_plan, resolved_config, run
from vbi.sweep.plan import file_option_loader

LOAD = file_option_loader()


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as c:
        yield c


def sweep(path, client, axes, chunk_size=2000, **sections):
    config = {**sections, "sweep": {"axes": axes, "chunk_size": chunk_size, "progress": False},
              "store": {"path": str(path)}}
    plan = build_plan(config, LOAD)
    summary = run(plan, client, resolved_config(config))
    return summary, xr.open_zarr(path, consolidated=True), plan


def point_config(grid, index):
    return grid.point_config(index)


@pytest.fixture(scope="module")
def smoke(client, tmp_path_factory):
    path = tmp_path_factory.mktemp("store") / "smoke.zarr"
    axes = {"vehicle": {"speed": "linspace(20,200,7)"}, "bridge": {"n_modes": [1, 2]},
            "tmd": ["none", "paper"], "controller": ["passive", "skyhook"]}
    return sweep(path, client, axes, chunk_size=3)


def test_store_layout(smoke):
    summary, ds, _ = smoke
    assert summary.done == summary.scenarios == 7 * 2 * 2 * 2
    assert summary.failed == summary.pending == 0
    # the tasks' own seconds: positive, and no more than two one-thread workers can give
    assert 0 < summary.busy <= 2 * summary.wall
    assert ds["status"].dims == ("speed", "n_modes", "tmd", "controller")
    assert ds.sizes["mode"] == 2 and ds.sizes["tmd_index"] == 3
    assert ds["mode"].values.tolist() == [1, 2]
    assert ds["tmd"].values.tolist() == ["none", "paper"]
    assert ds["speed"].values == pytest.approx(np.linspace(20, 200, 7))
    for name in PEAKS:
        assert ds[name].dims == ds["status"].dims
    assert ds["tmd_stroke_max"].dims == (*ds["status"].dims, "tmd_index")
    assert ds["frequency"].dims == ("mode",)
    assert set(ds["critical_speed_paper"].dims) == {"mode"}
    assert ds["tmd_span_fraction"].dims == ("tmd", "tmd_index")
    np.testing.assert_array_equal(ds["tmd_span_fraction"].sel(tmd="paper"), [0.25, 0.5, 0.75])
    assert np.isnan(ds["tmd_span_fraction"].sel(tmd="none")).all()
    assert (ds["status"].values == 1).all()


def test_every_variable_has_units_and_long_name(smoke):
    _, ds, _ = smoke
    for name, var in ds.variables.items():
        assert "units" in var.attrs and var.attrs.get("long_name"), name


def test_status_flags_and_fill_values(smoke):
    _, ds, plan = smoke
    attrs = ds["status"].attrs
    assert list(attrs["flag_values"]) == [0, 1, 2]
    assert attrs["flag_meanings"] == "pending done failed"
    assert ds["status"].dtype == np.int8
    group = zarr.open_group(plan.store["path"], mode="r")
    assert group["status"].fill_value == 0
    assert np.isnan(group["daf"].fill_value) and np.isnan(group["tmd_stroke_max"].fill_value)


def test_chunks_follow_the_plan(smoke):
    _, ds, plan = smoke
    assert plan.grid.chunks == (3, 1, 1, 1)
    assert ds["daf"].encoding["chunks"] == (3, 1, 1, 1)
    assert ds["status"].encoding["chunks"] == (3, 1, 1, 1)
    assert ds["tmd_stroke_max"].encoding["chunks"] == (3, 1, 1, 1, 3)


def test_root_attributes(smoke):
    _, ds, _ = smoke
    config = yaml.safe_load(ds.attrs["config"])
    assert config["bridge"]["length"] == 100.0 and "sweep" in config
    assert ds.attrs["vbi_version"] == vbi.__version__
    assert len(ds.attrs["fingerprint"]) == 16
    assert json.loads(ds.attrs["sweep_spec"])["axes"]["vehicle.speed"]["dim"] == "speed"


def test_values_equal_simulate_point_by_point(smoke):
    _, ds, plan = smoke
    ds, grid = ds.load(), plan.grid
    for index in itertools.product(*(range(n) for n in grid.shape)):
        one = vbi.simulate(point_config(grid, index))
        at = dict(zip(grid.dims, index, strict=True))
        for name in PEAKS:
            np.testing.assert_array_equal(ds[name][at].values, one[name].values, err_msg=name)
        stroke = ds["tmd_stroke_max"][at].values
        np.testing.assert_array_equal(stroke[: one.sizes["tmd_index"]], one["tmd_stroke_max"])
        assert np.isnan(stroke[one.sizes["tmd_index"]:]).all()
    n2 = vbi.simulate({"bridge": {"n_modes": 2}})
    np.testing.assert_allclose(ds["frequency"].values, n2["frequency"].values, rtol=1e-15)
    np.testing.assert_allclose(ds["critical_speed_resonance"].values,
                               n2["critical_speed_resonance"].values, rtol=1e-15)


def test_non_finite_scenarios_are_failed_and_the_rest_finish(client, tmp_path):
    axes = {"vehicle": {"speed": [60.0, 90.0, 120.0], "mass": [2172.0, 1.0e308]}}
    summary, ds, _ = sweep(tmp_path / "fail.zarr", client, axes, chunk_size=6)
    assert (summary.done, summary.failed, summary.pending) == (3, 3, 0)
    status = ds["status"].values
    assert (status[:, 0] == 1).all() and (status[:, 1] == 2).all()
    assert np.isnan(ds["daf"].values[:, 1]).all() and np.isfinite(ds["daf"].values[:, 0]).all()
    assert "failed" in summary.lines()[0] and "3 failed" in summary.lines()[0]


def test_histories_on_a_common_time_axis(client, tmp_path):
    axes = {"vehicle": {"speed": [50.0, 100.0]}, "tmd": ["none", "single_midspan"]}
    _, ds, plan = sweep(tmp_path / "hist.zarr", client, axes,
                              output={"histories": True})
    grid = plan.grid
    t = ds["time"].values
    assert t[0] == 0.0 and np.allclose(np.diff(t), grid.time_step)
    for name in HISTORIES:
        assert name in ds and ds[name].attrs["units"]
    assert ds["tmd_disp"].dims == ("speed", "tmd", "tmd_index", "time")
    assert ds["midspan_disp"].encoding["chunks"] == (1, 1, grid.n_time)
    assert ds["midspan_disp"].encoding["shards"] == (*grid.chunks, grid.n_time)
    for i, j in itertools.product(range(2), range(2)):
        one = vbi.simulate({**point_config(grid, (i, j)), "output": {"histories": True}})
        tb = one["time"].values
        got = ds["midspan_disp"].isel(speed=i, tmd=j).values
        np.testing.assert_array_equal(got, np.interp(t, tb, one["midspan_disp"].values,
                                                     right=np.nan))
        assert np.isnan(got[t > tb[-1] + 1e-12]).all()
        assert np.isfinite(got[t <= tb[-1] - 1e-9]).all()
    fast = ds["midspan_disp"].isel(speed=1, tmd=0).values
    assert np.isnan(fast).sum() > 0  # the faster crossing ends before the slowest one


def test_span_fraction_sweep_of_one_tmd(client, tmp_path):
    axes = {"tmd": {"devices": {"0": {"span_fraction": "linspace(0.1,0.9,5)"}}},
            "vehicle": {"speed": [90.0]}}
    summary, ds, _ = sweep(tmp_path / "place.zarr", client, axes, tmd=LOAD("tmd", "single_midspan"))
    assert summary.done == 5 and ds["daf"].dims == ("span_fraction", "speed")
    assert ds["span_fraction"].attrs["config_path"] == "tmd.devices.0.span_fraction"
    np.testing.assert_allclose(ds["tmd_span_fraction"].values[:, 0], np.linspace(0.1, 0.9, 5))
    one = vbi.simulate({"tmd": {**LOAD("tmd", "single_midspan"),
                                "devices": [{**LOAD("tmd", "single_midspan")["devices"][0],
                                             "span_fraction": 0.3}]}})
    # linspace gives 0.30000000000000004, not 0.3: equal to rounding, not bit for bit
    np.testing.assert_allclose(float(ds["daf"].isel(span_fraction=1, speed=0)),
                               float(one["daf"]), rtol=1e-12)


def test_modal_variables_follow_swept_bridge_dims(client, tmp_path):
    axes = {"bridge": {"length": [50.0, 100.0], "n_modes": [1, 3]}, "vehicle": {"speed": [80.0]}}
    _, ds, _ = sweep(tmp_path / "modal.zarr", client, axes)
    assert ds["frequency"].dims == ("length", "mode") and ds.sizes["mode"] == 3
    f50 = vbi.simulate({"bridge": {"length": 50.0, "n_modes": 3}})["frequency"].values
    np.testing.assert_allclose(ds["frequency"].sel(length=50.0).values, f50, rtol=1e-15)
    assert "tmd_index" not in ds.dims and "tmd_stroke_max" not in ds
