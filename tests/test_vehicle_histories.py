"""Every body, axle and suspension in the histories and the rms (issue 9, item 3).

Two different quarter cars side by side (two one-axle bodies at the same offset) are one
physical system whichever is listed first: swapping them must swap their bounce
histories, their rms bounce accelerations and their actuator forces exactly (a column read
from the wrong body or suspension would not swap). The first body, axle and suspension
keep the quarter car's names. Under a half car each axle's ground displacement is the
deck only while that axle is on the span: zero before it enters (t < d_a / v) and after
it leaves, non-zero in between; and the rms of each body is the time average of the
square of its recorded bounce acceleration over the crossing (trapezoids on the recorded
steps; the kernel also samples the left limit at each axle event, hence the tolerance).
A sweep store with histories keeps every part too: a grid of the half car and the coach
(three bodies, four axles and suspensions) stores each scenario's per-part histories on
the common time axis, equal to the engine's interpolated onto it (1e-12), NaN for the
parts a vehicle does not have; a quarter-car store keeps its layout (no axle dim).
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from vbi.config import scenario_from_config
from vbi.engine import run_batch
from vbi.engine.batch import VEHICLE_HISTORY_NAMES
from vbi.results import VEHICLE_HISTORIES, scenario_dataset

CAR_A = {"mass": 2172.0, "stiffness": 85439.6, "damping": 2219.6}
CAR_B = {"mass": 3500.0, "stiffness": 150000.0, "damping": 4000.0}


def _pair(first, second, controller="pd"):
    vehicle = {"model": "pair", "speed": 40.0,
               "axles": [{"offset": 0.0, "suspension": {"stiffness": first["stiffness"],
                                                        "damping": first["damping"]}},
                         {"offset": 0.0, "suspension": {"stiffness": second["stiffness"],
                                                        "damping": second["damping"]}}],
               "bodies": [{"mass": first["mass"], "axles": [0]},
                          {"mass": second["mass"], "axles": [1]}]}
    return scenario_from_config({"vehicle": vehicle, "controller": {"kind": controller}})


@pytest.fixture(scope="module")
def swapped():
    ab = run_batch([_pair(CAR_A, CAR_B)], histories=True)
    ba = run_batch([_pair(CAR_B, CAR_A)], histories=True)
    return ab, ba


def test_swapping_the_cars_swaps_their_columns(swapped):
    ab, ba = swapped
    for name in ("body_bounce", "body_bounce_acc", "suspension_actuator_force"):
        x, y = ab.vehicle_histories[name][0], ba.vehicle_histories[name][0]
        assert x.shape == y.shape and x.shape[1] == 2
        scale = np.abs(x).max()
        assert np.abs(x[:, 1] - x[:, 0]).max() > 1e-3 * scale  # the cars differ
        np.testing.assert_allclose(x[:, ::-1], y, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(ab.body_bounce_acc_rms[0, ::-1], ba.body_bounce_acc_rms[0],
                               rtol=1e-12)
    assert ab.body_bounce_acc_rms[0, 0] != pytest.approx(ab.body_bounce_acc_rms[0, 1], rel=1e-3)


def test_first_of_each_keeps_the_quarter_car_names(swapped):
    ab, _ = swapped
    vh, h = ab.vehicle_histories, ab.histories
    np.testing.assert_array_equal(vh["body_bounce"][0][:, 0], h["body_disp"][0])
    np.testing.assert_array_equal(vh["body_bounce_acc"][0][:, 0], h["body_acc"][0])
    np.testing.assert_array_equal(vh["axle_contact_disp"][0][:, 0], h["contact_disp"][0])
    np.testing.assert_array_equal(vh["suspension_actuator_force"][0][:, 0],
                                  h["actuator_force"][0])
    assert ab.body_bounce_acc_rms[0, 0] == ab.peaks["body_acc_rms"][0]


@pytest.fixture(scope="module")
def half_car():
    from pathlib import Path

    import vbi

    conf = Path(vbi.__file__).parent / "conf" / "vehicle" / "half_car.yaml"
    vehicle = {**yaml.safe_load(conf.read_text()), "speed": 20.0}
    scenario = scenario_from_config({"vehicle": vehicle})
    return scenario, run_batch([scenario], histories=True)


def test_each_axle_sees_the_deck_only_on_the_span(half_car):
    scenario, res = half_car
    t = res.time[0]
    contact = res.vehicle_histories["axle_contact_disp"][0]
    v, span = scenario.vehicle.speed, scenario.bridge.length
    assert contact.shape == (t.size, scenario.vehicle.n_axles) == (t.size, 2)
    for a, offset in enumerate(scenario.vehicle.offsets):
        before = t < offset / v - 1e-9
        on = (t > offset / v + 1e-9) & (t < (offset + span) / v - 1e-9)
        after = t > (offset + span) / v + 1e-9
        assert before.any() == (offset > 0)
        assert np.all(contact[before, a] == 0.0) and np.all(contact[after, a] == 0.0)
        assert np.count_nonzero(contact[on, a]) == on.sum()
        assert np.abs(contact[on, a]).max() > 1e-4  # millimetres under a 10 t vehicle


def test_rms_is_the_mean_square_of_the_recorded_acceleration(half_car):
    scenario, res = half_car
    t = res.time[0]
    acc = res.vehicle_histories["body_bounce_acc"][0][:, 0]
    crossing = (scenario.vehicle.length + scenario.bridge.length) / scenario.vehicle.speed
    inside = t <= crossing + 1e-9
    mean_square = np.trapezoid(acc[inside] ** 2, t[inside]) / crossing
    assert res.body_bounce_acc_rms[0, 0] == pytest.approx(np.sqrt(mean_square), rel=2e-3)


def test_dataset_carries_every_part(half_car):
    scenario, res = half_car
    ds = scenario_dataset(scenario, res, 0)
    assert ds["axle_contact_disp"].dims == ("time", "axle") and ds.sizes["axle"] == 2
    assert ds["suspension_actuator_force"].dims == ("time", "suspension")
    assert ds["body_bounce"].dims == ("time", "body")
    assert ds["body_bounce_acc_rms"].dims == ("body",)
    assert set(VEHICLE_HISTORY_NAMES) <= set(ds.data_vars)
    assert ds["contact_disp"].dims == ("time",)  # the quarter car's name is kept


def _history_sweep(path, vehicles):
    import xarray as xr
    from distributed import Client

    from vbi.sweep import build_plan, resolved_config, run
    from vbi.sweep.plan import file_option_loader

    config = {"bridge": {"length": 25.0}, "output": {"histories": True},
              "sweep": {"axes": {"vehicle": {"option": vehicles, "speed": [30.0, 60.0]},
                                 "bridge": {"n_modes": [3]}, "tmd": ["none"],
                                 "controller": ["passive"]},
                        "chunk_size": 2, "progress": False},
              "store": {"path": str(path)}}
    plan = build_plan(config, file_option_loader())
    with Client(processes=False, n_workers=1, threads_per_worker=1,
                dashboard_address=None) as client:
        run(plan, client, resolved_config(config))
    return xr.open_zarr(path, consolidated=True), plan


def test_sweep_store_keeps_every_part(tmp_path):
    ds, plan = _history_sweep(tmp_path / "parts.zarr", ["half_car", "coach"])
    assert (ds.sizes["body"], ds.sizes["axle"], ds.sizes["suspension"]) == (3, 4, 4)
    t = ds["time"].values
    for i, option in enumerate(["half_car", "coach"]):
        for j in range(2):
            index = (i, j, 0, 0, 0)
            scenario = plan.grid.scenarios(tuple(slice(k, k + 1) for k in index))[0]
            result = run_batch([scenario], histories=True)
            for name, (dim, *_) in VEHICLE_HISTORIES.items():
                series = result.vehicle_histories[name][0]
                stored = ds[name].isel(vehicle=i, speed=j).squeeze().values
                assert ds[name].dims[-2:] == ("time", dim)
                for k in range(ds.sizes[dim]):
                    if k >= series.shape[1]:
                        assert np.isnan(stored[:, k]).all(), (option, name, k)
                        continue
                    want = np.interp(t, result.time[0], series[:, k], right=np.nan)
                    np.testing.assert_allclose(stored[:, k], want, rtol=1e-12, atol=0,
                                               equal_nan=True, err_msg=f"{option} {name}")


def test_quarter_car_store_keeps_its_layout(tmp_path):
    ds, _ = _history_sweep(tmp_path / "qc.zarr", ["quarter_car"])
    assert not {"axle", "suspension", "body"} & set(ds.dims)
    assert not set(VEHICLE_HISTORIES) & set(ds.data_vars)
