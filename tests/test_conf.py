"""The Hydra config tree vbi/conf: composed without overrides it resolves to the scenario
vbi.simulate runs by default (vbi.config reads its defaults from the same files, so there is
no copy to compare), every group option composes and describes valid physics, and the sweep
options parse into the grids docs/sweep.md promises. Compose API only; no Dask, no store."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from vbi.config import resolve, scenario_from_resolved
from vbi.sweep.grid import split_base
from vbi.sweep.plan import build_plan

CONF = Path(__file__).resolve().parents[1] / "vbi" / "conf"
GROUPS = {"tmd", "controller", "sweep", "cluster", "vehicle", "road"}


@pytest.fixture(scope="module")
def hydra_conf():
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        yield


def _compose(*overrides: str) -> dict:
    return OmegaConf.to_container(compose("config", overrides=list(overrides)), resolve=True)


def _options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


def _loader(group: str, option: str) -> dict:
    return _compose(f"{group}={option}")[group]


def test_hydra_composition_is_the_default_scenario(hydra_conf):
    """Hydra's defaults list and vbi.defaults' reading of it pick the same options."""
    base, extra = split_base(_compose())
    assert extra == {"history_dt": None}
    assert resolve(base) == resolve({})


def test_primary_config_has_every_section(hydra_conf):
    cfg = _compose()
    assert set(cfg) == {"bridge", "vehicle", "tmd", "controller", "solver", "output", "sweep",
                        "cluster", "store", "road"}
    assert cfg["store"] == {"path": "results/sweep.zarr", "mode": "resume", "lock_stale_after": 600.0}
    assert {p.name for p in CONF.iterdir() if p.is_dir()} == GROUPS


BOOLEAN_KEYS = {"histories", "convective", "progress"}


def _booleans(node, where=""):
    if isinstance(node, dict):
        for key, value in node.items():
            assert isinstance(key, str), f"{where}: key {key!r} is not a string"
            if isinstance(value, bool):
                assert key in BOOLEAN_KEYS, f"{where}.{key} is a boolean"
            _booleans(value, f"{where}.{key}")
    elif isinstance(node, list):
        for value in node:
            assert not isinstance(value, bool), f"{where} holds a boolean"
            _booleans(value, where)


def test_no_yaml_boolean_traps():
    """No option, key or value reads as a YAML 1.1 boolean (off/on/yes/no) by accident."""
    import yaml

    for path in CONF.rglob("*.yaml"):
        assert path.stem.lower() not in {"off", "on", "yes", "no", "true", "false"}, path
        _booleans(yaml.safe_load(path.read_text()), str(path.relative_to(CONF)))


@pytest.mark.parametrize("option", _options("tmd"))
def test_tmd_options_are_valid_layouts(hydra_conf, option):
    section = _compose(f"tmd={option}")["tmd"]
    assert section["name"] == option
    scenario = scenario_from_resolved(resolve({"tmd": section}))
    assert len(scenario.tmds) == len(section["devices"])


def test_single_midspan_is_tuned_to_mode_1(hydra_conf):
    scenario = scenario_from_resolved(resolve({"tmd": _compose("tmd=single_midspan")["tmd"]}))
    (tmd,) = scenario.tmds
    assert tmd.span_fraction == 0.5
    assert tmd.frequency == pytest.approx(scenario.bridge.frequencies[0], rel=2e-3)


@pytest.mark.parametrize("option", _options("controller"))
def test_controller_options_build_their_law(hydra_conf, option):
    section = _compose(f"controller={option}")["controller"]
    assert section["kind"] == option and section["name"] == option
    assert scenario_from_resolved(resolve({"controller": section})).controller.kind == option


@pytest.mark.parametrize("option", _options("cluster"))
def test_cluster_options_pass_the_cluster_check(hydra_conf, option):
    from vbi.sweep.cluster import check

    cfg = _compose(f"cluster={option}")["cluster"]
    if option == "address":
        cfg = {**cfg, "address": "tcp://127.0.0.1:8786"}
    assert check(cfg)["kind"] == option


def test_slurm_walltime_stays_a_string(hydra_conf):
    assert _compose("cluster=slurm")["cluster"]["walltime"] == "01:00:00"


@pytest.mark.parametrize(("option", "dims", "shape"), [
    ("default", ("speed", "n_modes", "tmd", "controller"), (96, 4, 2, 2)),
    ("smoke", ("speed", "n_modes", "tmd", "controller"), (10, 2, 2, 1)),
    ("paper", ("speed", "tmd", "controller"), (1, 2, 2)),
])
def test_sweep_options_plan(hydra_conf, option, dims, shape):
    plan = build_plan(_compose(f"sweep={option}"), _loader)
    assert plan.grid.dims == dims
    assert plan.grid.shape == shape


def test_default_sweep_is_the_issues_grid(hydra_conf):
    grid = build_plan(_compose(), _loader).grid
    speed = grid.axis("speed").values
    assert speed[0] == 10.0 and speed[-1] == 200.0 and len(speed) >= 96
    assert grid.axis("n_modes").values == (1, 2, 4, 8)
    assert grid.axis("tmd").values == ("none", "paper")
    assert grid.axis("controller").values == ("passive", "fuzzy")


def test_paper_sweep_is_the_papers_case_with_histories(hydra_conf):
    cfg = _compose("sweep=paper")
    plan = build_plan(cfg, _loader)
    assert plan.grid.histories and plan.grid.axis("speed").values == (90.0,)
    rest = copy.deepcopy(cfg)
    rest["output"]["histories"] = False
    assert resolve(split_base(rest)[0]) == resolve({})
