"""The vehicle config (issue 9): every conf/vehicle option builds a valid vehicle; bad
vehicle input fails early naming the key and the value, through vbi.simulate and through
vbi-sweep (one line on stderr, exit 2, nothing written); the vehicle group is a sweep axis
both as a list (sweep.axes.vehicle=[a,b]) and beside leaf axes of the same section
(sweep.axes.vehicle.option=[a,b] with sweep.axes.vehicle.speed)."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import vbi
from vbi.cli.sweep import main
from vbi.config import resolve, scenario_from_resolved
from vbi.errors import ConfigError
from vbi.sweep.plan import build_plan
from vbi.vehicle import GRAVITY

CONF = Path(__file__).resolve().parents[1] / "vbi" / "conf"
SUSP = {"stiffness": 1e6, "damping": 1e4}


def _compose(*overrides: str) -> dict:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return OmegaConf.to_container(compose("config", overrides=list(overrides)), resolve=True)


def _loader(group: str, option: str) -> dict:
    return _compose(f"{group}={option}")[group]


@pytest.mark.parametrize("option", sorted(p.stem for p in (CONF / "vehicle").glob("*.yaml")))
def test_every_vehicle_option_builds(option):
    section = _compose(f"vehicle={option}")["vehicle"]
    vehicle = scenario_from_resolved(resolve({"vehicle": section})).vehicle
    assert vehicle.weight > 0 and (vehicle.loads > 0).all()


def test_half_car_option_is_the_documented_vehicle():
    v = scenario_from_resolved(resolve({"vehicle": _compose("vehicle=half_car")["vehicle"]})).vehicle
    assert v.n_axles == 2 and v.offsets.tolist() == [0.0, 4.0]
    assert v.matrices.n_dofs == 4  # bounce, pitch, two wheels
    assert v.weight == pytest.approx(12000.0 * GRAVITY, rel=1e-12)


def _generic(**changes):
    vehicle = {"model": "custom", "speed": 20.0,
               "axles": [{"offset": 0.0, "suspension": SUSP}, {"offset": 4.0, "suspension": SUSP}],
               "bodies": [{"mass": 1e4, "pitch_inertia": 2e4, "axles": [0, 1]}]}
    vehicle.update(changes)
    return {"vehicle": vehicle}


BAD = [
    (_generic(axles=[{"offset": 0.0, "load": 1e3}, {"offset": -1.0, "load": 1e3}]),
     "vehicle.axles[1].offset", "-1.0"),
    (_generic(axles=[{"offset": 0.0, "load": 1e3}, {"offset": 5.0, "load": 1e3},
                     {"offset": 2.0, "load": 1e3}], bodies=[]), "vehicle.axles[2].offset", "2.0"),
    (_generic(axles=[{"offset": 1.0, "load": 1e3}], bodies=[]), "vehicle.axles[0].offset", "1.0"),
    (_generic(bodies=[{"mass": 1e4, "axles": []}]), "vehicle.bodies[0].axles", "[]"),
    (_generic(bodies=[{"mass": 1e4}]), "vehicle.bodies[0].axles", "None"),
    (_generic(axles=[{"offset": 0.0, "load": 0.0}], bodies=[]), "vehicle.axles[0].load", "0.0"),
    (_generic(axles=[{"offset": 0.0}], bodies=[]), "vehicle.axles[0].load", "None"),
    (_generic(axles=[{"offset": 0.0, "suspension": SUSP}], bodies=[]),
     "vehicle.axles[0].suspension", "1000000.0"),
    (_generic(bodies=[{"mass": 1e4, "axles": [0, 1]}]), "vehicle.bodies[0].pitch_inertia", "None"),
    (_generic(colour="red"), "vehicle.colour", "'red'"),
    (_generic(mass=1e3), "vehicle.mass", "1000.0"),
    ({"vehicle": {"model": "quarter_car", "axles": []}}, "vehicle.axles", "[]"),
    ({"bridge": {"damping": 1750.0, "damping_ratio": 0.02}}, "bridge.damping_ratio", "0.02"),
    ({"bridge": {"damping_ratio": -0.1}}, "bridge.damping_ratio", "-0.1"),
    ({"output": {"points": [0.5, 1.5]}}, "output.points[1]", "1.5"),
]


@pytest.mark.parametrize(("config", "key", "value"), BAD, ids=[b[1] for b in BAD])
def test_bad_vehicle_input_names_key_and_value(config, key, value):
    with pytest.raises(ConfigError) as err:
        vbi.simulate(config)
    assert err.value.key == key
    assert str(err.value).startswith(f"{key}={value}:"), str(err.value)


CLI_BAD = [
    (["vehicle=bus"], "vehicle=bus: In 'config': Could not find 'vehicle/bus'"),
    (["sweep.axes.vehicle=[half_car,bus]"], "no option 'bus' in conf/vehicle"),
    (["vehicle=half_car", "vehicle.mass=3000"], "vehicle.mass=3000"),
    (["vehicle=half_car", "vehicle.axles.1.offset=-4"], "vehicle.axles[1].offset=-4"),
    (["bridge.damping_ratio=0.02"], "bridge.damping_ratio=0.02: give either bridge.damping"),
    (["output.points=[0.5,0.5]"], "output.points=[0.5, 0.5]: has a point twice"),
]


@pytest.mark.parametrize(("args", "expected"), CLI_BAD, ids=[" ".join(a) for a, _ in CLI_BAD])
def test_bad_vehicle_config_on_the_command_line(tmp_path, monkeypatch, capsys, args, expected):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(["sweep=smoke", *args])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("vbi-sweep: error: ") and err.count("\n") == 1, err
    assert expected in err, err
    assert list(tmp_path.iterdir()) == []


def test_vehicle_group_axis_as_a_list_and_beside_leaf_axes():
    listed = build_plan(_compose("sweep=smoke", "++sweep.axes.controller=[passive]",
                                 "~sweep.axes.vehicle", "++sweep.axes.vehicle=[half_car,moving_force]"),
                        _loader).grid
    assert listed.dims[-1] == "vehicle" and listed.axis("vehicle").values == ("half_car",
                                                                            "moving_force")
    beside = build_plan(_compose("sweep=smoke", "++sweep.axes.controller=[passive]",
                                 "++sweep.axes.vehicle.option=[half_car,quarter_car]"),
                        _loader).grid
    assert beside.dims[:2] == ("vehicle", "speed")
    assert beside.axis("vehicle").structural and beside.n_body == 1
    speeds = beside.axis("speed").values
    s = beside.scenarios(tuple(slice(0, 1) if d != "speed" else slice(0, 2)
                               for d in beside.dims))
    assert [x.vehicle.model for x in s] == ["half_car", "half_car"]
    assert [x.vehicle.speed for x in s] == list(speeds[:2])
