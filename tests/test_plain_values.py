"""Numpy scalars and arrays are plain values (issue 12, "Why" bullet 2 and item 3).

``vbi.simulate({"vehicle": {"speed": np.float64(33.7)}})`` crashed with a yaml
RepresenterError on main; now numpy scalars, 0-d arrays and arrays (as from
``np.linspace``) are accepted wherever a number or a list is (simulate, build_plan, axes),
give the same results as the plain values, and are stored as plain YAML values in the
``config`` attribute (one helper at the boundary: :func:`vbi.config.to_plain`).
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import vbi
from vbi.config import to_plain
from vbi.sweep.plan import build_plan, file_option_loader, resolved_config
from vbi.sweep.store import root_attributes


@pytest.mark.parametrize("value", [np.float64(33.7), np.array(33.7), np.float32(33.7)])
def test_simulate_takes_numpy_scalars_like_floats(value):
    plain = float(value)
    ds = vbi.simulate({"vehicle": {"speed": value}, "bridge": {"n_modes": np.int64(2)}})
    ref = vbi.simulate({"vehicle": {"speed": plain}, "bridge": {"n_modes": 2}})
    assert float(ds["daf"]) == float(ref["daf"])
    stored = yaml.safe_load(ds.attrs["config"])
    assert stored["vehicle"]["speed"] == plain and type(stored["vehicle"]["speed"]) is float
    assert stored["bridge"]["n_modes"] == 2 and type(stored["bridge"]["n_modes"]) is int


def test_to_plain_converts_every_numpy_value():
    given = {"a": np.float64(1.5), "b": np.array(2), "c": [np.int64(3), np.bool_(True)],
             "d": np.linspace(0, 1, 3), "e": (np.str_("x"),)}
    out = to_plain(given)
    assert out == {"a": 1.5, "b": 2, "c": [3, True], "d": [0.0, 0.5, 1.0], "e": ["x"]}
    assert [type(v) for v in (out["a"], out["b"], *out["c"], *out["d"], *out["e"])] == \
        [float, int, int, bool, float, float, float, str]


def test_build_plan_and_the_store_attrs_take_numpy_values():
    config = {
        "bridge": {"n_modes": np.int64(2), "damping": np.float64(1750.0)},
        "vehicle": {"speed": np.float64(50.0)},
        "sweep": {"axes": {"vehicle": {"speed": np.linspace(20.0, 60.0, 3)},
                           "bridge": {"length": [np.float64(90.0), np.array(100.0)]}},
                  "chunk_size": np.int64(3), "max_scenarios": np.float64(1e6)},
    }
    plan = build_plan(config, file_option_loader())
    speed, length = plan.grid.axes
    assert list(speed.values) == [20.0, 40.0, 60.0] and list(length.values) == [90.0, 100.0]
    assert {type(v) for v in (*speed.values, *length.values)} == {float}
    assert plan.settings["chunk_size"] == 3
    full = resolved_config(config)
    attrs = root_attributes(full, plan.spec())
    stored = yaml.safe_load(attrs["config"])
    assert stored["bridge"]["n_modes"] == 2 and type(stored["bridge"]["n_modes"]) is int
    assert stored["sweep"]["axes"]["vehicle"]["speed"] == [20.0, 40.0, 60.0]
