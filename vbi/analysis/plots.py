"""Matplotlib figures for sweep stores: response curves, envelopes, mode-count convergence.

Figures are built with :class:`matplotlib.figure.Figure` directly (no pyplot, no
global backend switch), so they render with Agg in scripts and display inline in
notebooks. The design scales with the grid (docs/analysis.md, "Figures"):

- small multiples: one panel per value of a structural dimension (``n_modes``);
- inside a panel, colour for one dimension and line style for another, and never
  more than :data:`~vbi.analysis.figstyle.MAX_LINES` lines: beyond that a min-max
  envelope plus the highest, lowest and baseline curves;
- short labels with units (``DAF [-]``); critical speeds as labelled ticks on the top
  axis; an alpha = v / (2 f_1 L) axis below where the bridge is fixed; a peak at an
  end of the speed range flagged; pending or failed scenarios shaded, never bridged.

Maps are in :mod:`vbi.analysis.mapplots` (re-exported here).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from vbi.analysis._validate import (
    coord_values,
    is_numeric,
    mask_unfinished,
    match_label,
    select,
    to_python,
)
from vbi.analysis.curves import critical_speed_curves, curve_peaks
from vbi.analysis.figstyle import (
    LINESTYLES,
    MAX_LINES,
    PALETTE,
    add_alpha_axis,
    first_critical_speed,
    is_bottom,
    limit_line,
    limit_text,
    mark_critical_speeds,
    note_right,
    panel_grid,
    shade_missing,
    short_title,
    store_modes,
)
from vbi.analysis.labels import BASELINES, dim_label, short_label, title_of, units_text, value_text
from vbi.analysis.mapplots import (
    plot_category_map,
    plot_map,
    plot_reduction_map,
    plot_speed_map,
)
from vbi.results import STATUS_DONE, STATUS_FAILED

#: Dimensions drawn as one panel per value (structural, not options to compare).
FACET_DIMS = ("n_modes", "length")
MAX_PANELS = 6

__all__ = [
    "plot_category_map",
    "plot_critical_speed_curves",
    "plot_history",
    "plot_map",
    "plot_mode_convergence",
    "plot_peak_envelope",
    "plot_reduction_map",
    "plot_speed_map",
    "save_figure",
    "save_figures",
]


def _colors(values: np.ndarray) -> list[str | tuple[float, ...]]:
    """Qualitative colours for labels, a sequential ramp for more than 8 numbers."""
    if values.size <= len(PALETTE):
        return list(PALETTE[: values.size])
    from matplotlib import colormaps

    ramp = colormaps["viridis"]
    return [ramp(x) for x in np.linspace(0.0, 0.9, values.size)]


def _facet(curves: xr.DataArray, speed_dim: str, facet: str | None) -> str | None:
    if facet is not None and facet != "auto":
        return facet
    if facet is None:
        return None
    for dim in FACET_DIMS:
        if dim in curves.dims and 2 <= curves.sizes[dim] <= MAX_PANELS and dim != speed_dim:
            return dim
    return None


def _styles(dims: list[str], sizes: dict[str, int], max_lines: int) -> tuple[str | None, str | None]:
    """(colour dim, line-style dim), or (None, None) if the lines cannot be told apart."""
    total = int(np.prod([sizes[d] for d in dims])) if dims else 1
    if total > max_lines or len(dims) > 2:
        return None, None
    if not dims:
        return None, None
    ordered = sorted(dims, key=lambda d: -sizes[d])
    if len(ordered) == 1:
        return ordered[0], None
    if sizes[ordered[1]] > len(LINESTYLES):
        return None, None
    return ordered[0], ordered[1]


def _missing(ds: xr.Dataset, curves: xr.DataArray, speed_dim: str) -> tuple[np.ndarray, np.ndarray]:
    """Per speed of one panel: is any scenario not done, has any failed."""
    if "status" not in ds.variables:
        n = curves.sizes[speed_dim]
        return np.zeros(n, bool), np.zeros(n, bool)
    status = ds["status"]
    shared = {d: curves[d].values for d in status.dims if d in curves.coords and curves[d].ndim}
    scalar = {d: curves[d].values.item() for d in status.dims if d in curves.coords and not curves[d].ndim}
    part = status.sel(scalar).sel(shared).sortby(speed_dim).load()
    other = [d for d in part.dims if d != speed_dim]
    missing = (part != STATUS_DONE).any(other) if other else part != STATUS_DONE
    failed = (part == STATUS_FAILED).any(other) if other else part == STATUS_FAILED
    return np.asarray(missing.values, bool), np.asarray(failed.values, bool)


def _peak_marks(ax: Axes, speeds: np.ndarray, y: np.ndarray, color: Any) -> bool:
    """Dot at a curve's global maximum; a hollow triangle if it sits at a range end."""
    edge = False
    for p in curve_peaks(speeds, y):
        if not p["is_global"]:
            continue
        if p["at_edge"]:
            edge = True
            right = p["grid_speed"] >= speeds.max()
            ax.plot(
                [p["speed"]], [p["value"]], marker=">" if right else "<", ms=8, mfc="none",
                mec=color, mew=1.5, ls="none", gid="edge-peak", clip_on=False,
            )
        else:
            ax.plot([p["speed"]], [p["value"]], marker="o", ms=4, color=color, ls="none",
                    gid="peak")
    return edge


def _combo(dims: Sequence[str], labels: Sequence[Any]) -> str:
    return ", ".join(value_text(d, v) for d, v in zip(dims, labels, strict=True))


#: Curves closer than this (relative) are said to coincide, in the panel itself.
COINCIDE = 0.02


def _note_spread(ax: Axes, values: np.ndarray) -> None:
    """Say so when a panel's curves lie on top of each other (then the lines cannot)."""
    if values.shape[0] < 2 or not np.isfinite(values).any():
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        top = np.nanmax(np.abs(values), axis=0)
        spread = (np.nanmax(values, axis=0) - np.nanmin(values, axis=0)) / np.where(top > 0, top, np.nan)
    worst = float(np.nanmax(spread)) if np.isfinite(spread).any() else np.nan
    if np.isfinite(worst) and worst < COINCIDE:
        note_right(ax, f"{values.shape[0]} curves within {100 * worst:.2g} % of each other")


def _draw_panel(
    ax: Axes, curves: xr.DataArray, speed_dim: str, max_lines: int, mark_peaks: bool
) -> tuple[list[tuple[Line2D, str]], bool]:
    """Draw one panel's curves; returns (legend handles, any edge peak)."""
    speeds = coord_values(curves, speed_dim).astype(float)
    others = [str(d) for d in curves.dims if d != speed_dim]
    sizes = {d: curves.sizes[d] for d in others}
    labels = {d: [to_python(v) for v in coord_values(curves, d)] for d in others}
    values = np.asarray(curves.transpose(*others, speed_dim).values, dtype=float)
    values = values.reshape(-1, speeds.size)
    combos = list(np.ndindex(*(sizes[d] for d in others)))
    cdim, sdim = _styles(others, sizes, max_lines)
    handles: list[tuple[Line2D, str]] = []
    edge = False
    if cdim is not None or len(combos) == 1:
        colors = _colors(np.asarray(labels[cdim])) if cdim else [PALETTE[0]]
        for flat, index in enumerate(combos):
            where = dict(zip(others, index, strict=True))
            color = colors[where[cdim]] if cdim else PALETTE[0]
            style = LINESTYLES[where[sdim]] if sdim else "-"
            (line,) = ax.plot(speeds, values[flat], color=color, ls=style, lw=1.5, gid="curve")
            handles.append((line, _combo(others, [labels[d][where[d]] for d in others]) or "all"))
            if mark_peaks:
                edge |= _peak_marks(ax, speeds, values[flat], color)
        _note_spread(ax, values)
        return handles, edge
    # too many to tell apart: the envelope, then the highest, lowest and baseline curves
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lo, hi = np.nanmin(values, axis=0), np.nanmax(values, axis=0)
    band = ax.fill_between(speeds, lo, hi, color="0.75", alpha=0.6, lw=0, gid="band")
    handles.append((band, f"range over {len(combos)} curves"))  # type: ignore[arg-type]
    peak = np.array([np.nanmax(v) if np.isfinite(v).any() else np.nan for v in values])
    picks: list[tuple[int, str]] = []
    if np.isfinite(peak).any():
        picks += [(int(np.nanargmax(peak)), "highest peak"), (int(np.nanargmin(peak)), "lowest peak")]
    base = [
        flat
        for flat, index in enumerate(combos)
        if all(BASELINES.get(d) == labels[d][i] for d, i in zip(others, index, strict=True))
        and any(d in BASELINES for d in others)
    ]
    picks += [(b, "baseline") for b in base[:1]]
    seen: set[int] = set()
    for k, (flat, role) in enumerate(picks):
        if flat in seen:
            continue
        seen.add(flat)
        index = combos[flat]
        color = PALETTE[k]
        (line,) = ax.plot(speeds, values[flat], color=color, lw=1.5, gid="curve")
        text = _combo(others, [labels[d][i] for d, i in zip(others, index, strict=True)])
        handles.append((line, f"{role}: {text}"))
        if mark_peaks:
            edge |= _peak_marks(ax, speeds, values[flat], color)
    return handles, edge


def plot_critical_speed_curves(
    ds: xr.Dataset,
    var: str = "daf",
    speed_dim: str = "speed",
    *,
    sel: Mapping[str, Any] | None = None,
    facet: str | None = "auto",
    mark_critical: bool = True,
    mark_peaks: bool = True,
    limit: float | None = None,
    max_lines: int = MAX_LINES,
    max_modes: int | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Response versus speed: small multiples, at most ``max_lines`` lines per panel.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep store.
    var : str
        Response variable (y axis, labelled ``symbol [units]``, e.g. ``DAF [-]``).
    speed_dim : str
        Speed dimension [m/s] (x axis).
    sel : mapping, optional
        Labels to select first, e.g. ``{"controller": "passive"}``.
    facet : str or None
        Dimension drawn as one panel per value; ``"auto"`` takes ``n_modes`` (or
        ``length``) when it has 2 to 6 values, None draws a single panel.
    mark_critical : bool
        Analytic critical speeds as labelled ticks on the top axis (``2f₁L``,
        ``2f₂L/2``, ...; coinciding speeds share a tick), modes up to the panel's
        ``n_modes``.
    mark_peaks : bool
        Dot at each drawn curve's global maximum; a hollow triangle when it is at an
        end of the speed range (the true maximum may lie outside the grid).
    limit : float, optional
        A horizontal limit line in the units of ``var`` (e.g. 3.5 m/s^2).
    max_lines : int
        Most lines per panel; beyond, an envelope plus highest, lowest and baseline.
    max_modes : int, optional
        Highest mode whose critical speeds are drawn (default: the panel's n_modes,
        else every mode of the store).
    ax : matplotlib Axes, optional
        Draw into this axes (a single panel) instead of a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    curves = select(critical_speed_curves(ds, var, speed_dim), sel)
    fixed = {str(d): to_python(curves[d].values[0]) for d in curves.dims if curves.sizes[d] == 1 and d != speed_dim}
    fixed_all = {**{k: match_label(ds[var], k, v) for k, v in (sel or {}).items()}, **fixed}
    curves = curves.isel({d: 0 for d in fixed})
    fdim = None if ax is not None else _facet(curves, speed_dim, facet)
    panels = [None] if fdim is None else [to_python(v) for v in coord_values(curves, fdim)]
    fig, axes = (ax.figure, [ax]) if ax is not None else panel_grid(len(panels))
    speeds = coord_values(curves, speed_dim).astype(float)
    v1 = first_critical_speed(ds, fixed_all)
    legend: dict[str, Any] = {}
    edge = False
    for panel_ax, value in zip(axes, panels, strict=True):
        part = curves if fdim is None else curves.sel({fdim: value})
        psel = dict(fixed_all) if fdim is None else {**fixed_all, fdim: value}
        handles, e = _draw_panel(panel_ax, part, speed_dim, max_lines, mark_peaks)
        edge |= e
        legend.update({text: h for h, text in handles if text not in legend})
        _shade_and_mark(panel_ax, ds, part, psel, speeds, speed_dim,
                        max_modes if mark_critical else 0)
        limit_line(panel_ax, limit, units_text(curves.attrs.get("units")), _nanmax(curves))
        _label_panel(panel_ax, axes, ds, curves, var, speed_dim, v1,
                     None if fdim is None else value_text(fdim, value))
    entries = [*[(h, t) for t, h in legend.items()],
               *_legend_extras(ds, curves, axes, speed_dim, edge, limit)]
    if len(entries) > 1 or fixed_all:
        figure_legend(fig, entries)
    notes = ", ".join(value_text(k, v) for k, v in fixed_all.items())
    fig.suptitle(short_title(title_of(curves, var) + (f" ({notes})" if notes else "")), fontsize=10)
    return fig


def _shade_and_mark(panel_ax: Axes, ds: xr.Dataset, part: xr.DataArray, psel: Mapping[str, Any],
                    speeds: np.ndarray, speed_dim: str, max_modes: int | None) -> None:
    """Grey where a scenario of the panel is missing; the critical speeds of its modes
    up to ``max_modes`` (None: its n_modes, else every mode of the store; 0: none)."""
    missing, failed = _missing(ds, part.assign_coords(psel) if psel else part, speed_dim)
    if missing.any():
        shade_missing(panel_ax, speeds, missing, failed)
    if max_modes == 0 or not speeds.size:
        return
    modes = max_modes
    if modes is None:
        nm = psel.get("n_modes")
        modes = int(nm) if nm is not None else store_modes(ds)
    mark_critical_speeds(panel_ax, ds, float(speeds.min()), float(speeds.max()), modes, psel)


def _label_panel(panel_ax: Axes, axes: Sequence[Axes], ds: xr.Dataset, curves: xr.DataArray,
                 var: str, speed_dim: str, v1: float | None, title: str | None) -> None:
    """Title, grid and axis labels (speed and alpha below the bottom panels, y on the left)."""
    if title is not None:
        panel_ax.set_title(title, fontsize=9, loc="left")
    panel_ax.grid(True, alpha=0.25)
    if is_bottom(axes, panel_ax):
        panel_ax.xaxis.set_tick_params(labelbottom=True)
        panel_ax.set_xlabel(dim_label(ds, speed_dim))
        if v1 is not None:
            add_alpha_axis(panel_ax, v1)
    if panel_ax.get_subplotspec().colspan.start == 0:
        panel_ax.set_ylabel(short_label(curves, var))


def _legend_extras(ds: xr.Dataset, curves: xr.DataArray, axes: Sequence[Axes], speed_dim: str,
                   edge: bool, limit: float | None) -> list[tuple[Any, str]]:
    """Legend entries beyond the curves: missing scenarios, range-end peaks, the limit."""
    extra: list[tuple[Any, str]] = []
    if missing_any(ds, curves, speed_dim):
        extra.append((Line2D([], [], color="0.82", lw=6), "pending or failed"))
    if edge:
        extra.append((Line2D([], [], marker=">", mfc="none", mec="0.2", ls="none"),
                      "peak at range end (true max may lie beyond)"))
    if any(ln.get_gid() == "limit" for a in axes for ln in a.get_lines()):
        extra.append((Line2D([], [], color="crimson", ls="-.", lw=1.3),
                      limit_text(limit, units_text(curves.attrs.get("units")))))
    else:  # above the axis in every panel: the legend says so, with the largest margin
        off = [ln for a in axes for ln in a.get_lines() if ln.get_gid() == "limit-off-scale"]
        if off:
            extra.append((off[0], max((ln.get_label() for ln in off), key=_percent)))
    return extra


def _nanmax(da: xr.DataArray) -> float:
    values = np.asarray(da.values, dtype=float)
    return float(np.nanmax(values)) if np.isfinite(values).any() else float("nan")


def _percent(label: str) -> float:
    """The ``NN %`` in an off-scale limit note (how close the data come to the limit)."""
    import re

    found = re.search(r"max = ([0-9.]+) %", label)
    return float(found.group(1)) if found else 0.0


def figure_legend(fig: Figure, entries: Sequence[tuple[Any, str]]) -> None:
    """One legend below all panels, in as many columns as fit the figure's width.

    Parameters
    ----------
    fig : the figure
    entries : (handle, label) of each legend entry
    """
    longest = max(len(t) for _, t in entries)
    fit = int(fig.get_figwidth() // (0.065 * longest + 0.7))  # ~0.065 in per 8-pt character
    fig.legend([h for h, _ in entries], [t for _, t in entries], loc="outside lower center",
               ncols=max(1, min(3, len(entries), fit)), fontsize=8, frameon=False)


def missing_any(ds: xr.Dataset, curves: xr.DataArray, speed_dim: str) -> bool:
    """True if any scenario behind ``curves`` is pending or failed.

    Parameters
    ----------
    ds : the store
    curves : the curves drawn
    speed_dim : the speed dimension
    """
    return bool(np.isnan(np.asarray(curves.values, dtype=float)).any()) and "status" in ds.variables


def _worst_over(
    ds: xr.Dataset, var: str, keep: Sequence[str], sel: Mapping[str, Any] | None
) -> tuple[xr.DataArray, xr.DataArray, xr.DataArray]:
    """Max and min over every dim not in ``keep``, and where that was over complete data."""
    da = select(mask_unfinished(ds, ds[var]), sel)
    other = [str(d) for d in da.dims if d not in keep]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        hi = da.max(other, skipna=True).compute() if other else da.compute()
        lo = da.min(other, skipna=True).compute() if other else da.compute()
    complete = da.notnull().all(other).compute() if other else da.notnull().compute()
    return hi, lo, complete


def plot_peak_envelope(
    ds: xr.Dataset,
    var: str = "daf",
    speed_dim: str = "speed",
    *,
    by: str | None = "n_modes",
    sel: Mapping[str, Any] | None = None,
    limit: float | None = None,
) -> Figure:
    """Worst case over every other dimension against speed, one line per value of ``by``.

    Parameters
    ----------
    ds : the store
    var : response variable (e.g. ``daf`` [1], ``midspan_acc_max`` [m/s^2])
    speed_dim : the speed dimension [m/s]
    by : one line per value of this dim (None: one line)
    sel : labels selected first, or None
    limit : a limit line in the variable's units, or None

    The band is the range (min to max) over the other dimensions at the last value of
    ``by`` (the finest model for ``n_modes``); where a speed has a pending or failed
    scenario the envelope is not drawn (it would understate the worst case).
    """
    by = by if by is not None and by in ds[var].dims and by not in (sel or {}) else None
    keep = [speed_dim, *([by] if by else [])]
    hi, lo, complete = _worst_over(ds, var, keep, sel)
    hi = hi.where(complete).sortby(speed_dim)
    lo = lo.where(complete).sortby(speed_dim)
    fig, (ax,) = panel_grid(1, panel=(7.0, 3.8))
    speeds = coord_values(hi, speed_dim).astype(float)
    groups = [None] if by is None else [to_python(v) for v in coord_values(hi, by)]
    colors = _colors(np.arange(len(groups))) if by is None or not is_numeric(coord_values(hi, by)) else _ramp(len(groups))
    widths = np.linspace(3.0, 1.3, len(groups)) if len(groups) > 1 else [1.5]
    for k, g in enumerate(groups):
        top = hi if g is None else hi.sel({by: g})
        label = "worst case" if g is None else f"worst case, {value_text(by, g)}"
        # wider first and underneath: a coarse model that matches a finer one stays visible
        ax.plot(speeds, np.asarray(top.values, float), color=colors[k], lw=widths[k],
                zorder=2 + k, gid="curve", label=label)
    last = lo if by is None else lo.sel({by: groups[-1]})
    top = hi if by is None else hi.sel({by: groups[-1]})
    others = [d for d in ds[var].dims if d not in keep and d not in (sel or {})]
    ax.fill_between(speeds, np.asarray(last.values, float), np.asarray(top.values, float),
                    color="0.8", lw=0, gid="band",
                    label="range over " + ", ".join(map(str, others)) + (f" ({value_text(by, groups[-1])})" if by else ""))
    limit_line(ax, limit, units_text(ds[var].attrs.get("units")), _nanmax(hi))
    missing = ~np.asarray(complete.all(by).values if by else complete.values, bool)
    if missing.any():
        shade_missing(ax, speeds, missing, np.zeros_like(missing))
    mark_critical_speeds(ax, ds, float(speeds.min()), float(speeds.max()),
                         store_modes(ds), sel or {})
    v1 = first_critical_speed(ds, sel)
    if v1 is not None:
        add_alpha_axis(ax, v1)
    ax.set_xlabel(dim_label(ds, speed_dim))
    ax.set_ylabel(short_label(ds[var], var))
    ax.grid(True, alpha=0.25)
    handles, texts = ax.get_legend_handles_labels()
    figure_legend(fig, list(zip(handles, texts, strict=True)))
    note = ", ".join(value_text(k, v) for k, v in (sel or {}).items())
    fig.suptitle(short_title(f"{title_of(ds[var], var)}: envelope over "
                             + (", ".join(map(str, others)) or "nothing") + (f" ({note})" if note else "")),
                 fontsize=10)
    return fig


def _ramp(n: int) -> list[Any]:
    from matplotlib import colormaps

    return [colormaps["viridis"](x) for x in np.linspace(0.0, 0.85, n)]


def plot_mode_convergence(
    ds: xr.Dataset,
    var: str = "daf",
    speed_dim: str = "speed",
    *,
    sel: Mapping[str, Any] | None = None,
    max_lines: int = MAX_LINES,
) -> Figure:
    """Peak over speed against the number of modes, and its change from the finest model.

    Parameters
    ----------
    ds : the store
    var : response variable
    speed_dim : the speed dimension [m/s]
    sel : labels selected first, or None
    max_lines : beyond this many lines, an envelope

    Left: max over speed of ``var`` per n_modes, one line per combination of the other
    dims (an envelope beyond ``max_lines``). Right: ``100 (p(n) - p(n_max)) / p(n_max)``
    [%]. A point whose speed range has a pending or failed scenario is left out.
    """
    da = select(mask_unfinished(ds, ds[var]), sel)
    if "n_modes" not in da.dims:
        raise ValueError(f"variable {var!r} has no n_modes dimension to study convergence")
    reduce = [d for d in (speed_dim, "tmd_index") if d in da.dims]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        peak = da.max(reduce, skipna=True).compute()
    peak = peak.where(da.notnull().all(reduce).compute()).sortby("n_modes")
    modes = coord_values(peak, "n_modes").astype(float)
    finest = peak.isel(n_modes=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        change = 100.0 * (peak - finest) / finest
    fig, axes = panel_grid(2, panel=(4.4, 3.3), sharey=False)
    for ax, arr, ylabel in ((axes[0], peak, short_label(ds[var], var)),
                            (axes[1], change, f"change from n_modes={int(modes[-1])} [%]")):
        curves = arr.transpose(..., "n_modes")
        # reuse the curve panel: n_modes plays the role of speed on this x axis
        handles, _ = _draw_panel(ax, curves, "n_modes", max_lines, mark_peaks=False)
        for line in ax.get_lines():
            line.set_marker("o")
            line.set_markersize(3.5)
        ax.set_xscale("log", base=2)
        ax.set_xticks(modes, [str(int(m)) for m in modes])
        ax.minorticks_off()
        ax.set_xlabel("n_modes")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.25)
    axes[1].axhline(0.0, color="0.3", lw=0.8)
    if len(handles) > 1:
        figure_legend(fig, handles)
    note = ", ".join(value_text(k, v) for k, v in (sel or {}).items())
    if not bool(np.isfinite(np.asarray(peak.values, float)).all()):
        note = ", ".join([*filter(None, [note]), "points with pending or failed scenarios left out"])
    fig.suptitle(short_title(f"Mode-count convergence: {title_of(ds[var], var)}, max over "
                             f"{', '.join(reduce)}" + (f" ({note})" if note else ""), 90), fontsize=10)
    return fig


def plot_history(ds: xr.Dataset, variables: Sequence[str] = ("midspan_disp", "body_acc")) -> Figure:
    """Time histories of one scenario (a store selected down to one point), one panel each.

    Parameters
    ----------
    ds : one scenario's dataset with histories
    variables : history variables, one panel each
    """
    present = [v for v in variables if v in ds.variables]
    if not present:
        raise ValueError(f"no histories {list(variables)} in the dataset (run with output.histories=true)")
    fig, axes = panel_grid(len(present), panel=(7.0, 2.4), sharey=False)
    for ax, var in zip(axes, present, strict=True):
        da = ds[var].squeeze()
        ax.plot(np.asarray(da["time"].values, float), np.asarray(da.values, float), lw=1.2,
                color=PALETTE[0], gid="curve")
        ax.set_ylabel(f"{var} [{units_text(da.attrs.get('units'))}]", fontsize=8)
        ax.grid(True, alpha=0.25)
    axes[-1].set_xlabel("time [s]")
    return fig


def save_figure(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` in the format of ``path``'s suffix (PNG by default); dirs are created.

    Parameters
    ----------
    fig : the figure
    path : file path (its suffix is the format)
    dpi : PNG resolution [dots per inch]
    """
    path = Path(path)
    if not path.suffix:
        path = path.with_suffix(".png")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.set_dpi(dpi)  # so that the figure's own extents match what is written
    fig.savefig(path, dpi=dpi, format=path.suffix[1:])
    return path


def save_figures(fig: Figure, stem: str | Path, formats: Sequence[str] = ("png",), dpi: int = 120) -> list[Path]:
    """Write ``fig`` once per format (``png``, ``svg``, ``pdf``); returns the paths.

    Parameters
    ----------
    fig : the figure
    stem : path without suffix
    formats : formats, from ``png``, ``svg``, ``pdf``
    dpi : PNG resolution [dots per inch]
    """
    return [save_figure(fig, Path(f"{stem}.{fmt}"), dpi) for fmt in formats]
