"""The moving force's values are the quarter car's, written once (issue 14):
``vbi/conf/vehicle/moving_force.yaml`` extends ``quarter_car`` through a Hydra defaults list
and holds none of its values. Checked by changing the quarter car's mass in a copy of the
config tree and nothing else: Hydra's composition (``vehicle=moving_force``), the file
loader of tests and notebooks (``vbi.sweep.plan.file_option_loader``) and
``vbi.defaults.option`` all follow, and the shipped tree gives the quarter car's weight.
"""

from __future__ import annotations

import shutil

import yaml
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from vbi.config import scenario_from_config
from vbi.defaults import CONF_DIR, option
from vbi.sweep.plan import file_option_loader


def test_the_moving_force_file_holds_no_value_of_the_quarter_car():
    own = yaml.safe_load((CONF_DIR / "vehicle" / "moving_force.yaml").read_text())
    assert own == {"defaults": ["quarter_car", "_self_"], "model": "moving_force"}


def test_the_moving_force_is_the_quarter_car_as_a_force():
    force, car = option("vehicle", "moving_force"), option("vehicle", "quarter_car")
    assert force == {**car, "model": "moving_force"}
    weight = scenario_from_config({"vehicle": force}).vehicle.weight
    assert weight == scenario_from_config({"vehicle": car}).vehicle.weight


def _composed_mass(conf_dir) -> float:
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        cfg = compose("config", overrides=["vehicle=moving_force"])
    GlobalHydra.instance().clear()
    assert cfg.vehicle.model == "moving_force"
    return float(cfg.vehicle.mass)


def test_a_changed_quarter_car_changes_the_moving_force(tmp_path):
    tree = tmp_path / "conf"
    shutil.copytree(CONF_DIR, tree, ignore=shutil.ignore_patterns("__pycache__"))
    car = tree / "vehicle" / "quarter_car.yaml"
    text = car.read_text()
    assert "mass: 2172.0" in text
    car.write_text(text.replace("mass: 2172.0", "mass: 3333.0"))  # nothing else changes
    assert _composed_mass(tree) == 3333.0
    assert file_option_loader(str(tree))("vehicle", "moving_force")["mass"] == 3333.0
    assert _composed_mass(CONF_DIR) == 2172.0
    assert file_option_loader()("vehicle", "moving_force")["mass"] == 2172.0
