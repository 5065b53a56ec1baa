"""The report of a sweep store: what to draw, the figures, the critical-speed table and the
Markdown summary (``vbi-report`` parses its arguments and calls :func:`make_plan` and
:func:`write_report`; see docs/analysis.md for the files written).
"""

from __future__ import annotations

import json
import os
import re
import shutil
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from vbi.analysis._validate import (
    coord_values,
    is_numeric,
    mask_unfinished,
    match_label,
    require_dim,
    require_var,
    select,
    sweep_dims,
)
from vbi.analysis.coverage import coverage_line, coverage_table, incomplete
from vbi.analysis.figinfo import describe_figure
from vbi.analysis.htmlindex import FigureEntry, write_index
from vbi.analysis.labels import BASELINES, dim_label, short_label
from vbi.analysis.maps import peak_response_map, reduction_map
from vbi.analysis.plots import (
    plot_category_map,
    plot_critical_speed_curves,
    plot_mode_convergence,
    plot_peak_envelope,
    plot_reduction_map,
    plot_speed_map,
    save_figures,
)
from vbi.analysis.stats import MONTE_CARLO_DIM, band_curve, plot_band
from vbi.analysis.store_reader import StoreError
from vbi.analysis.tables import critical_speed_table, markdown_table
from vbi.analysis.tmd import has_layouts, plot_tmd_envelope

MAIN_VARIABLES = ("daf", "midspan_acc_max", "body_acc_max")
MAX_SUMMARY_ROWS = 200
FORMATS = ("png", "svg", "pdf")
#: The variable a limit given without one applies to (deck acceleration, e.g. 3.5 m/s^2).
DEFAULT_LIMIT_VAR = "midspan_acc_max"
#: Largest magnitude of a numeric axis value that figures can place (edges, ranges).
MAX_AXIS_MAGNITUDE = 1e100


def default_out_dir(store: str | Path) -> Path:
    """``<store parent>/report/<store name>`` with a ``.zarr`` suffix dropped (for a store
    on an object store: ``./report/<store name>``).

    Parameters
    ----------
    store : path or URL of the sweep store
    """
    from vbi.sweep.location import locate

    where = locate(store)
    store = Path(where.root).resolve() if where.local else Path.cwd() / where.name()
    name = store.stem if store.suffix == ".zarr" else store.name
    return store.parent / "report" / name


def parse_selection(items: Sequence[str]) -> dict[str, str]:
    """``["tmd=paper", "n_modes=4"]`` -> ``{"tmd": "paper", "n_modes": "4"}``.

    Parameters
    ----------
    items : the ``--sel`` arguments, each DIM=VALUE
    """
    sel: dict[str, str] = {}
    for item in items:
        dim, sep, value = item.partition("=")
        if not sep or not dim or not value:
            raise ValueError(f"--sel expects DIM=VALUE, got {item!r}")
        sel[dim.strip()] = value.strip()
    return sel


def parse_limits(items: Sequence[str], variables: Sequence[str]) -> dict[str, float]:
    """``["3.5", "daf=1.5"]`` -> ``{"midspan_acc_max": 3.5, "daf": 1.5}``.

    Parameters
    ----------
    items : the ``--limit`` arguments, each [VAR=]NUMBER (in the variable's units)
    variables : the reported variables (a limit on another one is refused)
    """
    limits: dict[str, float] = {}
    for item in items:
        var, sep, value = item.rpartition("=")
        var = var.strip() if sep else DEFAULT_LIMIT_VAR
        try:
            number = float(value)
        except ValueError:
            raise ValueError(f"--limit expects [VAR=]NUMBER, got {item!r}") from None
        if not np.isfinite(number):
            raise ValueError(f"--limit {item!r}: the limit must be a finite number")
        if var not in variables:
            raise ValueError(
                f"--limit {item!r}: {var} is not reported (reported: {', '.join(variables)})"
            )
        limits[var] = number
    return limits


def parse_formats(text: str) -> tuple[str, ...]:
    """``"png,svg"`` -> ``("png", "svg")``, each one of :data:`FORMATS`.

    Parameters
    ----------
    text : the ``--format`` argument, comma-separated
    """
    formats = tuple(f.strip().lower().lstrip(".") for f in text.split(",") if f.strip())
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise ValueError(f"--format {text!r}: choose from {', '.join(FORMATS)}")
    return formats


def check_axes(ds: xr.Dataset, dims: Sequence[str]) -> None:
    """Refuse numeric sweep coordinates that no figure can place (inf, NaN, 1e308).

    Parameters
    ----------
    ds : the store
    dims : its sweep dimensions

    Raises
    ------
    ValueError
        Naming the dimension and the value.
    """
    for dim in dims:
        if dim not in ds.coords:
            continue
        values = np.asarray(ds[dim].values)
        if not is_numeric(values):
            continue
        x = values.astype(float)
        bad = x[~np.isfinite(x) | (np.abs(x) > MAX_AXIS_MAGNITUDE)]
        if bad.size:
            raise ValueError(
                f"dimension {dim!r} holds {bad[0]!r}, which cannot be drawn on an axis "
                f"(numeric labels must be finite and within +-{MAX_AXIS_MAGNITUDE:g})"
            )


def _slug(*parts: Any) -> str:
    return "_".join(re.sub(r"[^A-Za-z0-9._-]+", "-", str(p)).strip("-") for p in parts)


@dataclass
class ReportPlan:
    """What the report will draw, validated against the store before any work starts.

    Parameters
    ----------
    variables : the reported variables
    speed_dim : the speed dimension, None if the store has none
    sel : dimension -> the label selected everywhere
    maps : (x, y) dimensions of each peak map
    reductions : (dim, option, baseline) of each reduction map
    dims : the store's sweep dimensions
    limits : variable -> limit line (in its units)
    formats : figure file formats
    """

    variables: list[str]
    speed_dim: str | None
    sel: dict[str, Any]
    maps: list[tuple[str, str]]
    reductions: list[tuple[str, Any, Any]]
    dims: list[str] = field(default_factory=list)
    limits: dict[str, float] = field(default_factory=dict)
    formats: tuple[str, ...] = ("png",)


def make_plan(
    ds: xr.Dataset,
    variables: Sequence[str] | None,
    speed_dim: str,
    speed_dim_given: bool,
    map_dims: Sequence[str] | None,
    sel: dict[str, str],
    limits: Sequence[str] = (),
    formats: str = "png",
) -> ReportPlan:
    """Check every name against the store and decide which figures to draw.

    Parameters
    ----------
    ds : the store
    variables : variables to report; None for those of :data:`MAIN_VARIABLES` present
    speed_dim : name of the speed dimension
    speed_dim_given : whether the user named it (then it must exist)
    map_dims : (x, y) of the one peak map to draw, or None for the automatic ones
    sel : dimension -> label to select everywhere (matched against the store's labels)
    limits : ``--limit`` arguments ([VAR=]NUMBER, see :func:`parse_limits`)
    formats : ``--format`` argument (see :func:`parse_formats`)

    Raises
    ------
    ValueError
        For an unknown variable, dimension or label (one line, naming it).
    """
    if variables is None:
        variables = [v for v in MAIN_VARIABLES if v in ds.data_vars]
        if not variables:
            raise StoreError(
                f"the store has none of the main variables {', '.join(MAIN_VARIABLES)}"
                f"; pass --var (it has: {', '.join(map(str, ds.data_vars))})"
            )
    first = require_var(ds, variables[0])
    for var in variables:
        require_var(ds, var)
    dims = sweep_dims(ds)
    check_axes(ds, dims)
    labels = {}
    for dim, value in sel.items():
        require_dim(first, dim)
        labels[dim] = match_label(first, dim, value)
    if speed_dim in labels:
        raise ValueError(f"--sel cannot select the speed dimension {speed_dim!r}")
    if speed_dim not in first.dims:
        if speed_dim_given:
            require_dim(first, speed_dim)
        speed: str | None = None
    else:
        speed = speed_dim
    free = [d for d in dims if d in first.dims and d not in labels and d != speed]
    # numerical-resolution dims go last: they are selected at their best value in maps
    free.sort(key=lambda d: d == "n_modes")
    return ReportPlan(
        list(variables), speed, labels, _choose_maps(first, free, speed, map_dims, labels),
        _reductions(first, free), dims, parse_limits(limits, list(variables)),
        parse_formats(formats),
    )


def _choose_maps(first: xr.DataArray, free: Sequence[str], speed: str | None,
                 map_dims: Sequence[str] | None, labels: dict[str, Any]) -> list[tuple[str, str]]:
    """The given map, or speed x each numeric dim and the first two option dims."""
    if map_dims is not None:
        x, y = map_dims
        for d in (x, y):
            require_dim(first, d)
        if x == y or x in labels or y in labels:
            raise ValueError(f"--map needs two different, unselected dimensions, got {x} {y}")
        return [(x, y)]
    maps: list[tuple[str, str]] = []
    drawn = [d for d in free if first.sizes[d] > 1]
    numeric = [d for d in drawn if is_numeric(coord_values(first, d)) and d != MONTE_CARLO_DIM]
    numeric.sort(key=lambda d: d != "n_modes")  # the most telling map first
    options = [d for d in drawn if d not in numeric]
    if speed is not None:
        maps.extend((speed, d) for d in numeric)
    if len(options) >= 2:
        maps.append((options[0], options[1]))
    return maps


def _reductions(first: xr.DataArray, free: Sequence[str]) -> list[tuple[str, Any, Any]]:
    """(dim, option, baseline) for each option of a free dim that has a baseline."""
    reductions = []
    for dim, base in BASELINES.items():
        if dim in free:
            options = [str(v) for v in first[dim].values]
            if base in options:
                reductions.extend((dim, opt, base) for opt in options if opt != base)
    return reductions


def _auto_sel(ds: xr.Dataset, var: str, keep: Sequence[str], plan: ReportPlan) -> dict[str, Any]:
    """User selection plus n_modes at its largest value when n_modes is not drawn."""
    sel = dict(plan.sel)
    da = ds[var]
    if "n_modes" in da.dims and "n_modes" not in keep and "n_modes" not in sel:
        sel["n_modes"] = int(np.max(da["n_modes"].values))
    return sel


def _reduction_axes(ds: xr.Dataset, var: str, dim: str, plan: ReportPlan) -> list[str]:
    others = [
        d
        for d in ds[var].dims
        if d in plan.dims and d != dim and d not in plan.sel and d != "n_modes"
    ]
    axes = []
    if plan.speed_dim is not None:
        axes.append(plan.speed_dim)
    preferred = [d for d in others if d in BASELINES] + [d for d in others if d not in BASELINES]
    axes.extend(d for d in preferred if d not in axes)
    return axes[:2]


def _complete(ds: xr.Dataset, var: str, keep: Sequence[str], sel: dict[str, Any]) -> xr.DataArray:
    """True where every scenario under a cell of a (keep) map is done."""
    da = select(mask_unfinished(ds, ds[var]), sel)
    other = [d for d in da.dims if d not in keep]
    ok = da.notnull().all(other) if other else da.notnull()
    return ok.transpose(*reversed(list(keep))).compute()


def _speed_of_max(ds: xr.Dataset, var: str, keep: Sequence[str], sel: dict[str, Any],
                  speed_dim: str | None) -> xr.DataArray | None:
    """Speed [m/s] at which each cell's maximum occurs (None without a speed dim)."""
    if speed_dim is None or speed_dim in keep:
        return None
    da = select(mask_unfinished(ds, ds[var]), sel)
    other = [d for d in da.dims if d not in (*keep, speed_dim)]
    with np.errstate(invalid="ignore"):
        worst = da.max(other, skipna=True) if other else da
    worst = worst.fillna(-np.inf).compute()
    at = worst[speed_dim][worst.argmax(speed_dim)]
    return at.where(np.isfinite(worst.max(speed_dim))).transpose(*reversed(list(keep)))


GREY = " Grey: pending or failed scenarios (never bridged)."
#: (file stem, figure factory, caption) of one figure
Spec = tuple[str, Any, str]


def _figure_specs(ds: xr.Dataset, plan: ReportPlan, var: str) -> list[Spec]:
    """(file stem, figure factory, caption) of every figure for one variable."""
    specs = _speed_specs(ds, plan, var) if plan.speed_dim is not None else []
    return specs + _map_specs(ds, plan, var) + _reduction_specs(ds, plan, var)


def _limit_text(plan: ReportPlan, var: str) -> str:
    limit = plan.limits.get(var)
    return f" Dash-dotted red: the limit {limit:g}." if limit is not None else ""


def _speed_specs(ds: xr.Dataset, plan: ReportPlan, var: str) -> list[Spec]:
    """Curves, envelope, Monte Carlo band and mode convergence against speed."""
    da = ds[var]
    sym = short_label(da, var)
    limit = plan.limits.get(var)
    lim = _limit_text(plan, var)
    speed = plan.speed_dim
    specs: list[Spec] = []
    specs.append((
        f"curves_{_slug(var)}",
        lambda: plot_critical_speed_curves(ds, var, speed, sel=plan.sel or None, limit=limit),
        f"{sym} against speed, one panel per n_modes where it is swept; colour and line "
        "style for the other dims (beyond 8 lines: the range over all curves plus the "
        "highest, lowest and baseline curves). Top-axis ticks: analytic critical speeds "
        "2f_jL (paper) and 2f_jL/j (single-load resonance) for the modes of the panel; "
        "lower axis: alpha = v/(2f1L). Dot: each curve's maximum; hollow triangle: a "
        "maximum at an end of the speed range (the true peak may lie beyond)." + GREY + lim,
    ))
    others = [d for d in da.dims if d in plan.dims and d != speed and d not in plan.sel]
    if others:
        specs.append((
            f"envelope_{_slug(var)}",
            lambda: plot_peak_envelope(ds, var, speed, sel=plan.sel or None, limit=limit),
            f"Worst case of {sym} over {', '.join(others)} against speed (one line per "
            "n_modes where swept), and the range at the finest model. Speeds with a "
            "pending or failed scenario are left out (the worst case would be "
            "understated)." + lim,
        ))
    if MONTE_CARLO_DIM in others and da.sizes[MONTE_CARLO_DIM] > 1:
        specs.append((
            f"band_{_slug(var)}",
            lambda: plot_band(band_curve(ds.sel(plan.sel) if plan.sel else ds, var,
                                         speed_dim=speed), speed_dim=speed),
            f"Monte Carlo statistics of {sym} over the {da.sizes[MONTE_CARLO_DIM]} road "
            "seeds against speed: the mean (line) and the central 95 % band (shaded, "
            "the 2.5 % and 97.5 % quantiles), one line per combination of the other "
            "dims; pending or failed scenarios do not count.",
        ))
    if "n_modes" in others and da.sizes["n_modes"] > 1:
        specs.append((
            f"convergence_{_slug(var)}",
            lambda: plot_mode_convergence(ds, var, speed, sel=plan.sel or None),
            f"Mode-count convergence: the maximum of {sym} over speed against n_modes "
            "(left) and its change from the finest model [%] (right), one line per "
            "combination of the other dims.",
        ))
    shown = ds.sel(plan.sel) if plan.sel else ds
    if has_layouts(shown, var, speed):
        specs.append((
            f"tmd_envelope_{_slug(var)}",
            lambda: plot_tmd_envelope(shown, var, speed, limit=limit),
            f"Envelope of {sym} (worst case over the other dims) against speed for each "
            "TMD layout, none dashed (top), and the reduction of each layout against "
            "none [%] (bottom)." + (f" Dotted red: the limit {limit:g}." if lim else ""),
        ))
    return specs


def _map_specs(ds: xr.Dataset, plan: ReportPlan, var: str) -> list[Spec]:
    """The peak maps: speed x a numeric dim, or two option dims with values in the cells."""
    sym = short_label(ds[var], var)
    limit = plan.limits.get(var)
    speed = plan.speed_dim
    specs: list[Spec] = []
    for x, y in plan.maps:
        if speed is not None and speed in (x, y):
            other = y if x == speed else x  # speed always runs along x
            specs.append((
                f"map_{_slug(var, x, y)}",
                lambda x=x, y=y, other=other: plot_speed_map(
                    ds, var, other, speed, sel=_auto_sel(ds, var, (x, y), plan), limit=limit),
                f"Peak {sym} over speed and {dim_label(ds, other)}, one panel per combination of "
                "the option dims (worst case over them beyond 4), shared colour scale; "
                "critical speeds on the top axis." + GREY,
            ))
            continue
        sel = _auto_sel(ds, var, (x, y), plan)
        base = {d: BASELINES[d] for d in (x, y) if d in BASELINES}
        specs.append((
            f"map_{_slug(var, x, y)}",
            lambda x=x, y=y, sel=sel, base=base: plot_category_map(
                peak_response_map(ds, var, x, y, **sel), base or None,
                where=_speed_of_max(ds, var, (x, y), sel, speed),
                complete=_complete(ds, var, (x, y), sel)),
            f"Peak {sym} per {x} and {y} (max over the other dims"
            + (", n_modes at its largest" if "n_modes" in sel and "n_modes" not in plan.sel else "")
            + "), the value and the speed of the maximum written in each cell, with the change "
            "from the baseline cell; the colour scale starts at 0.",
        ))
    return specs


def _reduction_specs(ds: xr.Dataset, plan: ReportPlan, var: str) -> list[Spec]:
    """Change [%] of each option against its dim's baseline."""
    sym = short_label(ds[var], var)
    specs: list[Spec] = []
    for dim, on, off in plan.reductions:
        axes = _reduction_axes(ds, var, dim, plan)
        keep = [dim, *axes]
        sel = _auto_sel(ds, var, keep, plan)
        xa, ya = [*axes, None, None][:2]
        specs.append((
            f"reduction_{_slug(var, dim, on)}_vs_{_slug(off)}",
            lambda dim=dim, on=on, off=off, xa=xa, ya=ya, sel=sel: plot_reduction_map(
                reduction_map(ds, var, dim, on, off, x=xa, y=ya, **sel)),
            f"Change of {sym} with {dim}={on} against {dim}={off} [%] = 100 ({on} - {off}) / "
            f"{off}, worst case over the dims not drawn; negative = {on} lower. Diverging "
            "scale centred on 0, symmetric limits at the 95 % quantile of |change| (at "
            "least 1 %); the colorbar arrows hold what lies beyond.",
        ))
    return specs


def write_figures(
    ds: xr.Dataset, plan: ReportPlan, out: Path, dpi: int = 120
) -> list[FigureEntry]:
    """Draw and save every planned figure in every format; returns them in order.

    Parameters
    ----------
    ds : the store
    plan : what to draw
    out : the directory the files go to
    dpi : PNG resolution [dots per inch]
    """
    entries: list[FigureEntry] = []
    for var in plan.variables:
        for stem, make, caption in _figure_specs(ds, plan, var):
            fig = make()
            files = save_figures(fig, out / stem, plan.formats, dpi)
            info = describe_figure(fig, drawn=True)
            entries.append(FigureEntry(stem, tuple(files), caption, info))
    return entries


def critical_speeds(ds: xr.Dataset, plan: ReportPlan, min_prominence: float) -> pd.DataFrame:
    """The critical-speed table of every reported variable, concatenated.

    Parameters
    ----------
    ds : the store
    plan : what the report draws (variables, speed dimension, selection)
    min_prominence : smallest prominence of a peak, as a fraction of the curve's maximum
    """
    if plan.speed_dim is None:
        return pd.DataFrame()
    view = ds.sel(plan.sel) if plan.sel else ds
    tables = [
        critical_speed_table(view, var, plan.speed_dim, min_prominence=min_prominence)
        for var in plan.variables
    ]
    return pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()


def _coverage_column(ds: xr.Dataset, part: pd.DataFrame, dims: list[str]) -> list[str]:
    """``96/96`` per row, or ``90/96 (6 pending)`` for a curve with missing scenarios."""
    table = coverage_table(ds, dims)
    if table.empty:
        return [""] * len(part)
    index = table.set_index(dims) if dims else table
    out = []
    for _, row in part.iterrows():
        key = tuple(row[d] for d in dims)
        counts = index.loc[key if len(key) > 1 else key[0]] if dims else index.iloc[0]
        text = f"{counts['done']}/{counts['total']}"
        missing = [f"{counts[k]} {k}" for k in ("pending", "failed") if counts[k]]
        out.append(text + (f" ({', '.join(missing)})" if missing else ""))
    return out


def _summary_rows(ds: xr.Dataset, table: pd.DataFrame, var: str, speed_dim: str) -> pd.DataFrame:
    part = table[table["variable"] == var]
    dims = [c for c in part.columns if c in ds.dims and c != speed_dim]
    units = ds[var].attrs.get("units", "")
    status_dims = [d for d in dims if "status" in ds.variables and d in ds["status"].dims]

    def nearest(row: pd.Series, d: str) -> str:
        if pd.isna(row[f"{d}_mode"]):
            return ""
        return (
            f"j={row[f'{d}_mode']}: {row[f'{d}_speed']:.2f} m/s ({100 * row[f'{d}_offset']:+.1f} %)"
        )

    return pd.DataFrame(
        {
            **{d: part[d] for d in dims},
            f"{speed_dim} [m/s]": part[speed_dim],
            "alpha": part["alpha"],
            f"peak [{units}]" if units else "peak": part["value"],
            "global max": part["is_global"],
            "nearest 2 f_j L": [nearest(r, "paper") for _, r in part.iterrows()],
            "nearest 2 f_j L / j": [nearest(r, "resonance") for _, r in part.iterrows()],
            "at range end": part["at_edge"],
            "scenarios done": _coverage_column(ds, part, status_dims),
        }
    )


def facts(ds: xr.Dataset, store: Path, plan: ReportPlan) -> list[str]:
    """Store facts for the summary and the index page (one line each, Markdown).

    Parameters
    ----------
    ds : the store
    store : its path
    plan : what the report draws
    """
    combo_dims = [d for d in plan.dims if d != plan.speed_dim]
    lines = [
        f"- store: `{store}`",
        f"- vbi version: {ds.attrs.get('vbi_version', 'unknown')}",
        f"- fingerprint: `{ds.attrs.get('fingerprint', 'unknown')}`",
        "- dimensions: " + (", ".join(f"{d} ({ds.sizes[d]})" for d in plan.dims) or "none"),
        coverage_line(ds, combo_dims),
    ]
    if plan.sel:
        lines.append("- selection: " + ", ".join(f"{k}={v}" for k, v in plan.sel.items()))
    if "body_acc_max" in ds:  # output.vehicle_window; a store from before the key: the run
        window = ds.attrs.get("vehicle_window", "run")
        lines.append("- vehicle peaks: " + VEHICLE_WINDOW_TEXT.get(window, str(window)))
    return lines


#: what the store attribute ``vehicle_window`` means, for the summary
VEHICLE_WINDOW_TEXT = {
    "run": "over the run, the free phase after the exit included (output.vehicle_window=run)",
    "crossing": "up to the last axle's exit (output.vehicle_window=crossing)",
}


def _coverage_section(ds: xr.Dataset, plan: ReportPlan) -> list[str]:
    """The incomplete combinations (failed or pending scenarios), or nothing."""
    combo_dims = [d for d in plan.dims if d != plan.speed_dim]
    short = incomplete(coverage_table(ds, combo_dims))
    if short.empty:
        return []
    shown = short.head(MAX_SUMMARY_ROWS)
    lines = [
        "## Coverage",
        "",
        f"{len(short)} combination(s) have failed or pending scenarios. Their curves are "
        "broken where a scenario is missing and the gaps are shaded grey in the figures; "
        "map cells over them are grey; a worst case over them is not drawn.",
        "",
        markdown_table(shown),
    ]
    if len(short) > len(shown):
        lines += [f"({len(short) - len(shown)} more incomplete combinations)", ""]
    return lines


def write_summary(
    ds: xr.Dataset,
    store: Path,
    plan: ReportPlan,
    table: pd.DataFrame,
    figures: Sequence[FigureEntry],
    out: Path,
) -> Path:
    """Write ``summary.md``: store facts, coverage, critical speeds per variable, figures.

    Parameters
    ----------
    ds : the store
    store : its path (named in the summary)
    plan : what the report draws
    table : the critical-speed table (:func:`critical_speeds`)
    figures : the figures written (:func:`write_figures`)
    out : the report's directory
    """
    lines = [f"# vbi report: {store.name}", "", *facts(ds, store, plan), ""]
    lines += _coverage_section(ds, plan)
    lines += [
        "Maps take the maximum over dimensions not drawn (worst case), except "
        "`n_modes`, which is taken at its largest value. Failed and pending scenarios "
        "are left out and marked. `index.html` shows every figure with its caption.",
        "",
        "## Critical speeds",
        "",
    ]
    if plan.speed_dim is None or table.empty:
        lines += ["No speed dimension or no peaks: no critical speeds detected.", ""]
        lines += _peak_values_section(ds)
    else:
        lines += _critical_speed_section(ds, plan, table)
    lines += ["## Figures", ""]
    lines += [
        f"- [{f.files[0].name}]({f.files[0].name})"
        + "".join(f" ([{g.suffix[1:]}]({g.name}))" for g in f.files[1:])
        + f": {f.caption}"
        for f in figures
    ] or ["(none)"]
    lines += [
        "",
        "## Files",
        "",
        "- `critical_speeds.csv`: every detected peak",
        "- `index.html`: the figures with their captions",
        "- `figures.json`: per figure, what it shows (labels, lines per panel, colour limits)",
        "",
    ]
    path = out / "summary.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _peak_values_section(ds: xr.Dataset) -> list[str]:
    """A table of the scalar peaks (a store without a speed dimension)."""
    scalars = [v for v in ds.data_vars if ds[v].ndim == 0 and v != "status"]
    if not scalars:
        return []
    return [
        "## Peak values",
        "",
        markdown_table(pd.DataFrame({
            "variable": scalars,
            "value": [float(ds[v].values) for v in scalars],
            "units": [ds[v].attrs.get("units", "") for v in scalars],
            "meaning": [ds[v].attrs.get("long_name", "") for v in scalars],
        })),
    ]


def _critical_speed_section(ds: xr.Dataset, plan: ReportPlan, table: pd.DataFrame) -> list[str]:
    """Per reported variable, its local maxima against speed (at most MAX_SUMMARY_ROWS)."""
    lines = [
        "Local maxima of each response versus speed (3-point parabola refinement), "
        "with alpha = v / (2 f1 L) and the nearest analytic critical speed by both "
        "definitions: the paper's 2 f_j L and the single-load resonance 2 f_j L / j. "
        "All peaks are in `critical_speeds.csv`.",
        "",
    ]
    for var in plan.variables:
        rows = _summary_rows(ds, table, var, plan.speed_dim)
        long_name = ds[var].attrs.get("long_name", var)
        lines += [f"### `{var}` ({long_name})", ""]
        if rows.empty:
            lines += ["No peaks (all scenarios failed or pending?).", ""]
            continue
        shown = rows.head(MAX_SUMMARY_ROWS)
        lines.append(markdown_table(shown))
        if len(rows) > len(shown):
            lines += [f"({len(rows) - len(shown)} more rows in `critical_speeds.csv`)", ""]
    return lines


def _replace_dir(tmp: Path, out: Path) -> None:
    """Move the finished report ``tmp`` to ``out``, replacing a previous report."""
    old = out.parent / f".{out.name}.old-{os.getpid()}"
    if out.exists():
        out.rename(old)
    tmp.rename(out)
    shutil.rmtree(old, ignore_errors=True)


def write_report(ds: xr.Dataset, store: Path, plan: ReportPlan, out: Path, min_prominence: float,
                 dpi: int) -> Path:
    """Write every file into a temporary folder beside ``out``, then rename it to ``out``.

    A failure part-way leaves a previous report at ``out`` untouched.

    Parameters
    ----------
    ds : the store
    store : its path
    plan : what to draw (:func:`make_plan`)
    out : the report's directory
    min_prominence : smallest prominence of a critical-speed peak (fraction of the maximum)
    dpi : PNG resolution [dots per inch]
    """
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".{out.name}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        table = critical_speeds(ds, plan, min_prominence)
        table.to_csv(tmp / "critical_speeds.csv", index=False)
        entries = write_figures(ds, plan, tmp, dpi)
        write_summary(ds, store, plan, table, entries, tmp)
        (tmp / "figures.json").write_text(
            json.dumps({e.name: {"files": [f.name for f in e.files], "caption": e.caption,
                                 **e.info} for e in entries}, indent=1, ensure_ascii=False),
            encoding="utf-8",
        )
        write_index(tmp, f"vbi report: {store.name}",
                    [f.removeprefix("- ").replace("`", "") for f in facts(ds, store, plan)],
                    entries)
        _replace_dir(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


