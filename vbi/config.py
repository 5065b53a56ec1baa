"""Nested configuration mapping (dict or OmegaConf DictConfig) -> validated Scenario.

Keys left out take the defaults below (the paper's case); unknown keys are errors
that name the full dotted path. Knows nothing of Hydra beyond accepting a DictConfig.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from vbi.control import LAWS, Controller, controller_defaults
from vbi.defaults import option, paper_case
from vbi.engine.batch import check_vehicle_window
from vbi.engine.moving_force import band_setting
from vbi.engine.scenario import Scenario, Solver
from vbi.errors import ConfigError, check_keys, check_number
from vbi.model import Bridge
from vbi.road import build_road, resolve_road
from vbi.tuning import build_devices, resolve_device
from vbi.vehicle import FLAT_MODELS, Axle, Body, Suspension, Vehicle, Wheel

#: the paper's case, read from the shipped config tree (vbi/conf/config.yaml and the
#: options its defaults list picks): the one source, see docs/architecture.md
DEFAULTS: dict[str, Any] = paper_case()
#: a vehicle given by its axles (any model name outside FLAT_MODELS)
GENERIC_VEHICLE_DEFAULTS: dict[str, Any] = {"model": None, "speed": DEFAULTS["vehicle"]["speed"],
                                            "axles": None, "bodies": []}
AXLE_KEYS = ("offset", "load", "suspension", "wheel")
SUSPENSION_KEYS = ("stiffness", "damping")
WHEEL_KEYS = ("mass", "stiffness", "damping")
BODY_KEYS = ("mass", "pitch_inertia", "position", "axles", "bodies", "suspension")

#: the paper's Table 1 (vbi/conf/tmd/paper.yaml)
PAPER_TMD_DEVICES: list[dict[str, Any]] = option("tmd", "paper")["devices"]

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
    """Merge a (partial) nested config onto DEFAULTS, checking every key.

    Parameters
    ----------
    config : the given (partial) config; None for the paper's case
    """
    given = to_plain(config) if config is not None else {}
    if not isinstance(given, Mapping):
        raise ConfigError("<config>", given, "must be a mapping")
    given = {k: v for k, v in given.items() if k not in PIPELINE_SECTIONS}
    ctrl = given.get("controller", {}) or {}
    if not isinstance(ctrl, Mapping):
        raise ConfigError("controller", ctrl, "must be a mapping")
    kind = ctrl.get("kind", DEFAULTS["controller"]["kind"])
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
    merged["output"]["acceleration_band"] = band_setting(
        merged["output"]["acceleration_band"], "output.acceleration_band")
    check_vehicle_window(merged["output"]["vehicle_window"])
    return merged


def check_points(points: Any) -> list[float]:
    """``output.points``: a non-empty list of distinct span fractions in [0, 1].

    Parameters
    ----------
    points : the given ``output.points``
    """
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
    ``moving_force``, or (any other model name) an axle list and optional bodies.

    Parameters
    ----------
    given : the given ``vehicle`` section (None: the defaults)
    """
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
    out["bodies"] = [_body(b, body) for b, body in enumerate(bodies)]
    return out


def _body(b: int, given: Any) -> dict[str, Any]:
    """One resolved body: on axles, or on bodies through a secondary suspension."""
    key = f"vehicle.bodies[{b}]"
    # the keys of a body on bodies only when given: a body on axles resolves as before
    body = {"position": None, "pitch_inertia": None,
            **_section(key, given, BODY_KEYS, ("mass",))}
    if body.get("bodies"):
        if not isinstance(body["bodies"], list):
            raise ConfigError(f"{key}.bodies", body["bodies"], "must be a list of the "
                              "indices of the bodies that hold it, e.g. [1, 2]")
        body.setdefault("axles", [])
        if body.get("suspension") is not None:
            body["suspension"] = {"damping": 0.0, **_section(
                f"{key}.suspension", body["suspension"], SUSPENSION_KEYS, ("stiffness",))}
    elif not isinstance(body.get("axles"), list) or not body["axles"]:
        raise ConfigError(f"{key}.axles", body.get("axles"), "a body needs a list of the "
                          "axles that hold it, e.g. [0, 1] (or of the bodies: bodies: [1, 2])")
    return body


def build_vehicle(section: Mapping[str, Any]) -> Vehicle:
    """Vehicle from a resolved ``vehicle`` section (see :func:`resolve_vehicle`).

    A sweep builds the same vehicle at many speeds: the speed-free part (validated axles,
    bodies and matrices, which do not depend on the speed) is built once per distinct
    section and copied with each speed (an HSLM-A train's 50 axles cost ~1 ms each time).

    Parameters
    ----------
    section : the resolved ``vehicle`` section
    """
    rest = {k: v for k, v in section.items() if k != "speed"}
    try:
        key = json.dumps(rest, sort_keys=True)
    except (TypeError, ValueError):  # not plain data: build it directly
        return _build_vehicle(section)
    template = _VEHICLES.get(key)
    if template is None:
        vehicle = _build_vehicle(section)
        _VEHICLES[key] = vehicle
        while len(_VEHICLES) > _VEHICLE_CACHE:
            _VEHICLES.pop(next(iter(_VEHICLES)))
        return vehicle
    return vehicle_at_speed(template, section["speed"])


def vehicle_at_speed(vehicle: Vehicle, speed: Any) -> Vehicle:
    """A copy of ``vehicle`` at ``speed`` [m/s] (checked as ``vehicle.speed``): its axles,
    bodies and matrices shared, which do not depend on the speed.

    Parameters
    ----------
    vehicle : a built vehicle
    speed : the new speed [m/s]
    """
    vehicle = copy.copy(vehicle)
    object.__setattr__(vehicle, "speed", check_number("vehicle.speed", speed))
    return vehicle


#: speed-free vehicles by their section (JSON), oldest first; see build_vehicle
_VEHICLES: dict[str, Vehicle] = {}
_VEHICLE_CACHE = 64


def _build_vehicle(section: Mapping[str, Any]) -> Vehicle:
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
    bodies = tuple(Body(b["mass"], tuple(b["axles"]), b["position"], b["pitch_inertia"],
                        tuple(b.get("bodies") or ()), _secondary_suspension(b.get("suspension"), i))
                   for i, b in enumerate(section["bodies"]))
    return Vehicle(model, section["speed"], tuple(axles), bodies)


def _secondary_suspension(given: Mapping[str, Any] | None, b: int) -> Suspension | None:
    """The secondary Suspension of body b (None for a body on axles)."""
    if given is None:
        return None
    return Suspension(given["stiffness"], given["damping"],
                      where=f"vehicle.bodies[{b}].suspension")


def build_controller(cfg: Mapping[str, Any]) -> Controller:
    """The controller of a resolved ``controller`` section (its law's class).

    Parameters
    ----------
    cfg : the section, with ``kind`` naming a law of :data:`vbi.control.LAWS`
    """
    params = {k: v for k, v in cfg.items() if k not in ("kind", "name")}
    return LAWS[cfg["kind"]].from_config(params)


def scenario_from_config(config: Mapping | None = None) -> Scenario:
    """Validated Scenario from a nested config mapping (defaults fill the gaps).

    Parameters
    ----------
    config : the given (partial) config; None for the paper's case
    """
    r = resolve(config)
    return scenario_from_resolved(r)


def solver_arguments(section: Mapping[str, Any]) -> dict[str, Any]:
    """A resolved ``solver`` section without the work limits (the Solver's fields).

    Parameters
    ----------
    section : the resolved ``solver`` section
    """
    return {k: v for k, v in section.items() if k not in SOLVER_LIMITS}


#: resolved section -> its object; the tmd section stays its device list until the bridge
#: is known (:func:`vbi.tuning.build_devices` tunes the devices against its modes). The
#: one recipe: :func:`scenario_from_resolved` and the sweep grid both build with it.
SECTION_BUILDERS: dict[str, Callable[[Mapping[str, Any]], Any]] = {
    "bridge": lambda section: Bridge(**section),
    "vehicle": build_vehicle,
    "tmd": lambda section: section["devices"],
    "solver": lambda section: Solver(**solver_arguments(section)),
    "controller": build_controller,
    "road": build_road,
}


def scenario_from_parts(parts: Mapping[str, Any], tmds: tuple) -> Scenario:
    """The Scenario of built sections (:data:`SECTION_BUILDERS`) and tuned devices.

    Parameters
    ----------
    parts : section name -> its built object
    tmds : the TMDs, resolved against ``parts["bridge"]``
    """
    return Scenario(parts["bridge"], parts["vehicle"], tmds, parts["controller"],
                    parts["solver"], parts["road"])


def scenario_from_resolved(r: Mapping[str, Any]) -> Scenario:
    """Scenario from an already resolved mapping (see :func:`resolve`).

    Parameters
    ----------
    r : the resolved config (every section present)
    """
    parts = {name: build(r[name]) for name, build in SECTION_BUILDERS.items()}
    return scenario_from_parts(parts, build_devices(parts["bridge"], parts["tmd"]))
