"""vbi.analysis.stats: statistics over a dimension (seed by default) against numpy on a
synthetic store with known samples: mean, sample std, quantiles, mean + k std, the count of
finished samples (failed scenarios excluded through ``status``), attrs conventions, and the
band curve against speed (sorted by speed, lower <= mean <= upper, the right quantiles)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from vbi.analysis import band_curve, statistics
from vbi.analysis.stats import DEFAULT_K, plot_band


@pytest.fixture
def store() -> xr.Dataset:
    rng = np.random.default_rng(1)
    speeds = np.array([90.0, 30.0, 60.0])
    values = rng.normal(1.0, 0.2, (3, 50)) * speeds[:, None] / 60
    status = np.ones((3, 50), dtype=np.int8)
    status[0, 7] = 2  # one failed scenario: its value must not count
    values[0, 7] = 1e9
    return xr.Dataset(
        {"body_acc_max": (("speed", "seed"), values, {"units": "m/s^2",
                                                      "long_name": "max abs body acceleration"}),
         "status": (("speed", "seed"), status)},
        coords={"speed": speeds, "seed": np.arange(50)}, attrs={"vbi_version": "x"})


def test_statistics_equal_numpy_and_skip_failed(store):
    out = statistics(store, quantiles=(0.05, 0.95))
    v = store["body_acc_max"].values.copy()
    v[0, 7] = np.nan
    mean, std = np.nanmean(v, axis=1), np.nanstd(v, axis=1, ddof=1)
    assert np.allclose(out["body_acc_max_mean"], mean, rtol=1e-13)
    assert np.allclose(out["body_acc_max_std"], std, rtol=1e-13)
    assert np.allclose(out["body_acc_max_characteristic"], mean + DEFAULT_K * std, rtol=1e-13)
    q = out["body_acc_max_quantile"].transpose("quantile", "speed")
    assert np.allclose(q, np.nanquantile(v, [0.05, 0.95], axis=1), rtol=1e-13)
    assert out["count"].values.tolist() == [49, 50, 50]
    assert "status_mean" not in out
    assert out["body_acc_max_std"].attrs == {
        "units": "m/s^2", "long_name": "standard deviation of max abs body acceleration over seed"}
    assert out.attrs["vbi_version"] == "x" and out.attrs["statistics_dim"] == "seed"


def test_statistics_over_another_dim_and_bad_input(store):
    out = statistics(store, dim="speed", k=2.0, variables=["body_acc_max"])
    assert out["body_acc_max_mean"].dims == ("seed",)
    with pytest.raises(ValueError, match="quantiles"):
        statistics(store, quantiles=(1.5,))
    with pytest.raises(ValueError, match="nope"):
        statistics(store, dim="nope")


def test_band_curve_against_speed(store):
    curve = band_curve(store, "body_acc_max", level=0.95)
    assert curve["mean"].dims == ("speed",)
    assert curve["speed"].values.tolist() == [30.0, 60.0, 90.0]
    v = store["body_acc_max"].sortby("speed").where(store["status"].sortby("speed") == 1).values
    assert np.allclose(curve["lower"], np.nanquantile(v, 0.025, axis=1), rtol=1e-13)
    assert np.allclose(curve["upper"], np.nanquantile(v, 0.975, axis=1), rtol=1e-13)
    assert bool((curve["lower"] <= curve["mean"]).all() & (curve["mean"] <= curve["upper"]).all())
    assert curve.attrs["units"] == "m/s^2" and curve.attrs["level"] == 0.95
    with pytest.raises(ValueError, match="level"):
        band_curve(store, "body_acc_max", level=1.0)


def test_plot_band_draws_mean_and_band(store):
    import matplotlib

    matplotlib.use("Agg")
    fig = plot_band(band_curve(store, "body_acc_max"))
    ax = fig.axes[0]
    assert len(ax.lines) == 1 and len(ax.collections) == 1
    assert np.allclose(ax.lines[0].get_ydata(), band_curve(store, "body_acc_max")["mean"])
    assert ax.get_ylabel() == "max abs body acceleration [m/s^2]"


def test_vbi_report_draws_the_band_of_a_seed_sweep(tmp_path):
    """A speed x seed store: vbi-report draws mean and 95 % band of the body and the deck
    acceleration against speed, and no speed x seed map."""
    from vbi.cli.report import main

    rng = np.random.default_rng(2)
    speeds, seeds = np.linspace(20.0, 120.0, 11), np.arange(30)
    shape = (speeds.size, seeds.size)
    data = {var: (("speed", "seed"), rng.gamma(9.0, 0.1, shape) * (1 + speeds[:, None] / 100),
                  {"units": units, "long_name": var.replace("_", " ")})
            for var, units in (("daf", "1"), ("midspan_acc_max", "m/s^2"),
                               ("body_acc_max", "m/s^2"))}
    data["status"] = (("speed", "seed"), np.ones(shape, "i1"),
                      {"flag_values": [0, 1, 2], "flag_meanings": "pending done failed"})
    modes = np.arange(1, 3)
    f = 0.9 * modes**2
    data["frequency"] = ("mode", f, {"units": "Hz", "long_name": "natural frequency"})
    data["critical_speed_paper"] = ("mode", 200 * f, {"units": "m/s", "long_name": "2 f_j L"})
    data["critical_speed_resonance"] = ("mode", 200 * f / modes,
                                        {"units": "m/s", "long_name": "2 f_j L / j"})
    ds = xr.Dataset(data, coords={"speed": speeds, "seed": seeds, "mode": modes},
                    attrs={"config": "bridge:\n  length: 100.0\n", "vbi_version": "0.1.0",
                           "fingerprint": "f00"})
    ds["speed"].attrs.update(units="m/s", long_name="vehicle speed")
    ds.to_zarr(tmp_path / "mc.zarr", consolidated=True)
    out = tmp_path / "out"
    assert main([str(tmp_path / "mc.zarr"), "--out", str(out)]) == 0
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert "band_body_acc_max.png" in pngs and "band_midspan_acc_max.png" in pngs
    assert not any(p.startswith("map_") and "seed" in p for p in pngs)
    assert "95 % band" in (out / "index.html").read_text()
