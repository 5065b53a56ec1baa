"""Bad input fails before any work with a ConfigError (a ValueError) that names the
dotted key and the offending value."""

import math

import pytest

import vbi
from vbi.errors import ConfigError

CASES = [
    ({"bridge": {"length": 0.0}}, "bridge.length", "0.0"),
    ({"bridge": {"length": -100.0}}, "bridge.length", "-100.0"),
    ({"bridge": {"youngs_modulus": math.inf}}, "bridge.youngs_modulus", "inf"),
    ({"bridge": {"second_moment": math.nan}}, "bridge.second_moment", "nan"),
    ({"bridge": {"mass_per_length": -1.0}}, "bridge.mass_per_length", "-1.0"),
    ({"bridge": {"damping": -5.0}}, "bridge.damping", "-5.0"),
    ({"bridge": {"n_modes": 0}}, "bridge.n_modes", "0"),
    ({"bridge": {"n_modes": 2.5}}, "bridge.n_modes", "2.5"),
    ({"vehicle": {"mass": 0}}, "vehicle.mass", "0"),
    ({"vehicle": {"stiffness": -1.0}}, "vehicle.stiffness", "-1.0"),
    ({"vehicle": {"damping": -1.0}}, "vehicle.damping", "-1.0"),
    ({"vehicle": {"speed": 0.0}}, "vehicle.speed", "0.0"),
    ({"vehicle": {"speed": "fast"}}, "vehicle.speed", "fast"),
    ({"vehicle": {"model": "truck"}}, "vehicle.model", "truck"),
    ({"tmd": {"devices": [{"span_fraction": 1.2, "mass": 1e4, "stiffness": 1e5}]}},
     "tmd.devices[0].span_fraction", "1.2"),
    ({"tmd": {"devices": [{"span_fraction": -0.1, "mass": 1e4, "stiffness": 1e5}]}},
     "tmd.devices[0].span_fraction", "-0.1"),
    ({"tmd": {"devices": [{"span_fraction": 0.5, "mass": 1e4, "stiffness": 1e5, "damping": -1}]}},
     "tmd.devices[0].damping", "-1"),
    ({"tmd": {"devices": [{"span_fraction": 0.5, "mass": 0.0, "stiffness": 1e5}]}},
     "tmd.devices[0].mass", "0.0"),
    ({"tmd": {"devices": [{"span_fraction": 0.5, "mass": 1e4, "stifness": 1e5}]}},
     "tmd.devices[0].stifness", "100000.0"),
    ({"solver": {"dt": 1.0}}, "solver.dt", "1.0"),
    ({"solver": {"dt": -1.0}}, "solver.dt", "-1.0"),
    ({"bridge": {"lenght": 100.0}}, "bridge.lenght", "100.0"),
    ({"vehicles": {}}, "vehicles", "{}"),
    ({"controller": {"kind": "off"}}, "controller.kind", "off"),
    ({"controller": {"kind": False}}, "controller.kind", "False"),
    ({"output": {"histories": "yes"}}, "output.histories", "yes"),
]


@pytest.mark.parametrize(("config", "key", "value"), CASES)
def test_bad_input_names_key_and_value(config, key, value):
    with pytest.raises(ConfigError) as err:
        vbi.simulate(config)
    assert isinstance(err.value, ValueError)
    assert err.value.key == key
    assert key in str(err.value) and value in str(err.value)


def test_moving_force_rejects_actuator():
    with pytest.raises(ConfigError, match=r"controller\.kind"):
        vbi.simulate({"vehicle": {"model": "moving_force"}, "controller": {"kind": "pd"}})
