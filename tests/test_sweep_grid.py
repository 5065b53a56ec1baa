"""The sweep grid without Dask or Zarr: axis syntax (lists, scalars, range strings), dims
named after the last path component in axis order, structural axes and chunking, the
per-chunk scenario builder (identical to resolving each point; one vehicle built a group
when its speed is the vehicle's only axis), and the driver's
validation (every bad key or value fails before any work, naming key and value)."""

from __future__ import annotations

import itertools
from unittest import mock

import numpy as np
import pytest

from vbi.config import SECTION_BUILDERS, scenario_from_config
from vbi.errors import ConfigError
from vbi.sweep.axes import parse_range, parse_values
from vbi.sweep.grid import plan_chunks
from vbi.sweep.plan import build_plan, file_option_loader

LOAD = file_option_loader()


def plan_of(axes: dict, chunk_size: int = 2000, **sections):
    return build_plan({**sections, "sweep": {"axes": axes, "chunk_size": chunk_size}}, LOAD)


# -- axis values -----------------------------------------------------------------------
@pytest.mark.parametrize(("raw", "expected"), [
    ([60, 90], [60, 90]),
    (90.0, [90.0]),
    ("linspace(10,200,96)", list(np.linspace(10, 200, 96))),
    ("linspace(1, 2, 1)", [1.0]),
    ("range(1,9)", [1, 2, 3, 4, 5, 6, 7, 8]),
    ("range(8,0,-2)", [8, 6, 4, 2]),
    ("geomspace(1e3,1e5,3)", [1e3, 1e4, 1e5]),
    (["none", "paper"], ["none", "paper"]),
    ("moving_force", ["moving_force"]),
    ([True, False], [True, False]),
])
def test_axis_values(raw, expected):
    assert parse_values("k", raw) == pytest.approx(expected) if not isinstance(expected[0], str) \
        else parse_values("k", raw) == expected


@pytest.mark.parametrize(("raw", "reason"), [
    ([], "empty axis"),
    ("linspace(1,2,0)", "num must be >= 1"),
    ("range(5,1)", "empty axis"),
    ("linspace(1,2)", "takes 3 arguments"),
    ("linspace(1,x,3)", "not a number"),
    ("range(1.5,3)", "must be an integer"),
    ("range(1,5,0)", "step must not be 0"),
    ("logspace(1,2,3)", "unknown range function"),
    ("lnspace(1,2,3)", "unknown range function"),
    ("linspace(1,2,3", "bad range string"),
    ([1, 1], "duplicate value"),
    ([1, "a"], "mixed value types"),
    ([[1, 2]], "must be a number, a string or a boolean"),
    ([1.0, float("nan")], "not finite"),
])
def test_bad_axis_values(raw, reason):
    with pytest.raises(ConfigError, match=reason) as err:
        parse_values("sweep.axes.vehicle.speed", raw)
    assert err.value.key == "sweep.axes.vehicle.speed"


def test_range_strings_are_parsed_not_evaluated():
    with pytest.raises(ConfigError):
        parse_range("k", "__import__('os').system('true')")


# -- dims and structure ----------------------------------------------------------------
def test_dims_follow_axis_order_and_last_path_component():
    grid = plan_of({"bridge": {"length": [50.0, 100.0]}, "vehicle": {"speed": [60, 90, 120]},
                    "tmd": ["none", "paper"]}).grid
    assert grid.dims == ("length", "speed", "tmd")
    assert grid.shape == (2, 3, 2) and grid.size == 12
    assert [a.structural for a in grid.axes] == [False, False, True]
    assert grid.axis("speed").attrs()["units"] == "m/s"
    assert grid.axis("tmd").coordinate().tolist() == ["none", "paper"]


def test_same_last_component_is_an_error():
    with pytest.raises(ConfigError, match="share the dimension 'damping'") as err:
        plan_of({"bridge": {"damping": [1.0, 2.0]}, "vehicle": {"damping": [3.0, 4.0]}})
    assert err.value.key == "sweep.axes.vehicle.damping"


def test_reserved_dim_names_are_refused(tmp_path):
    with pytest.raises(ConfigError):
        plan_of({"vehicle": {"time": [1.0]}})  # not a key either


def test_layouts_of_one_size_are_not_structural():
    grid = plan_of({"vehicle": {"speed": [60, 90]}, "tmd": ["single_midspan", "single_quarter"],
                    "bridge": {"n_modes": [1, 2]}}).grid
    assert [a.structural for a in grid.axes] == [False, False, True]
    assert grid.chunks == (2, 2, 1)


def test_span_fraction_axis_of_one_tmd():
    plan = plan_of({"tmd": {"devices": {"0": {"span_fraction": "linspace(0.1,0.9,9)"}}}},
                   tmd=LOAD("tmd", "single_midspan"))
    axis = plan.grid.axis("span_fraction")
    assert axis.path == ("tmd", "devices", 0, "span_fraction")
    assert axis.attrs()["long_name"] == "TMD 0 position x / L"
    fractions = [s.tmds[0].span_fraction for s in plan.grid.scenarios(plan.grid.chunk_region(0))]
    assert fractions == pytest.approx(np.linspace(0.1, 0.9, 9))


def test_plan_chunks():
    assert plan_chunks((96, 4, 2, 1), (False, True, True, False), 2000) == (96, 1, 1, 1)
    assert plan_chunks((10000, 4), (False, True), 3000) == (2500, 1)
    assert plan_chunks((96, 50), (False, False), 2000) == (96, 17)
    assert plan_chunks((5, 7), (False, False), 1) == (1, 1)


def test_plan_chunks_fills_the_first_dims_first():
    assert plan_chunks((1000, 100), (False, False), 2000, {1: 64}) == (40, 50)
    assert plan_chunks((96, 4, 2, 100), (False, True, True, False), 2000, {3: 64}) == \
        (32, 1, 1, 50)
    assert plan_chunks((1000, 10), (False, False), 2000, {1: 64}) == (200, 10)
    assert plan_chunks((1000, 100), (False, False), 30, {1: 64}) == (1, 25)
    assert plan_chunks((96, 50), (False, False), 2000, {}) == (96, 17)


def test_a_monte_carlo_plan_keeps_the_seeds_of_a_speed_together():
    """Chunks hold up to a lane group of seeds (vbi.engine.lanes.MAX_LANES) of each speed."""
    plan = plan_of({"vehicle": {"speed": "linspace(10,100,200)"},
                    "road": {"seed": "range(0,100)"}},
                   road={"kind": "iso8608", "class": "C"})
    dims = [a.dim for a in plan.grid.axes]
    chunks = dict(zip(dims, plan.grid.chunks, strict=True))
    assert chunks["seed"] == 50 and chunks["speed"] == 40


def test_chunks_tile_the_grid_once():
    grid = plan_of({"vehicle": {"speed": "linspace(10,200,23)", "mass": [2000.0, 2500.0, 3000.0]},
                    "bridge": {"n_modes": [1, 2]}}, chunk_size=10).grid
    seen = np.zeros(grid.shape, dtype=int)
    for c in range(grid.n_chunks):
        seen[grid.chunk_region(c)] += 1
    assert (seen == 1).all()


def test_chunk_scenarios_equal_resolving_every_point():
    """The worker's fast builder gives exactly the scenario vbi.config builds per point."""
    axes = {"vehicle": {"speed": [30.0, 90.0], "model": ["quarter_car", "moving_force"]},
            "bridge": {"mass_per_length": [15000.0, 20000.0]},
            "tmd": {"devices": {"0": {"span_fraction": [0.3, 0.5], "damping": [0.0, 50.0]}}}}
    plan = plan_of(axes, chunk_size=4, tmd=LOAD("tmd", "single_midspan"))
    grid = plan.grid
    for c in range(grid.n_chunks):
        region = grid.chunk_region(c)
        built = grid.scenarios(region)
        points = itertools.product(*(range(s.start, s.stop) for s in region))
        for scenario, index in zip(built, points, strict=True):
            cfg = {"tmd": LOAD("tmd", "single_midspan"),
                   "vehicle": {"speed": grid.axes[0].values[index[0]],
                               "model": grid.axes[1].values[index[1]]},
                   "bridge": {"mass_per_length": grid.axes[2].values[index[2]]}}
            cfg["tmd"]["devices"][0].update(span_fraction=grid.axes[3].values[index[3]],
                                            damping=grid.axes[4].values[index[4]])
            assert scenario == scenario_from_config(cfg)


def test_a_speed_axis_builds_one_vehicle_a_group():
    """With its speed the vehicle's only leaf axis, the builder builds one vehicle per group
    (here per vehicle option) and copies it at each speed: every scenario equals the one
    vbi.config builds for its point."""
    speeds = [30.0, 60.0, 90.0]
    axes = {"vehicle": {"option": ["quarter_car", "half_car"], "speed": speeds},
            "bridge": {"n_modes": [2, 3]}}
    grid = plan_of(axes).grid
    calls = []
    build = SECTION_BUILDERS["vehicle"]

    def counted(section):
        calls.append(section["speed"])
        return build(section)

    region = tuple(slice(0, n) for n in grid.shape)
    with mock.patch.dict(SECTION_BUILDERS, {"vehicle": counted}):
        built = grid.scenarios(region)
    assert len(calls) == 2  # one a vehicle option, not one a speed
    assert len(built) == 2 * 3 * 2
    dims = [a.dim for a in grid.axes]
    for scenario, index in zip(built, itertools.product(*(range(n) for n in grid.shape)),
                               strict=True):
        point = {d: a.values[i] for d, a, i in zip(dims, grid.axes, index, strict=True)}
        cfg = {"vehicle": {**LOAD("vehicle", point["vehicle"]), "speed": point["speed"]},
               "bridge": {"n_modes": point["n_modes"]}}
        assert scenario == scenario_from_config(cfg)
        assert scenario.vehicle.speed == point["speed"]


def test_group_axes_over_controllers():
    grid = plan_of({"vehicle": {"speed": [60.0]}, "controller": ["passive", "skyhook", "pd"]}).grid
    kinds = [s.controller.kind for c in range(grid.n_chunks)
             for s in grid.scenarios(grid.chunk_region(c))]
    assert kinds == ["passive", "skyhook", "pd"]
    assert grid.axis("controller").structural


# -- validation ------------------------------------------------------------------------
@pytest.mark.parametrize(("axes", "sections", "key", "reason"), [
    ({"vehicle": {"sped": [1.0]}}, {}, "sweep.axes.vehicle.sped", "not a config key"),
    ({"vehicel": {"speed": [1.0]}}, {}, "sweep.axes.vehicel", "not a config key"),
    ({"vehicle": {"speed": []}}, {}, "sweep.axes.vehicle.speed", "empty axis"),
    ({"vehicle": {"speed": [60.0, -5.0]}}, {}, "vehicle.speed", "must be a finite number > 0"),
    ({"bridge": {"n_modes": [1, 2.5]}}, {}, "bridge.n_modes", "integer"),
    ({"tmd": ["none", "nope"]}, {}, "sweep.axes.tmd", "no option 'nope'"),
    ({"bridge": ["a"]}, {}, "sweep.axes.bridge", "not a config group"),
    ({"vehicle": ["a"]}, {}, "sweep.axes.vehicle", "no option 'a' in conf/vehicle"),
    ({"tmd": {"devices": {"0": {"mass": [1.0]}}}}, {}, "sweep.axes.tmd.devices.0",
     "has 0 entries"),
    ({"tmd": {"devices": [1.0]}}, {}, "sweep.axes.tmd.devices", "is a list"),
    ({"output": {"histories": [True]}}, {}, "sweep.axes.output", "cannot be swept"),
    ({"controller": {"kind": ["pd"]}}, {}, "sweep.axes.controller.kind", "is a label"),
    ({}, {}, "sweep.axes", "no axes"),
    ({"vehicle": {"speed": [60.0]}}, {"bridge": {"lenght": 1.0}}, "bridge.lenght", "unknown key"),
    ({"vehicle": {"model": ["quarter_car", "moving_force"]}, "controller": ["passive", "pd"]}, {},
     "controller.kind", "an actuator needs a body"),
    ({"vehicle": {"speed": [10.0, 200.0]}}, {"solver": {"dt": 0.05}, "bridge": {"n_modes": 8}},
     "solver.dt", "unstable"),
    ({"tmd": {"devices": {"1": {"span_fraction": [0.5, 1.5]}}}}, {"tmd": {"name": "paper"}},
     "sweep.axes.tmd.devices.1", "has 0 entries"),
])
def test_bad_grids_fail_before_any_work(axes, sections, key, reason):
    with pytest.raises(ConfigError, match=reason) as err:
        plan_of(axes, **sections)
    assert err.value.key == key


def test_tmd_outside_the_span_names_the_device():
    with pytest.raises(ConfigError, match=r"\[0, 1\]") as err:
        plan_of({"tmd": {"devices": {"1": {"span_fraction": [0.5, 1.5]}}}},
                tmd=LOAD("tmd", "paper"))
    assert err.value.key == "tmd.devices[1].span_fraction" and err.value.value == 1.5


def test_explicit_dt_is_checked_for_every_scenario():
    """A dt that is stable for every single axis value and at every corner of the grid,
    but not at one interior point, is still refused.

    The step bound is not monotone in a TMD's position (|sin(pi x / L)| peaks at
    mid-span), so the interior point (x = L/2, stiffer TMD) has the fastest rate.
    """
    from vbi.engine.assemble import STABILITY_LIMIT, fastest_rate

    k_lo, k_hi = 1.0e8, 1.004e8

    def layout(x, k):
        return {"name": "stiff", "devices": [{"span_fraction": x, "mass": 1.0e4, "stiffness": k}]}

    def rate(x, k):
        s = scenario_from_config({"tmd": layout(x, k)})
        return max(float(fastest_rate([s], on)[0]) for on in (True, False))

    checked = [rate(x, k) for x in (0.1, 0.9) for k in (k_lo, k_hi)] + [rate(0.5, k_lo)]
    assert max(checked) < rate(0.5, k_hi)
    dt = STABILITY_LIMIT / (0.5 * (max(checked) + rate(0.5, k_hi)))
    axes = {"tmd": {"devices": {"0": {"span_fraction": [0.1, 0.5, 0.9],
                                      "stiffness": [k_lo, k_hi]}}}}
    with pytest.raises(ConfigError, match=r"unstable.*\(at span_fraction=0.5, stiffness=") as err:
        plan_of(axes, tmd=layout(0.5, k_lo), solver={"dt": dt})
    assert err.value.key == "solver.dt"
    assert plan_of(axes, tmd=layout(0.5, k_lo), solver={"dt": dt * 0.99}).grid.explicit_dt


@pytest.mark.parametrize(("section", "key", "value"), [
    ("sweep", "chunk_size", 0), ("sweep", "retries", -1), ("sweep", "bogus", 1),
    ("store", "mode", "append"), ("store", "path", ""),
])
def test_bad_settings(section, key, value):
    cfg = {"sweep": {"axes": {"vehicle": {"speed": [60.0]}}}, "store": {}}
    cfg[section][key] = value
    with pytest.raises(ConfigError) as err:
        build_plan(cfg, LOAD)
    assert err.value.key == f"{section}.{key}"


def test_history_axis_covers_the_longest_run_at_the_smallest_step():
    plan = plan_of({"vehicle": {"speed": [20.0, 100.0]}, "bridge": {"n_modes": [1, 2]}},
                   output={"histories": True})
    grid = plan.grid
    runs = [scenario_from_config({"vehicle": {"speed": v}, "bridge": {"n_modes": n}})
            for v in (20.0, 100.0) for n in (1, 2)]
    longest = max(s.crossing_time + s.free_vibration_time for s in runs)
    assert (grid.n_time - 1) * grid.time_step >= longest * (1 - 1e-12)
    assert (grid.n_time - 2) * grid.time_step < longest
    custom = plan_of({"vehicle": {"speed": [20.0]}}, output={"histories": True, "history_dt": 0.01})
    assert custom.grid.time_step == 0.01
