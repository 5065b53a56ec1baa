"""Validate a sweep config and plan it: the driver's whole job before any work starts.

What guarantees that *every* scenario is valid without building them all? Each
physical check in :mod:`vbi.model`, :mod:`vbi.control` and :class:`vbi.engine.Solver`
looks at one config value at a time; the only cross-value checks are

1. :class:`vbi.engine.Scenario`'s "an actuator needs a body" (vehicle model x
   controller kind, both structural), and
2. the RK4 stability bound of an explicit ``solver.dt``, which depends on every value.

So the driver builds and checks (a) every value of every axis once (the other axes at
their first value), (b) every combination of the structural axes' values, and (c) the
corners of the numeric axes (each at its min or max) within each structural
combination; with automatic time steps (``solver.dt: null``, the default) that covers
every scenario. Only when some ``solver.dt`` is explicit does it check the step of
every scenario, chunk by chunk (bounded memory, ~10 us a scenario). The corners also
give the longest run and the smallest step, for the common history time axis.

A range-string axis longer than :data:`LINE_LIMIT` values (``linspace(10,200,10**7)``) is
checked in (a) at :data:`LINE_BLOCK` evenly spaced values, both ends included, plus a
vectorized check that its values are whole numbers where the config value is an
integer: its values are monotone and every check vbi makes on one value is an interval
(finite, > 0, >= 0, <= 1, a whole number), so the ends decide them; the sample guards the
rest. That keeps a 10^7-scenario ``--dry-run`` to seconds and ~8 bytes a value.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from vbi import limits
from vbi.config import resolve, to_plain
from vbi.engine import Scenario, lanes
from vbi.engine.batch import check_kernel_band, is_force_train
from vbi.errors import ConfigError, check_keys, check_number
from vbi.results import per_body, per_part_histories
from vbi.sweep.axes import AxisValues, value_count
from vbi.sweep.grid import (
    SECTION_BUILDERS,
    Grid,
    OptionLoader,
    collect_axes,
    plan_chunks,
    split_base,
)
from vbi.sweep.lock import STALE_AFTER
from vbi.tuning import build_devices

#: Corners per structural combination are enumerated up to 2**MAX_CORNER_AXES.
MAX_CORNER_AXES = 10
#: Values of one axis built at a time while checking it.
LINE_BLOCK = 4096
#: A range-string axis longer than this is checked at LINE_BLOCK sample values.
LINE_LIMIT = 4 * LINE_BLOCK
#: Bytes of history one task may hold (its chunk is shrunk to fit).
HISTORY_TASK_BYTES = 128 * 2**20
#: Default ``sweep.max_scenarios``: a grid a laptop's driver plans in seconds (about 30
#: bytes of axis values and one status byte per scenario; raise it for a cluster).
MAX_SCENARIOS = 1_000_000
SWEEP_KEYS = {"axes", "chunk_size", "retries", "progress", "max_scenarios"}
STORE_KEYS = {"path", "mode", "lock_stale_after"}
STORE_MODES = ("resume", "overwrite")


@dataclass(frozen=True)
class Plan:
    """A validated grid plus what the driver needs to schedule it.

    Attributes
    ----------
    grid : the grid every task receives
    settings : ``sweep`` settings (chunk_size, retries, progress)
    store : ``store`` settings (path, mode)
    cost : estimated work per scenario for each structural combination, keyed by the
        indices along the structural dims (for task priorities)
    checked : number of scenarios the driver built to validate the grid
    """

    grid: Grid
    settings: Mapping[str, Any]
    store: Mapping[str, Any]
    cost: Mapping[tuple[int, ...], float] = field(default_factory=dict)
    checked: int = 0
    history_dt: float | None = None

    def spec(self) -> dict[str, Any]:
        """What the results depend on (see :func:`vbi.sweep.store.spec`)."""
        from vbi.sweep.store import sweep_spec

        return sweep_spec(self.grid, self.history_dt)

    @property
    def structural_dims(self) -> list[int]:
        return [k for k, a in enumerate(self.grid.axes) if a.structural]

    def chunk_cost(self, chunk: int) -> float:
        """Estimated work of one chunk (scenarios x steps x state size)."""
        region = self.grid.chunk_region(chunk)
        key = tuple(region[k].start for k in self.structural_dims)
        n = math.prod(s.stop - s.start for s in region)
        return n * self.cost.get(key, 1.0)


def _int_setting(key: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(key, value, f"must be an integer >= {minimum}")
    return value


def _count_setting(key: str, value: Any) -> int:
    """A count that may be written ``1e7``."""
    number = check_number(key, value, minimum=1.0, strict=False)
    if not number.is_integer():
        raise ConfigError(key, value, "must be a whole number >= 1")
    return int(number)


def check_settings(config: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Validated ``sweep`` (without axes) and ``store`` sections."""
    sweep = dict(config.get("sweep") or {})
    check_keys("sweep", sweep, SWEEP_KEYS)
    settings = {
        "chunk_size": _int_setting("sweep.chunk_size", sweep.get("chunk_size", 2000), 1),
        "retries": _int_setting("sweep.retries", sweep.get("retries", 2), 0),
        "progress": sweep.get("progress", True),
        "max_scenarios": _count_setting("sweep.max_scenarios",
                                        sweep.get("max_scenarios", MAX_SCENARIOS)),
    }
    if not isinstance(settings["progress"], bool):
        raise ConfigError("sweep.progress", settings["progress"], "must be true or false")
    store = dict(config.get("store") or {})
    check_keys("store", store, STORE_KEYS)
    path = store.get("path", "results/sweep.zarr")
    if not isinstance(path, str) or not path.strip():
        raise ConfigError("store.path", path, "must be a non-empty path")
    mode = store.get("mode", "resume")
    if mode not in STORE_MODES:
        raise ConfigError("store.mode", mode, f"must be one of {list(STORE_MODES)}")
    stale = check_number("store.lock_stale_after", store.get("lock_stale_after", STALE_AFTER),
                         unit=" [s]")
    return settings, {"path": path, "mode": mode, "lock_stale_after": stale}


def _history_dt(value: Any) -> float | None:
    return check_number("output.history_dt", value, allow_none=True, unit=" [s]")


def _build(grid: Grid, index: Sequence[int], phase: str) -> Scenario:
    try:
        return grid.scenario(index)
    except ConfigError as exc:
        if phase == "value" or len(grid.axes) == 1:
            raise
        raise ConfigError(exc.key, exc.value,
                          f"{exc.reason} (at {grid.describe_point(index)})") from None
    except (ImportError, TypeError, KeyError) as exc:
        raise ConfigError("sweep.axes", grid.describe_point(index),
                          f"cannot build this scenario: {exc}") from None


def _check_points(grid: Grid, points: Sequence[tuple[int, ...]], phase: str,
                  seen: dict[tuple[int, ...], Scenario]) -> None:
    for index in points:
        if index not in seen:
            seen[index] = _build(grid, index, phase)


def _check_line(grid: Grid, k: int, extent: list[float],
                limit: tuple[float, float, bool] | None = None) -> set[tuple]:
    """Build every value of axis ``k`` (the others at their first value), in blocks.

    Uses the per-chunk builder, so a long axis costs ~15 us a value and bounded memory.
    Returns the set of structures seen; updates ``extent`` = [smallest step, longest run].
    """
    axis = grid.axes[k]
    if isinstance(axis.values, AxisValues) and axis.size > LINE_LIMIT:
        return _check_long_line(grid, k, extent, limit)
    structures: set[tuple] = set()
    size = axis.size
    for start in range(0, size, LINE_BLOCK):
        region = tuple(slice(start, min(start + LINE_BLOCK, size)) if j == k else slice(0, 1)
                       for j in range(len(grid.axes)))
        try:
            block = grid.scenarios(region)
        except (ImportError, TypeError, KeyError) as exc:
            raise ConfigError(f"sweep.axes.{grid.axes[k].key}", grid.axes[k].spec,
                              f"cannot build its scenarios: {exc}") from None
        for s in block:
            structures.add(s.structure())
        try:
            steps = _steps(block, limit)
        except _OverLimit as over:
            index = [0] * len(grid.axes)
            index[k] = start + next(i for i, s in enumerate(block) if s is over.scenario)
            raise over.at(grid, index) from None
        except ConfigError as exc:
            bad = _first_unstable(block)
            index = [0] * len(grid.axes)
            index[k] = start + bad
            raise ConfigError(exc.key, exc.value,
                              f"{exc.reason} (at {grid.describe_point(index)})") from None
        extent[0] = min(extent[0], *(v[0] for v in steps.values()))
        extent[1] = max(extent[1], *(v[1] for v in steps.values()))
    return structures


def _check_long_line(grid: Grid, k: int, extent: list[float],
                     limit: tuple[float, float, bool] | None) -> set[tuple]:
    """:func:`_check_line` for a long range axis: whole numbers where the config holds an
    integer (every value, vectorized), then the scenarios at LINE_BLOCK evenly spaced
    values, both ends included (see the module docstring)."""
    axis = grid.axes[k]
    array = axis.values.array
    current = _base_value(grid, axis)
    if isinstance(current, int) and not isinstance(current, bool) and array.dtype.kind == "f":
        fractional = np.flatnonzero(array != np.floor(array))
        if fractional.size:
            raise ConfigError(axis.key, float(array[fractional[0]]),
                              f"must be a whole number (the axis sweep.axes.{axis.key}="
                              f"{axis.describe()} has fractional values)")
    sample = np.unique(np.linspace(0, axis.size - 1, LINE_BLOCK).round().astype(np.int64))
    sub = replace(axis, values=AxisValues(array[sample]))
    grid = replace(grid, axes=tuple(sub if j == k else a for j, a in enumerate(grid.axes)))
    return _check_line(grid, k, extent, limit)


def _base_value(grid: Grid, axis: Any) -> Any:
    node: Any = grid.base
    for key in axis.path:
        try:
            node = node[key]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def _corner_points(grid: Grid, structural: Sequence[int]) -> list[tuple[int, ...]]:
    numeric = [k for k, a in enumerate(grid.axes)
               if k not in structural and a.numeric and a.size > 1]
    extremes = {k: (int(np.argmin(grid.axes[k].values)), int(np.argmax(grid.axes[k].values)))
                for k in numeric}
    if len(numeric) > MAX_CORNER_AXES:
        corner_sets = [tuple(extremes[k][0] for k in numeric),
                       tuple(extremes[k][1] for k in numeric)]
    else:
        corner_sets = list(itertools.product(*(extremes[k] for k in numeric)))
    points = []
    for combo in itertools.product(*(range(grid.axes[k].size) for k in structural)):
        for corner in corner_sets:
            index = [0] * len(grid.axes)
            for k, i in zip(structural, combo, strict=True):
                index[k] = i
            for k, i in zip(numeric, corner, strict=True):
                index[k] = i
            points.append(tuple(index))
    return points


class _OverLimit(Exception):
    """A scenario above a work limit (its refusal still lacks the grid point)."""

    def __init__(self, scenario: Scenario, error: ConfigError) -> None:
        super().__init__(str(error))
        self.scenario, self.error = scenario, error

    def at(self, grid: Grid, index: Sequence[int]) -> ConfigError:
        e = self.error
        return ConfigError(e.key, e.value, e.reason.replace(
            "; raise", f" (at {grid.describe_point(index)}); raise", 1))


def _check_work(group: Sequence[Scenario], st: Any, limit: tuple[float, float, bool] | None
                ) -> None:
    """Raise _OverLimit for the first scenario of ``group`` above the work limits."""
    if limit is None:
        return
    max_steps, max_memory, histories = limit
    work = limits.from_steps(group, st, histories)
    i = limits.first_over(work, max_steps, max_memory)
    if i is not None:
        raise _OverLimit(group[i], limits.refusal(work, i, max_steps, max_memory))


def _steps(scenarios: Sequence[Scenario], limit: tuple[float, float, bool] | None = None
           ) -> dict[int, tuple[float, float, float]]:
    """id -> (smallest step, run duration, steps) for each scenario, grouped by structure.

    With ``limit`` = (max_steps, max_memory, histories), a scenario above either limit
    raises :class:`_OverLimit` (before its overflowing step count is used).
    """
    groups: dict[tuple, list[Scenario]] = {}
    for s in scenarios:
        groups.setdefault(s.structure(), []).append(s)
    out = {}
    for group in groups.values():
        with np.errstate(all="ignore"):  # extreme but finite inputs may overflow the bound
            st = limits.steps(group)
        _check_work(group, st, limit)
        for j, s in enumerate(group):
            dts = [st.dt_on[j]] + ([st.dt_free[j]] if st.n_free[j] > 0 else [])
            duration = st.duration[j]
            out[id(s)] = (float(min(dts)), float(duration), float(st.n_on[j] + st.n_free[j]))
    return out


def _state_size(s: Scenario) -> int:
    vm = s.vehicle.matrices
    return 2 * s.bridge.n_modes + 2 * len(s.tmds) + 2 * vm.n_dofs + len(vm.suspension_axle)


def _part_sizes(scenarios: Sequence[Scenario], histories: bool) -> dict[str, int]:
    """Sizes of ``body`` (per-body peaks; with histories, per-part histories too),
    ``axle`` and ``suspension`` (per-part histories) over the base scenarios."""
    sizes = {"n_body": max((len(s.vehicle.bodies) for s in scenarios if per_body(s)),
                           default=0), "n_axle": 0, "n_suspension": 0}
    if histories:
        # the exact moving-force path has no per-part histories: sprung vehicles only
        parts = [s.vehicle for s in scenarios if s.vehicle.has_body and per_part_histories(s)]
        if parts:
            sizes["n_body"] = max(sizes["n_body"], *(len(v.bodies) for v in parts))
            sizes["n_axle"] = max(v.n_axles for v in parts)
            sizes["n_suspension"] = max(len(v.matrices.suspension_axle) for v in parts)
    return sizes


def build_plan(config: Mapping[str, Any], load_option: OptionLoader) -> Plan:
    """Parse, validate and chunk a composed sweep config.

    Parameters
    ----------
    config : the composed config (physics sections, ``sweep``, ``store``, ...)
    load_option : ``(group, option) -> section`` for group axes

    Returns
    -------
    Plan

    Raises
    ------
    ConfigError
        For the first problem found, naming the key and the value.
    """
    config = to_plain(config)  # numpy scalars and arrays become plain values, once
    settings, store = check_settings(config)
    base, extra = split_base(config)
    history_dt = _history_dt(extra.get("history_dt"))
    axes_cfg = (config.get("sweep") or {}).get("axes")
    check_grid_size(axes_cfg, settings["max_scenarios"])
    resolved = resolve(base)
    axes = collect_axes(axes_cfg, resolved, load_option)
    check_base(resolved, axes)
    grid = Grid(resolved, tuple(axes), chunks=(1,) * len(axes),
                histories=bool(resolved["output"]["histories"]))
    limit = (*limits.limits_of(resolved["solver"]), grid.histories)
    seen: dict[tuple[int, ...], Scenario] = {}
    extent = [math.inf, 0.0]  # smallest step, longest run over the axis lines
    structural = [k for k in range(len(grid.axes))
                  if len(_check_line(grid, k, extent, limit)) > 1]
    _check_points(grid, [tuple(0 for _ in axes)], "value", seen)
    grid = replace(grid, axes=tuple(replace(a, structural=k in structural)
                                    for k, a in enumerate(grid.axes)))
    combos = [tuple(dict(zip(structural, c, strict=True)).get(k, 0) for k in range(len(axes)))
              for c in itertools.product(*(range(axes[k].size) for k in structural))]
    _check_points(grid, combos, "combination", seen)
    _check_points(grid, _corner_points(grid, structural), "corner", seen)
    _check_band(grid, seen)
    steps = _checked_steps(grid, seen, limit)
    cost: dict[tuple[int, ...], float] = {}
    for index, s in seen.items():
        key = tuple(index[k] for k in structural)
        cost[key] = max(cost.get(key, 0.0), steps[id(s)][2] * _state_size(s))
    grid = _shaped(grid, list(seen.values()), steps, extent, history_dt, settings["chunk_size"])
    plan = Plan(grid, settings, store, cost, checked=len(seen), history_dt=history_dt)
    if grid.explicit_dt:
        check_every_step(grid, limit)
    return plan


def _checked_steps(grid: Grid, seen: Mapping[tuple[int, ...], Scenario],
                   limit: tuple[float, float, bool]) -> dict[int, tuple[float, float, float]]:
    """:func:`_steps` of the checked scenarios; an error names the grid point."""
    try:
        return _steps(list(seen.values()), limit)
    except _OverLimit as over:
        index = next(i for i, sc in seen.items() if sc is over.scenario)
        raise over.at(grid, index) from None
    except ConfigError:
        for index, s in seen.items():
            try:
                limits.steps([s])
            except ConfigError as exc:
                raise ConfigError(exc.key, exc.value,
                                  f"{exc.reason} (at {grid.describe_point(index)})") from None
        raise


def _check_band(grid: Grid, seen: Mapping[tuple[int, ...], Scenario]) -> None:
    """``output.acceleration_band`` against every checked scenario the RK4 kernel runs
    (whose ``deck_acc_max`` sums every mode); the corners bound the band edge and the
    highest mode (both monotone in the numeric axes)."""
    band = grid.base["output"]["acceleration_band"]
    for index, s in seen.items():
        if band is None or is_force_train(s):
            continue
        try:
            check_kernel_band([s], band)
        except ConfigError as exc:
            raise ConfigError(exc.key, exc.value,
                              f"{exc.reason} (at {grid.describe_point(index)})") from None


def _shaped(grid: Grid, scenarios: Sequence[Scenario], steps: Mapping[int, tuple],
            extent: Sequence[float], history_dt: float | None, chunk_size: int) -> Grid:
    """The grid with its chunks and the dataset's common shapes (TMDs, modes, bodies, the
    history time axis) from the checked scenarios."""
    n_tmd = max(len(s.tmds) for s in scenarios)
    n_modes = max(s.bridge.n_modes for s in scenarios)
    explicit_dt = any(s.solver.dt is not None for s in scenarios)
    parts = _part_sizes(scenarios, grid.histories)
    time_step, n_time = 0.0, 0
    target = chunk_size
    if grid.histories:
        time_step = history_dt or min(extent[0], *(v[0] for v in steps.values()))
        longest = max(extent[1], *(v[1] for v in steps.values()))
        n_time = math.ceil(longest / time_step - 1e-9) + 1
        per_scenario = 8 * n_time * (7 + n_tmd + 2 * parts["n_body"] + parts["n_axle"]
                                     + parts["n_suspension"])
        target = max(1, min(target, HISTORY_TASK_BYTES // per_scenario))
    # a Monte Carlo grid's seeds first, up to a lane group: a chunk holds many seeds of a
    # speed, which share their smooth run and fine grid (vbi.engine.lanes)
    seeds = {k: lanes.MAX_LANES for k, a in enumerate(grid.axes) if a.path == ("road", "seed")}
    chunks = plan_chunks(grid.shape, [a.structural for a in grid.axes], target, seeds)
    return replace(grid, chunks=chunks, time_step=float(time_step), n_time=n_time,
                   n_tmd=n_tmd, n_modes=n_modes, explicit_dt=explicit_dt,
                   points=tuple(grid.base["output"]["points"]), **parts)


def check_grid_size(axes_cfg: Any, max_scenarios: int) -> int:
    """The number of scenarios the axes span, counted without building any value.

    Raises
    ------
    ConfigError
        Above ``sweep.max_scenarios``, with the count and each axis's length.
    """
    sizes: dict[str, int] = {}

    def walk(node: Any, prefix: str) -> None:
        for key, value in node.items():
            path = f"{prefix}{key}"
            if isinstance(value, Mapping):
                walk(value, path + ".")
            else:
                sizes[path] = value_count(value)

    if isinstance(axes_cfg, Mapping):
        walk(axes_cfg, "")
    total = math.prod(sizes.values())
    if total > max_scenarios:
        shape = " x ".join(f"{k} {n:,}" for k, n in sizes.items())
        raise ConfigError("sweep.max_scenarios", max_scenarios,
                          f"the grid has {total:,} scenarios ({shape}); raise "
                          "sweep.max_scenarios to run it (the driver plans about 10^5 "
                          "scenarios a second and keeps ~30 bytes of each in memory)")
    return total


def check_base(resolved: Mapping[str, Any], axes: Sequence[Any] = ()) -> None:
    """Build every section of the base config alone, so that each given value is checked,
    also those an axis replaces in every scenario (a valid one then only draws a warning:
    :func:`shadowed_overrides`). Tuned TMDs are built against the base bridge unless an
    axis varies the bridge (then each scenario's tuning is checked with its own)."""
    built = {name: build(resolved[name]) for name, build in SECTION_BUILDERS.items()}
    if not any(a.path[0] == "bridge" for a in axes):
        build_devices(built["bridge"], built["tmd"])
    limits.limits_of(resolved["solver"])


def shadowed_overrides(overrides: Sequence[str], grid: Grid) -> list[str]:
    """Warnings for command-line overrides whose value an axis replaces in every scenario.

    ``vehicle.speed=50`` under a ``vehicle.speed`` axis, or ``controller=pd`` /
    ``controller.kp=1e4`` under a ``controller`` group axis.
    """
    out = []
    for text in overrides:
        key, sep, _ = text.lstrip("+~").partition("=")
        if not sep or key.split(".")[0] in ("sweep", "store", "cluster", "hydra", "report"):
            continue
        for axis in grid.axes:
            if key == axis.key or key.startswith(axis.key + "."):
                out.append(f"{text}: the axis sweep.axes.{axis.key}={axis.describe()} "
                           "replaces this value in every scenario")
                break
    return out


def check_every_step(grid: Grid, limit: tuple[float, float, bool] | None = None) -> None:
    """Stability of an explicit ``solver.dt`` (and the work limits) for every scenario,
    one chunk at a time."""
    for chunk in range(grid.n_chunks):
        region = grid.chunk_region(chunk)
        scenarios = grid.scenarios(region)
        try:
            st = limits.steps(scenarios)
            _check_work(scenarios, st, limit)
        except _OverLimit as over:
            bad = next(i for i, s in enumerate(scenarios) if s is over.scenario)
            point = np.unravel_index(bad, [s.stop - s.start for s in region])
            index = tuple(int(s.start + p) for s, p in zip(region, point, strict=True))
            raise over.at(grid, index) from None
        except ConfigError as exc:
            bad = _first_unstable(scenarios)
            point = np.unravel_index(bad, [s.stop - s.start for s in region])
            index = tuple(int(s.start + p) for s, p in zip(region, point, strict=True))
            raise ConfigError(exc.key, exc.value,
                              f"{exc.reason} (at {grid.describe_point(index)})") from None


def _first_unstable(scenarios: Sequence[Scenario]) -> int:
    for i, s in enumerate(scenarios):
        try:
            limits.steps([s])
        except ConfigError:
            return i
    return 0  # pragma: no cover - the batch failed, so one of them does


def resolved_config(config: Mapping[str, Any]) -> dict[str, Any]:
    """The composed config with its physics resolved (every default filled in)."""
    plain = to_plain(config)
    base, extra = split_base(plain)
    out = resolve(base)
    out["output"].update(extra)
    for section in ("sweep", "store", "cluster"):
        if section in plain:
            out[section] = plain[section]
    return out


def file_option_loader(conf_dir: str | None = None) -> OptionLoader:
    """``(group, option) -> section`` reading ``<conf_dir>/<group>/<option>.yaml`` directly.

    For use without Hydra (notebooks, tests); ``conf_dir`` defaults to the package's
    ``vbi/conf``. An option may extend another of its group (``defaults: [other, _self_]``,
    :func:`vbi.defaults.read_option`); no other defaults lists.

    Parameters
    ----------
    conf_dir : the config tree's folder (laid out like ``vbi/conf``); None: the package's
    """
    from pathlib import Path

    from vbi.defaults import CONF_DIR, read_option

    root = Path(conf_dir) if conf_dir else CONF_DIR

    def load(group: str, option: str) -> dict[str, Any]:
        folder = root / group
        if not folder.is_dir():
            groups = sorted(p.name for p in root.iterdir() if p.is_dir())
            raise ConfigError(f"sweep.axes.{group}", option,
                              f"{group} is not a config group (groups: {', '.join(groups)})")
        path = folder / f"{option}.yaml"
        if not path.is_file():
            options = sorted(p.stem for p in folder.glob("*.yaml"))
            raise ConfigError(f"sweep.axes.{group}", option, f"no option {option!r} in "
                              f"conf/{group} (available: {', '.join(options)})")
        try:
            return read_option(root, group, option)
        except ValueError as exc:
            raise ConfigError(f"sweep.axes.{group}", option, str(exc)) from None

    return load
