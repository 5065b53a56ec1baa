"""Nested configuration mapping (dict or OmegaConf DictConfig) -> validated Scenario.

Keys left out take the defaults below (the paper's case); unknown keys are errors
that name the full dotted path. Knows nothing of Hydra beyond accepting a DictConfig.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import numpy as np

from vbi.control.laws import PD, Passive, Skyhook
from vbi.engine.scenario import Scenario, Solver
from vbi.errors import ConfigError, check_keys, check_number
from vbi.model import Bridge
from vbi.road import build_road, resolve_road
from vbi.tuning import build_devices, resolve_device
from vbi.vehicle import FLAT_MODELS, Axle, Body, Suspension, Vehicle, Wheel

DEFAULTS: dict[str, Any] = {
    "bridge": {
        "length": 100.0,
        "youngs_modulus": 207.0e9,
        "second_moment": 0.174,
        "mass_per_length": 20000.0,
        "damping": 1750.0,
        "n_modes": 2,
        "damping_ratio": None,
    },
    "vehicle": {
        "model": "quarter_car",
        "mass": 2172.0,
        "stiffness": 85439.6,
        "damping": 2219.6,
        "speed": 90.0,
    },
    "tmd": {"name": "none", "devices": []},
    "controller": {"kind": "passive"},
    "solver": {"dt": None, "free_vibration": None, "convective": True, "steps_per_period": 30.0,
               "max_steps": 10_000_000, "max_memory": 2 * 2**30},
    "output": {"histories": False, "history_dt": None, "points": [0.5]},
    "road": {"kind": "smooth"},  # kinds and their defaults: vbi.road.ROAD_DEFAULTS
}
#: a vehicle given by its axles (any model name outside FLAT_MODELS)
GENERIC_VEHICLE_DEFAULTS: dict[str, Any] = {"model": None, "speed": 90.0, "axles": None,
                                            "bodies": []}
AXLE_KEYS = ("offset", "load", "suspension", "wheel")
SUSPENSION_KEYS = ("stiffness", "damping")
WHEEL_KEYS = ("mass", "stiffness", "damping")
BODY_KEYS = ("mass", "pitch_inertia", "position", "axles")

PAPER_TMD_DEVICES = [
    {"span_fraction": 0.25, "mass": 1.0e4, "stiffness": 280401.59, "damping": 0.0},
    {"span_fraction": 0.50, "mass": 1.0e4, "stiffness": 17525.08, "damping": 0.0},
    {"span_fraction": 0.75, "mass": 1.0e4, "stiffness": 280401.59, "damping": 0.0},
]

CONTROLLER_DEFAULTS: dict[str, dict[str, Any]] = {
    "passive": {},
    "skyhook": {"sky_damping": 5000.0, "force_limit": 2000.0, "time_constant": 0.0},
    "pd": {"kp": 20000.0, "kd": 2000.0, "signal": "suspension", "force_limit": 2000.0,
           "time_constant": 0.0},
}

# sections a full pipeline config carries that a single scenario ignores
PIPELINE_SECTIONS = ("sweep", "cluster", "store", "hydra", "report")
TMD_DEVICE_KEYS = ("span_fraction", "mass", "stiffness", "damping", "mass_ratio", "tune")
# solver keys that bound the work (vbi.limits), not the integration: not Solver fields
SOLVER_LIMITS = ("max_steps", "max_memory")


def to_plain(config: Any) -> Any:
    """A DictConfig/ListConfig (or plain containers) as plain dicts, lists and Python
    scalars: numpy scalars and 0-d arrays become ``int``/``float``/``bool``/``str``
    (``np.float64(33.7)`` from ``np.linspace`` is a number like any other) and n-d arrays
    become lists, so that every config value can be checked, compared and stored as YAML.

    Parameters
    ----------
    config : a config mapping, list or value (omegaconf, numpy or plain Python)
    """
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(config, DictConfig | ListConfig):
            return OmegaConf.to_container(config, resolve=True)
    except ImportError:  # pragma: no cover - omegaconf is a dependency
        pass
    if isinstance(config, Mapping):
        return {k: to_plain(v) for k, v in config.items()}
    if isinstance(config, list | tuple):
        return [to_plain(v) for v in config]
    if isinstance(config, np.generic) or (isinstance(config, np.ndarray) and config.ndim == 0):
        return config.item()
    if isinstance(config, np.ndarray):
        return [to_plain(v) for v in config]
    return config


def _merge(defaults: dict, given: Mapping, path: str) -> dict:
    out = copy.deepcopy(defaults)
    for key, value in given.items():
        full = f"{path}.{key}" if path else str(key)
        if key not in defaults:
            raise ConfigError(full, value, f"unknown key; known: {sorted(defaults)}")
        if isinstance(defaults[key], dict) and defaults[key] and key not in ("devices", "vehicle"):
            if not isinstance(value, Mapping):
                raise ConfigError(full, value, "must be a mapping")
            out[key] = _merge(defaults[key], value, full)
        else:
            out[key] = value
    return out


def resolve(config: Mapping | None = None) -> dict[str, Any]:
    """Merge a (partial) nested config onto DEFAULTS, checking every key."""
    given = to_plain(config) if config is not None else {}
    if not isinstance(given, Mapping):
        raise ConfigError("<config>", given, "must be a mapping")
    given = {k: v for k, v in given.items() if k not in PIPELINE_SECTIONS}
    ctrl = given.get("controller", {}) or {}
    if not isinstance(ctrl, Mapping):
        raise ConfigError("controller", ctrl, "must be a mapping")
    kind = ctrl.get("kind", "passive")
    ctrl_defaults = controller_defaults(kind)
    defaults = copy.deepcopy(DEFAULTS)
    defaults["controller"] = {"kind": kind, "name": kind, **ctrl_defaults}
    if "tmd" in given and isinstance(given["tmd"], Mapping) and "name" not in given["tmd"]:
        defaults["tmd"]["name"] = "custom"
    road = given.pop("road", None)  # its keys depend on its kind: vbi.road.resolve_road
    merged = _merge(defaults, given, "")
    merged["vehicle"] = resolve_vehicle(given.get("vehicle", {}))
    bridge = merged["bridge"]
    if bridge["damping_ratio"] is not None and "damping" not in (given.get("bridge") or {}):
        bridge["damping"] = None  # the ratio replaces the default c_eq
    merged["road"] = resolve_road(road)
    devices = merged["tmd"]["devices"]
    if devices is None:
        devices = []
    if not isinstance(devices, list):
        raise ConfigError("tmd.devices", devices, "must be a list of {span_fraction, mass, "
                          "stiffness, damping} or {span_fraction, mass_ratio, tune}")
    clean = []
    for i, dev in enumerate(devices):
        if not isinstance(dev, Mapping):
            raise ConfigError(f"tmd.devices[{i}]", dev, "must be a mapping")
        check_keys(f"tmd.devices[{i}]", dev, TMD_DEVICE_KEYS,
                   f"unknown key; known: {list(TMD_DEVICE_KEYS)}")
        clean.append(resolve_device(i, dev))
    merged["tmd"]["devices"] = clean
    for section in ("tmd", "controller"):
        if not isinstance(merged[section]["name"], str):
            raise ConfigError(f"{section}.name", merged[section]["name"], "must be a string (a label)")
    if not isinstance(merged["output"]["histories"], bool):
        raise ConfigError("output.histories", merged["output"]["histories"], "must be true or false")
    check_number("output.history_dt", merged["output"]["history_dt"], allow_none=True, unit=" [s]")
    merged["output"]["points"] = check_points(merged["output"]["points"])
    return merged


def check_points(points: Any) -> list[float]:
    """``output.points``: a non-empty list of distinct span fractions in [0, 1]."""
    if not isinstance(points, list | tuple) or not points:
        raise ConfigError("output.points", points, "must be a non-empty list of span "
                          "fractions x / L, e.g. [0.25, 0.5]")
    for i, p in enumerate(points):
        check_number(f"output.points[{i}]", p, strict=False)
        if float(p) > 1.0:
            raise ConfigError(f"output.points[{i}]", p, "must be in [0, 1] (a place on the span)")
    if len(set(map(float, points))) != len(points):
        raise ConfigError("output.points", points, "has a point twice")
    return [float(p) for p in points]


def _section(key: str, value: Any, known: tuple[str, ...], required: tuple[str, ...] = ()
             ) -> dict[str, Any]:
    """A mapping with only ``known`` keys and every ``required`` one."""
    if not isinstance(value, Mapping):
        raise ConfigError(key, value, f"must be a mapping with keys {list(known)}")
    check_keys(key, value, known, f"unknown key; known: {list(known)}")
    for name in required:
        if value.get(name) is None:
            raise ConfigError(f"{key}.{name}", None, "is required")
    return dict(value)


def resolve_vehicle(given: Any) -> dict[str, Any]:
    """The ``vehicle`` section with its defaults: the flat keys of ``quarter_car`` and
    ``moving_force``, or (any other model name) an axle list and optional bodies."""
    given = {} if given is None else given
    if not isinstance(given, Mapping):
        raise ConfigError("vehicle", given, "must be a mapping")
    model = given.get("model", "quarter_car")
    if model in FLAT_MODELS:
        for key in ("axles", "bodies"):
            if key in given:
                raise ConfigError(f"vehicle.{key}", given[key], f"model {model!r} takes the "
                                  "flat keys (mass, stiffness, damping); give the axle list "
                                  "under another model name (a label, e.g. my_car)")
        return _merge(DEFAULTS["vehicle"], given, "vehicle")
    if not isinstance(model, str) or not model:
        raise ConfigError("vehicle.model", model, f"must be {list(FLAT_MODELS)} or a label "
                          "naming a vehicle given by vehicle.axles")
    if given.get("axles") is None:
        raise ConfigError("vehicle.model", model, f"must be one of {list(FLAT_MODELS)}, or "
                          "label a vehicle given by vehicle.axles (missing here; a library "
                          "vehicle is chosen with vehicle=<option>, e.g. vehicle=half_car)")
    for key in ("mass", "stiffness", "damping"):
        if key in given:
            raise ConfigError(f"vehicle.{key}", given[key], f"is a key of the flat models "
                              f"{list(FLAT_MODELS)}; vehicle {model!r} is given by its axles "
                              "and bodies")
    out = _merge(GENERIC_VEHICLE_DEFAULTS, given, "vehicle")
    axles = out["axles"]
    if not isinstance(axles, list) or not axles:
        raise ConfigError("vehicle.axles", axles, f"vehicle {model!r} needs a list of axles "
                          "[{offset: 0.0, load: ...}, ...] (or model quarter_car | moving_force)")
    clean = []
    for i, axle in enumerate(axles):
        key = f"vehicle.axles[{i}]"
        axle = _section(key, axle, AXLE_KEYS, ("offset",))
        row = {"offset": axle["offset"], "load": axle.get("load")}
        if axle.get("suspension") is not None:
            row["suspension"] = {"damping": 0.0, **_section(
                f"{key}.suspension", axle["suspension"], SUSPENSION_KEYS, ("stiffness",))}
        if axle.get("wheel") is not None:
            row["wheel"] = {"damping": 0.0, **_section(
                f"{key}.wheel", axle["wheel"], WHEEL_KEYS, ("mass", "stiffness"))}
        clean.append(row)
    out["axles"] = clean
    bodies = out["bodies"] or []
    if not isinstance(bodies, list):
        raise ConfigError("vehicle.bodies", bodies, "must be a list of {mass, axles, ...}")
    out["bodies"] = [{"position": None, "pitch_inertia": None,
                      **_section(f"vehicle.bodies[{b}]", body, BODY_KEYS, ("mass",))}
                     for b, body in enumerate(bodies)]
    for b, body in enumerate(out["bodies"]):
        if not isinstance(body.get("axles"), list) or not body["axles"]:
            raise ConfigError(f"vehicle.bodies[{b}].axles", body.get("axles"),
                              "a body needs a list of the axles that hold it, e.g. [0, 1]")
    return out


def build_vehicle(section: Mapping[str, Any]) -> Vehicle:
    """Vehicle from a resolved ``vehicle`` section (see :func:`resolve_vehicle`)."""
    model = section["model"]
    if model == "quarter_car":
        return Vehicle.quarter_car(section["mass"], section["stiffness"], section["damping"],
                                   section["speed"])
    if model == "moving_force":
        # the flat keys stay validated as in the first wave (stiffness, damping unused)
        Suspension(section["stiffness"], section["damping"], where="vehicle")
        return Vehicle.moving_force(section["mass"], section["speed"])
    axles = []
    for i, a in enumerate(section["axles"]):
        key = f"vehicle.axles[{i}]"
        susp = a.get("suspension")
        wheel = a.get("wheel")
        axles.append(Axle(
            a["offset"], a.get("load"),
            None if susp is None else Suspension(susp["stiffness"], susp["damping"],
                                                 where=f"{key}.suspension"),
            None if wheel is None else Wheel(wheel["mass"], wheel["stiffness"],
                                             wheel["damping"], where=f"{key}.wheel")))
    bodies = tuple(Body(b["mass"], tuple(b["axles"]), b["position"], b["pitch_inertia"])
                   for b in section["bodies"])
    return Vehicle(model, section["speed"], tuple(axles), bodies)


def controller_defaults(kind: object) -> dict[str, Any]:
    """Documented defaults of one controller kind (without ``kind``)."""
    if kind == "fuzzy":
        from vbi.control.fuzzy_law import FUZZY_DEFAULTS

        return copy.deepcopy(FUZZY_DEFAULTS)
    if kind not in CONTROLLER_DEFAULTS:
        raise ConfigError(
            "controller.kind", kind, f"must be one of {[*CONTROLLER_DEFAULTS, 'fuzzy']}"
        )
    return copy.deepcopy(CONTROLLER_DEFAULTS[kind])


def build_controller(cfg: Mapping[str, Any]) -> object:
    """Controller spec from a resolved ``controller`` section."""
    params = {k: v for k, v in cfg.items() if k not in ("kind", "name")}
    kind = cfg["kind"]
    if kind == "passive":
        return Passive()
    if kind == "skyhook":
        return Skyhook(**params)
    if kind == "pd":
        return PD(**params)
    from vbi.control.fuzzy_law import Fuzzy

    return Fuzzy.from_config(params)


def scenario_from_config(config: Mapping | None = None) -> Scenario:
    """Validated Scenario from a nested config mapping (defaults fill the gaps)."""
    r = resolve(config)
    return scenario_from_resolved(r)


def solver_arguments(section: Mapping[str, Any]) -> dict[str, Any]:
    """A resolved ``solver`` section without the work limits (the Solver's fields)."""
    return {k: v for k, v in section.items() if k not in SOLVER_LIMITS}


def scenario_from_resolved(r: Mapping[str, Any]) -> Scenario:
    """Scenario from an already resolved mapping (see :func:`resolve`)."""
    bridge = Bridge(**r["bridge"])
    vehicle = build_vehicle(r["vehicle"])
    tmds = build_devices(bridge, r["tmd"]["devices"])  # tuned devices against its modes
    solver = Solver(**solver_arguments(r["solver"]))
    return Scenario(bridge, vehicle, tmds, build_controller(r["controller"]), solver,
                    build_road(r.get("road", {"kind": "smooth"})))
