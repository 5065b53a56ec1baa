"""One source for every default: the shipped YAML tree (vbi/conf) is what vbi.config,
vbi.model, vbi.vehicle and vbi.control read, so a value changed in a YAML file changes
every reader (checked by editing what the loader returns, in a fresh interpreter, not by comparing
copies), and the
controller registry covers every controller option."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import vbi.defaults
from vbi.control import LAWS, code, controller_defaults
from vbi.errors import ConfigError

EDITED = """
import importlib.util
import json
import sys
import types

# the package without its __init__ (which imports everything before the patch)
package = types.ModuleType("vbi")
package.__path__ = importlib.util.find_spec("vbi").submodule_search_locations
sys.modules["vbi"] = package
import vbi.defaults as d

real = d._load


def edited(relative):
    tree = real(relative)
    if relative == "config.yaml":
        tree = {**tree, "bridge": {**tree["bridge"], "length": 37.0}}
    if relative == "controller/skyhook.yaml":
        tree = {**tree, "sky_damping": 1234.0}
    if relative == "tmd/paper.yaml":
        tree = {**tree, "devices": tree["devices"][:1]}
    if relative == "vehicle/quarter_car.yaml":
        tree = {**tree, "mass": 999.0}
    return tree


d._load = edited
from vbi.config import DEFAULTS, PAPER_TMD_DEVICES, scenario_from_config
from vbi.control import Skyhook
from vbi.model import Bridge, paper_tmds
from vbi.vehicle import Vehicle

s = scenario_from_config({"controller": {"kind": "skyhook"}})
print(json.dumps([Bridge().length, DEFAULTS["bridge"]["length"], s.bridge.length,
                  Skyhook().sky_damping, s.controller.sky_damping, len(paper_tmds()),
                  len(PAPER_TMD_DEVICES), Vehicle().bodies[0].mass,
                  Vehicle.quarter_car().bodies[0].mass, s.vehicle.bodies[0].mass]))
"""


def test_every_reader_follows_the_yaml():
    """Edit the tree as vbi.defaults reads it (in a fresh interpreter): every default moves."""
    out = subprocess.run([sys.executable, "-c", EDITED], capture_output=True, text=True,
                         check=True).stdout
    assert json.loads(out) == [37.0, 37.0, 37.0, 1234.0, 1234.0, 1, 1, 999.0, 999.0, 999.0]


def test_the_registry_covers_the_controller_options():
    assert set(LAWS) == set(vbi.defaults.options("controller"))
    assert sorted(code(k) for k in LAWS) == list(range(len(LAWS)))


@pytest.mark.parametrize("kind", sorted(LAWS))
def test_a_law_built_from_its_defaults_keeps_them(kind):
    law = LAWS[kind].from_config(controller_defaults(kind))
    for name, value in controller_defaults(kind).items():
        if name != "membership":
            assert getattr(law, name) == value, name


def test_an_unknown_law_names_the_registry():
    with pytest.raises(ConfigError, match=r"controller\.kind.*passive.*fuzzy"):
        controller_defaults("lqr")
