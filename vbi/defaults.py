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
from collections.abc import Callable
from pathlib import Path
from typing import Any

CONF_DIR = Path(__file__).resolve().parent / "conf"
#: sections of the primary config that describe one scenario (the rest drive a sweep)
PHYSICS_SECTIONS = ("bridge", "vehicle", "tmd", "controller", "solver", "output", "road")


@functools.cache
def _load(relative: str) -> Any:
    from omegaconf import OmegaConf

    return OmegaConf.to_container(OmegaConf.load(CONF_DIR / relative), resolve=True)


def read_option(root: Path, group: str, name: str) -> dict[str, Any]:
    """An option file ``root/group/name.yaml`` as plain data (see :func:`extended`).

    Parameters
    ----------
    root : the config tree (a folder laid out like ``vbi/conf``)
    group : the group's directory (``vehicle``, ``tmd``, ...)
    name : the option's file name without ``.yaml``
    """
    from omegaconf import OmegaConf

    def read(relative: str) -> Any:
        return OmegaConf.to_container(OmegaConf.load(Path(root) / relative), resolve=True)

    return extended(read, group, name)


def extended(read: Callable[[str], Any], group: str, name: str) -> dict[str, Any]:
    """Option ``group/name`` with the one defaults-list form Hydra calls extending a
    config: ``defaults: [other, _self_]`` names options of the same group, merged in
    order, the file's own keys where ``_self_`` stands (last if it is not listed), as
    Hydra composes them. ``vehicle/moving_force.yaml`` extends ``quarter_car`` this way, so
    the quarter car's values are written once.

    Parameters
    ----------
    read : ``relative path -> plain data`` of one file of the tree
    group : the group's directory (``vehicle``, ``tmd``, ...)
    name : the option's file name without ``.yaml``

    Raises
    ------
    ValueError
        For any other defaults-list entry (a group override, a package): compose those
        with Hydra.
    """
    own = dict(read(f"{group}/{name}.yaml") or {})
    if "defaults" not in own:
        return own
    entries = list(own.pop("defaults") or [])
    if "_self_" not in entries:
        entries.append("_self_")
    from omegaconf import OmegaConf

    parts = []
    for entry in entries:
        if entry == "_self_":
            parts.append(own)
        elif isinstance(entry, str) and "/" not in entry and "@" not in entry:
            parts.append(extended(read, group, entry))
        else:
            raise ValueError(f"{group}/{name}.yaml: defaults entry {entry!r} is not an "
                             "option of the same group; compose it with Hydra")
    return OmegaConf.to_container(OmegaConf.merge(*parts), resolve=True)


def option(group: str, name: str) -> dict[str, Any]:
    """One option of a config group, as plain dicts and lists (an option that extends
    another, see :func:`extended`, with the other's keys merged in).

    Parameters
    ----------
    group : the group's directory under ``vbi/conf`` (``tmd``, ``controller``, ...)
    name : the option's file name without ``.yaml`` (``paper``, ``fuzzy``, ...)
    """
    return copy.deepcopy(extended(_load, group, name))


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
