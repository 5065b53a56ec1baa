"""The shipped Hydra tree ``vbi/conf`` as the one source of every default.

The paper's case (bridge, vehicle, solver, output), the TMD layouts (Table 1 is
``tmd/paper.yaml``) and each controller's parameters are written once, in the YAML that
``vbi-sweep`` composes; :mod:`vbi.config`, :mod:`vbi.model`, :mod:`vbi.vehicle` and
:mod:`vbi.control` read them from here instead of keeping copies (docs/architecture.md
says why the YAML and not Python dataclasses). The files are parsed with OmegaConf, as
Hydra parses them (``1.0e4`` is a float, not the string PyYAML 1.1 would make of it), once
per process; every call returns a fresh copy that the caller may change.
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path
from typing import Any

CONF_DIR = Path(__file__).resolve().parent / "conf"
#: sections of the primary config that describe one scenario (the rest drive a sweep)
PHYSICS_SECTIONS = ("bridge", "vehicle", "tmd", "controller", "solver", "output", "road")


@functools.cache
def _load(relative: str) -> Any:
    from omegaconf import OmegaConf

    return OmegaConf.to_container(OmegaConf.load(CONF_DIR / relative), resolve=True)


def option(group: str, name: str) -> dict[str, Any]:
    """One option of a config group, as plain dicts and lists.

    Parameters
    ----------
    group : the group's directory under ``vbi/conf`` (``tmd``, ``controller``, ...)
    name : the option's file name without ``.yaml`` (``paper``, ``fuzzy``, ...)
    """
    return copy.deepcopy(_load(f"{group}/{name}.yaml"))


def options(group: str) -> tuple[str, ...]:
    """The option names of a config group, sorted.

    Parameters
    ----------
    group : the group's directory under ``vbi/conf``
    """
    return tuple(sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml")))


def default_options() -> dict[str, str]:
    """Group -> option chosen by the primary config's defaults list (``vehicle: quarter_car``)."""
    chosen: dict[str, str] = {}
    for entry in _load("config.yaml")["defaults"]:
        if isinstance(entry, dict):
            chosen.update({str(k): str(v) for k, v in entry.items()})
    return chosen


def paper_case() -> dict[str, Any]:
    """The single-scenario sections of the primary config with its default options
    filled in: the paper's case, exactly what ``vbi-sweep`` composes without overrides."""
    primary = _load("config.yaml")
    chosen = default_options()
    return {name: option(name, chosen[name]) if name in chosen else copy.deepcopy(primary[name])
            for name in PHYSICS_SECTIONS}
