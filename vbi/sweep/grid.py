"""The sweep grid: axes parsed from ``sweep.axes``, chunks, and scenarios built per chunk.

``sweep.axes`` is nested like the config it varies. A leaf is either

- a **leaf axis** on a config value (``vehicle.speed``, ``bridge.n_modes``,
  ``tmd.devices.0.span_fraction`` - list indices are path components), or
- a **group axis** on a whole section that is a config group (``tmd``,
  ``controller``): its values are option names, and each option's file replaces the
  section for that slice of the grid.

Each axis is one dimension named after the last component of its path. Axes whose
values change :meth:`vbi.engine.Scenario.structure` are *structural*: they get chunk
size 1, so every chunk (= one Dask task = one ``run_batch`` call) shares one structure.

The driver never builds the whole grid: :meth:`Grid.scenarios` builds one region's
scenarios (on a worker) from the base config and the region's axis values.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from vbi.config import (
    SECTION_BUILDERS,
    resolve,
    scenario_from_parts,
    scenario_from_resolved,
    to_plain,
    vehicle_at_speed,
)
from vbi.engine import Scenario
from vbi.errors import ConfigError
from vbi.sweep.axes import AxisValues, Scalar, coordinate_array, describe, parse_values
from vbi.tuning import build_devices

#: Config sections that describe a scenario (the others are pipeline settings).
PHYSICS_SECTIONS = ("bridge", "vehicle", "tmd", "controller", "solver", "output", "road")
#: Sections that cannot carry an axis.
UNSWEPT_SECTIONS = ("output", "sweep", "store", "cluster", "hydra", "report")
#: Dims the dataset uses for shapes; an axis may not take these names.
RESERVED_DIMS = ("mode", "tmd_index", "time", "point", "body")
#: Reserved key under a group section's axes that holds the group axis's option names
#: when leaf axes of the same section sit beside it (``sweep.axes.vehicle.option``).
GROUP_OPTIONS_KEY = "option"
#: Sweep-layer keys of ``output`` that a single scenario does not know.
OUTPUT_SWEEP_KEYS = ("history_dt",)

#: Units and long names of the config values an axis can vary.
AXIS_ATTRS: dict[str, tuple[str, str]] = {
    "bridge.length": ("m", "span length L"),
    "bridge.youngs_modulus": ("Pa", "Young's modulus E"),
    "bridge.second_moment": ("m^4", "second moment of area I"),
    "bridge.mass_per_length": ("kg/m", "bridge mass per length mu"),
    "bridge.damping": ("N s/m^2", "bridge viscous damping per metre c_eq"),
    "bridge.n_modes": ("1", "number of bridge modes"),
    "vehicle": ("", "vehicle (conf/vehicle option)"),
    "vehicle.model": ("", "vehicle model"),
    "vehicle.mass": ("kg", "vehicle body mass"),
    "vehicle.stiffness": ("N/m", "suspension stiffness"),
    "vehicle.damping": ("N s/m", "suspension damping"),
    "vehicle.speed": ("m/s", "vehicle speed"),
    "tmd": ("", "TMD layout (conf/tmd option)"),
    "tmd.span_fraction": ("1", "position x / L"),
    "tmd.mass": ("kg", "mass"),
    "tmd.stiffness": ("N/m", "stiffness"),
    "tmd.damping": ("N s/m", "damping"),
    "tmd.mass_ratio": ("1", "mass ratio to the tuned mode's effective modal mass"),
    "tmd.tune.frequency_ratio": ("1", "tuning frequency ratio f_t / f_j"),
    "tmd.tune.damping_ratio": ("1", "damping ratio zeta_t"),
    "controller": ("", "controller (conf/controller option)"),
    "controller.sky_damping": ("N s/m", "skyhook damping"),
    "controller.force_limit": ("N", "actuator force limit"),
    "controller.time_constant": ("s", "actuator time constant"),
    "controller.kp": ("N/m", "proportional gain"),
    "controller.kd": ("N s/m", "derivative gain"),
    "controller.signal": ("", "feedback signal"),
    "solver.dt": ("s", "largest RK4 time step"),
    "solver.free_vibration": ("s", "free-vibration time after the exit"),
    "solver.convective": ("", "convective contact-velocity term included"),
    "solver.steps_per_period": ("1", "RK4 steps per period of the fastest rate"),
    "road": ("", "road profile (conf/road option)"),
    "road.class": ("", "ISO 8608 road class"),
    "road.seed": ("1", "random road seed (Monte Carlo sample)"),
    "road.approach": ("m", "road ridden before the span"),
    "road.points_per_wavelength": ("1", "road table points per shortest wavelength"),
    "road.amplitude": ("m", "harmonic road amplitude"),
    "road.wavelength": ("m", "harmonic road wavelength"),
}

Path = tuple[str | int, ...]
OptionLoader = Callable[[str, str], Mapping[str, Any]]


@dataclass(frozen=True)
class Axis:
    """One sweep dimension.

    Attributes
    ----------
    path : config path of the varied value (``("vehicle", "speed")``) or of the
        section a group axis replaces (``("tmd",)``)
    values : the coordinate values (plain scalars; option names for a group axis); a
        tuple, or :class:`vbi.sweep.axes.AxisValues` for a range string
    spec : the axis as written in the config (a list or a range string)
    group : True for a group axis
    options : group axis only - option name -> that option's section
    structural : True if the values change ``Scenario.structure()`` (chunk size 1)
    """

    path: Path
    values: Sequence[Scalar]
    spec: Any = None
    group: bool = False
    options: Mapping[str, Any] = field(default_factory=dict, compare=False)
    structural: bool = False

    @property
    def key(self) -> str:
        """Dotted config path, ``tmd.devices.0.span_fraction``."""
        return ".".join(map(str, self.path))

    @property
    def dim(self) -> str:
        """The dataset dimension: the last path component."""
        return str(self.path[-1])

    @property
    def size(self) -> int:
        return len(self.values)

    @property
    def numeric(self) -> bool:
        """Numbers (not booleans, not strings)."""
        if isinstance(self.values, AxisValues):
            return True
        return all(isinstance(v, int | float) and not isinstance(v, bool) for v in self.values)

    def coordinate(self) -> np.ndarray:
        """The values as a coordinate array."""
        return coordinate_array(self.values)

    def attrs(self) -> dict[str, str]:
        """``units``, ``long_name`` and ``config_path`` of the coordinate."""
        lookup = self.key
        prefix = ""
        if self.path[0] == "tmd" and len(self.path) >= 4:
            lookup = ".".join(["tmd", *map(str, self.path[3:])])
            prefix = f"TMD {self.path[2]} "
        units, long_name = AXIS_ATTRS.get(lookup, ("" if not self.numeric else "1", self.key))
        return {"units": units, "long_name": prefix + long_name, "config_path": self.key}

    def describe(self) -> str:
        return describe(self.values, self.spec)


@dataclass(frozen=True)
class Grid:
    """The whole sweep: base config, axes, chunking and the common output shapes.

    Small and picklable: it is what every Dask task receives.

    Attributes
    ----------
    base : the resolved physics config (:func:`vbi.config.resolve` of the composed one)
    axes : the dimensions, in ``sweep.axes`` order
    chunks : chunk size per dimension (one chunk = one task)
    histories : write time histories
    time_step, n_time : the common history time axis (``n_time`` = 0 without histories)
    n_tmd : largest number of TMDs in any layout (size of ``tmd_index``)
    n_modes : largest ``bridge.n_modes`` (size of ``mode``)
    explicit_dt : some scenario has an explicit ``solver.dt``
    points : ``output.points``, the deck output points (size of ``point``)
    n_body : size of ``body`` for the per-body peaks and histories (0: no vehicle needs
        them)
    n_axle, n_suspension : sizes of ``axle`` and ``suspension`` for the per-part histories
        (0: no histories, or no vehicle has more than one body, axle or suspension)
    """

    base: Mapping[str, Any]
    axes: tuple[Axis, ...]
    chunks: tuple[int, ...] = ()
    histories: bool = False
    time_step: float = 0.0
    n_time: int = 0
    n_tmd: int = 0
    n_modes: int = 1
    explicit_dt: bool = False
    points: tuple[float, ...] = (0.5,)
    n_body: int = 0
    n_axle: int = 0
    n_suspension: int = 0

    # -- shape -------------------------------------------------------------------------
    @property
    def dims(self) -> tuple[str, ...]:
        return tuple(a.dim for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(a.size for a in self.axes)

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    @property
    def vehicle_window(self) -> str:
        """``output.vehicle_window`` of the base config (the window of the vehicle's peaks)."""
        return self.base["output"].get("vehicle_window", "run")

    @property
    def chunk_grid(self) -> tuple[int, ...]:
        """Number of chunks along each dim."""
        return tuple(-(-n // c) for n, c in zip(self.shape, self.chunks, strict=True))

    @property
    def n_chunks(self) -> int:
        return math.prod(self.chunk_grid)

    def chunk_region(self, chunk: int) -> tuple[slice, ...]:
        """Slices of chunk number ``chunk`` (C order over the chunk grid)."""
        position = np.unravel_index(chunk, self.chunk_grid)
        return tuple(slice(int(p) * c, min(int(p) * c + c, n))
                     for p, c, n in zip(position, self.chunks, self.shape, strict=True))

    def axis(self, dim: str) -> Axis:
        for a in self.axes:
            if a.dim == dim:
                return a
        raise KeyError(dim)

    # -- configs and scenarios -----------------------------------------------------------
    def point_config(self, index: Sequence[int]) -> dict[str, Any]:
        """The (unresolved) config of one grid point."""
        cfg = copy.deepcopy(dict(self.base))
        for axis, i in zip(self.axes, index, strict=True):
            value = axis.values[i]
            if axis.group:
                cfg[axis.path[0]] = copy.deepcopy(to_plain(axis.options[value]))
            else:
                set_path(cfg, axis.path, value)
        return cfg

    def scenario(self, index: Sequence[int]) -> Scenario:
        """The validated scenario of one grid point (resolves the whole config)."""
        return scenario_from_resolved(resolve(self.point_config(index)))

    def describe_point(self, index: Sequence[int]) -> str:
        return ", ".join(f"{a.dim}={a.values[i]}" for a, i in zip(self.axes, index, strict=True))

    def scenarios(self, region: Sequence[slice]) -> list[Scenario]:
        """Scenarios of a region in C order, built without resolving each one.

        The config is resolved once per combination of group-axis values; leaf-axis
        values are then patched into copies of the resolved sections (which is what
        :func:`vbi.config.resolve` does with them), and each section's object (Bridge,
        Vehicle, TMDs, Solver, controller) is built once per distinct set of its values,
        exactly as :func:`vbi.config.scenario_from_resolved` builds them.
        """
        group_dims = [k for k, a in enumerate(self.axes) if a.group]
        by_section = {name: [k for k, a in enumerate(self.axes)
                             if not a.group and a.path[0] == name] for name in SECTION_BUILDERS}
        resolved: dict[tuple[int, ...], dict[str, Any]] = {}
        cache: dict[tuple, Any] = {}
        # a vehicle whose only leaf axis is its speed is built once per group and copied
        # at each speed (vbi.config.vehicle_at_speed, what build_vehicle does after its
        # first build, without keying each patched section)
        vehicle_dims = by_section["vehicle"]
        by_speed = (len(vehicle_dims) == 1
                    and self.axes[vehicle_dims[0]].path == ("vehicle", "speed"))
        out = []
        for index in itertools.product(*(range(s.start, s.stop) for s in region)):
            gkey = tuple(index[k] for k in group_dims)
            base = resolved.get(gkey)
            if base is None:
                base = resolved[gkey] = self._resolve_groups(index, group_dims)
            parts, keys = {}, {}
            for name, dims in by_section.items():
                key = keys[name] = (name, gkey, *(index[k] for k in dims))
                part = cache.get(key)
                if part is None and name == "vehicle" and by_speed:
                    template = cache.get(("vehicle at a speed", gkey))
                    if template is not None:
                        speed = self.axes[dims[0]].values[index[dims[0]]]
                        part = cache[key] = vehicle_at_speed(template, speed)
                if part is None:
                    section = base[name]
                    if dims:
                        holder = {name: section}
                        copied: set[Path] = set()
                        for k in dims:
                            axis = self.axes[k]
                            _set_copy_on_write(holder, axis.path, axis.values[index[k]], copied)
                        section = holder[name]
                    part = cache[key] = SECTION_BUILDERS[name](section)
                    if name == "vehicle" and by_speed:
                        cache[("vehicle at a speed", gkey)] = part
                parts[name] = part
            # tuned devices depend on the bridge's modes: built once per (bridge, layout)
            tkey = ("tmds", keys["bridge"], keys["tmd"])
            tmds = cache.get(tkey)
            if tmds is None:
                tmds = cache[tkey] = build_devices(parts["bridge"], parts["tmd"])
            out.append(scenario_from_parts(parts, tmds))
        return out

    def _resolve_groups(self, index: Sequence[int], group_dims: Sequence[int]) -> dict[str, Any]:
        cfg = copy.deepcopy(dict(self.base))
        for k in group_dims:
            axis = self.axes[k]
            cfg[axis.path[0]] = copy.deepcopy(to_plain(axis.options[axis.values[index[k]]]))
        return resolve(cfg)


# ---------------------------------------------------------------------------------------
# path helpers
def set_path(cfg: Any, path: Path, value: Any) -> None:
    """Set ``cfg[p0][p1]...`` (dicts and lists) to ``value`` in place."""
    node = cfg
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value


def _set_copy_on_write(root: dict, path: Path, value: Any, copied: set[Path]) -> None:
    node = root
    for depth, key in enumerate(path[:-1]):
        child = node[key]
        here = path[: depth + 1]
        if here not in copied:
            child = dict(child) if isinstance(child, Mapping) else list(child)
            node[key] = child
            copied.add(here)
        node = child
    node[path[-1]] = value


def _lookup(cfg: Any, path: Path, axis_key: str, raw: Any) -> Any:
    """Walk ``path`` in ``cfg``; ConfigError naming the first missing component."""
    node = cfg
    for depth, key in enumerate(path):
        where = ".".join(map(str, path[:depth])) or "the config"
        if isinstance(node, Mapping):
            if key not in node:
                have = ", ".join(sorted(map(str, node)))
                raise ConfigError(axis_key, raw, f"{'.'.join(map(str, path[:depth + 1]))} is "
                                  f"not a config key ({where} has: {have})")
        elif isinstance(node, list):
            if not isinstance(key, int) or not 0 <= key < len(node):
                raise ConfigError(axis_key, raw, f"{where} has {len(node)} entries, so "
                                  f"{key!r} is not one of them (use an index 0..{len(node) - 1})")
        else:
            raise ConfigError(axis_key, raw, f"{where} is a value, not a section")
        node = node[key]
    return node


# ---------------------------------------------------------------------------------------
# sweep.axes -> axes
def split_base(config: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(physics sections for :func:`vbi.config.resolve`, sweep-only output keys)."""
    plain = to_plain(config)
    base = {k: copy.deepcopy(v) for k, v in plain.items()
            if k not in ("sweep", "store", "cluster", "hydra", "report")}
    extra: dict[str, Any] = {}
    output = base.get("output")
    if isinstance(output, Mapping):
        output = dict(output)
        for key in OUTPUT_SWEEP_KEYS:
            if key in output:
                extra[key] = output.pop(key)
        base["output"] = output
    return base, extra


def collect_axes(axes_cfg: Any, resolved: Mapping[str, Any], load_option: OptionLoader
                 ) -> list[Axis]:
    """Parse ``sweep.axes`` against the resolved base config.

    Parameters
    ----------
    axes_cfg : the ``sweep.axes`` mapping
    resolved : the resolved base config (every key a scenario has)
    load_option : ``(group, option) -> section``; raises ConfigError for an unknown
        group or option

    Raises
    ------
    ConfigError
        Unknown path, empty axis, bad range string, a section that cannot be swept, or
        two axes sharing a dimension name.
    """
    axes_cfg = to_plain(axes_cfg) if axes_cfg is not None else {}
    if not isinstance(axes_cfg, Mapping):
        raise ConfigError("sweep.axes", axes_cfg, "must be a mapping nested like the config, "
                          "e.g. {vehicle: {speed: [60, 90]}}")
    out: list[Axis] = []
    _walk(axes_cfg, (), resolved, load_option, out)
    if not out:
        raise ConfigError("sweep.axes", axes_cfg, "no axes: give at least one, e.g. "
                          "sweep.axes.vehicle.speed=[90]")
    dims: dict[str, str] = {}
    for axis in out:
        if axis.dim in RESERVED_DIMS:
            raise ConfigError(f"sweep.axes.{axis.key}", axis.spec,
                              f"dimension name {axis.dim!r} is reserved for the dataset")
        if axis.dim in dims:
            raise ConfigError(f"sweep.axes.{axis.key}", axis.spec,
                              f"two axes would share the dimension {axis.dim!r}: "
                              f"{dims[axis.dim]} and {axis.key}; sweep only one of them")
        dims[axis.dim] = axis.key
    return out


def _walk(node: Mapping, path: Path, resolved: Mapping, load_option: OptionLoader,
          out: list[Axis]) -> None:
    target = _lookup(resolved, path, "sweep.axes." + ".".join(map(str, path)), node) if path \
        else resolved
    for raw_key, value in node.items():
        key: str | int = raw_key
        if isinstance(target, list):
            try:
                key = int(raw_key)
            except (TypeError, ValueError):
                key = raw_key
        sub = (*path, key)
        dotted = ".".join(map(str, sub))
        if not path and str(raw_key) in UNSWEPT_SECTIONS:
            raise ConfigError(f"sweep.axes.{dotted}", value,
                              f"{raw_key} settings cannot be swept")
        if isinstance(value, Mapping):
            if not path and GROUP_OPTIONS_KEY in value:
                # the group's options beside leaf axes of the same section:
                # sweep.axes.vehicle: {option: [a, b], speed: [...]}
                out.append(_make_axis(sub, value[GROUP_OPTIONS_KEY], resolved, load_option))
                value = {k: v for k, v in value.items() if k != GROUP_OPTIONS_KEY}
            if value:
                _lookup(resolved, sub, f"sweep.axes.{dotted}", value)
                _walk(value, sub, resolved, load_option, out)
            continue
        out.append(_make_axis(sub, value, resolved, load_option))


def _make_axis(path: Path, raw: Any, resolved: Mapping, load_option: OptionLoader) -> Axis:
    key = "sweep.axes." + ".".join(map(str, path))
    current = _lookup(resolved, path, key, raw)
    values = parse_values(key, raw)
    if isinstance(current, Mapping):
        if len(path) != 1:
            raise ConfigError(key, raw, f"{'.'.join(map(str, path))} is a section; sweep its "
                              "values (a config group is swept by option name at the top level)")
        if not all(isinstance(v, str) for v in values):
            raise ConfigError(key, raw, f"{path[0]} is a config group: its axis takes option "
                              f"names, e.g. sweep.axes.{path[0]}=[a,b]")
        options = {}
        for option in values:
            section = load_option(str(path[0]), str(option))
            options[option] = to_plain(section)
        return Axis(path, tuple(values), raw, group=True, options=options)
    if isinstance(current, list):
        raise ConfigError(key, raw, f"{'.'.join(map(str, path))} is a list; sweep one entry's "
                          f"value, e.g. sweep.axes.{'.'.join(map(str, path))}.0.<key>=[...]")
    if path[-1] in ("name", "kind"):
        raise ConfigError(key, raw, f"{'.'.join(map(str, path))} is a label; sweep the group "
                          f"instead, e.g. sweep.axes.{path[0]}=[a,b]")
    return Axis(path, values if isinstance(values, AxisValues) else tuple(values), raw)


def plan_chunks(shape: Sequence[int], structural: Sequence[bool], target: int,
                first: Mapping[int, int] | None = None) -> tuple[int, ...]:
    """Chunk sizes: 1 along structural dims, about ``target`` scenarios per chunk.

    The dims of ``first`` (dim -> the most it may take) are filled first, then the other
    non-structural dims in axis order (the first gets as much as it can); a dim that must
    be split is split into equal pieces.

    Parameters
    ----------
    shape : the grid's shape
    structural : per dim, whether its values change the structure
    target : scenarios per chunk
    first : dims filled before the others, each at most its value (a Monte Carlo grid's
        seeds, so that a chunk holds many seeds of a speed: vbi.engine.lanes)
    """
    if len(shape) != len(structural):
        raise ValueError(f"shape {tuple(shape)} and structural {tuple(structural)} differ "
                         "in length")
    first = {k: c for k, c in (first or {}).items() if 0 <= k < len(shape)}
    chunks = [1] * len(shape)
    remaining = max(1, int(target))
    order = [*first, *(k for k in range(len(shape)) if k not in first)]
    for k in order:
        n = min(shape[k], first.get(k, shape[k]))
        if structural[k] or remaining <= 1:
            c = 1
        elif shape[k] <= remaining and n == shape[k]:
            c = shape[k]
        else:
            pieces = -(-shape[k] // min(n, remaining))
            c = -(-shape[k] // pieces)
        chunks[k] = int(c)
        if not structural[k]:
            remaining = max(1, remaining // c)
    return tuple(chunks)


def with_chunks(grid: Grid, chunks: Sequence[int]) -> Grid:
    """The same grid with other chunk sizes (an existing store's)."""
    return replace(grid, chunks=tuple(int(c) for c in chunks))
