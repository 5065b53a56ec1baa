"""Map figures: peak maps over speed and a swept dim, annotated option maps, change maps.

- :func:`plot_speed_map`: speed x a swept dim (``n_modes``, a TMD position, ...),
  one panel per combination of the option dims (worst case over them beyond 4),
  critical speeds on the top axis, pending or failed cells grey;
- :func:`plot_category_map`: option x option (``tmd`` x ``controller``), the value
  written in each cell with its change from the baseline cell, colour from 0;
- :func:`plot_reduction_map`: change [%] = 100 (on - off) / off on a diverging scale
  centred on zero (negative = lower), symmetric limits from a robust quantile.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from vbi.analysis._validate import coord_values, is_numeric, mask_unfinished, select, to_python
from vbi.analysis.figstyle import (
    PENDING_COLOR,
    first_critical_speed,
    is_bottom,
    mark_critical_speeds,
    panel_grid,
    short_title,
    store_modes,
)
from vbi.analysis.labels import dim_label, short_label, title_of, units_text, value_text

#: Quantile of |change| that sets the symmetric limits of a change map, and the least limit.
CHANGE_QUANTILE = 0.95
MIN_CHANGE_LIMIT = 1.0  # %: smaller differences stay near white instead of filling the scale
MAX_MAP_PANELS = 4


def _figure_and_axes(ax: Axes | None, figsize: tuple[float, float]) -> tuple[Figure, Axes]:
    if ax is not None:
        return ax.figure, ax  # type: ignore[return-value]
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots()


def _axis(da: xr.DataArray, dim: str) -> tuple[np.ndarray, list[str] | None]:
    """Cell edges for one map axis, and tick labels if the axis is categorical.

    Numeric, (nearly) evenly spaced coordinates are drawn on a true numeric axis;
    strings, unevenly spaced numbers (n_modes = 1, 2, 4, 8) and single values are
    drawn as equal cells with the labels as ticks.
    """
    values = coord_values(da, dim)
    n = values.size
    if is_numeric(values) and n >= 2:
        x = values.astype(float)
        step = np.diff(x)
        if np.all(step > 0) and np.allclose(step, step.mean(), rtol=0.05):
            mid = 0.5 * (x[1:] + x[:-1])
            return np.concatenate([[x[0] - step[0] / 2], mid, [x[-1] + step[-1] / 2]]), None
    return np.arange(n + 1) - 0.5, [_tick(v) for v in values]


def _tick(value: Any) -> str:
    value = to_python(value)
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _mesh(ax: Axes, da: xr.DataArray, **kwargs: Any) -> Any:
    ydim, xdim = (str(d) for d in da.dims)
    xedges, xticks = _axis(da, xdim)
    yedges, yticks = _axis(da, ydim)
    mesh = ax.pcolormesh(xedges, yedges, np.asarray(da.values, dtype=float), shading="flat", **kwargs)
    if xticks is not None:
        ax.set_xticks(np.arange(len(xticks)), xticks, rotation=30 if len(xticks) > 6 else 0)
    if yticks is not None:
        ax.set_yticks(np.arange(len(yticks)), yticks)
    return mesh


def _mask_cells(ax: Axes, da: xr.DataArray, complete: xr.DataArray | None) -> bool:
    """Grey hatched cells where a scenario under the cell is pending or failed."""
    if complete is None:
        return False
    bad = ~np.asarray(complete.transpose(*da.dims).values, bool)
    if not bad.any():
        return False
    shade = xr.DataArray(np.where(bad, 1.0, np.nan), dims=da.dims, coords=da.coords)
    mesh = _mesh(ax, shade, cmap=ListedColormap([PENDING_COLOR]), vmin=0, vmax=1)
    mesh.set_hatch("//")
    mesh.set_gid("pending")
    return True


def plot_map(
    da: xr.DataArray,
    *,
    cmap: str = "viridis",
    vmin: float | None = None,
    vmax: float | None = None,
    title: str | None = None,
    complete: xr.DataArray | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Heatmap of a 2-D DataArray with dims ``(y, x)`` (e.g. from ``peak_response_map``).

    Parameters
    ----------
    da : xarray.DataArray
        Two dimensions; the first is drawn along y, the second along x.
    cmap, vmin, vmax : optional
        Colormap and limits.
    title : str, optional
        Defaults to the variable's title plus the selection/reduction notes in attrs.
    complete : xarray.DataArray of bool, optional
        Same dims; False cells (a pending or failed scenario underneath) are grey.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
        With a colorbar labelled ``symbol [units]``.
    """
    if da.ndim != 2:
        raise ValueError(f"a map needs exactly 2 dimensions, got {list(da.dims)}")
    fig, ax = _figure_and_axes(ax, (7.5, 4.8))
    mesh = _mesh(ax, da, cmap=cmap, vmin=vmin, vmax=vmax)
    _mask_cells(ax, da, complete)
    _label_map(fig, ax, da, mesh, short_label(da),
               short_title(title if title is not None else map_title(da), 60), 10)
    return fig


def _label_map(fig: Figure, ax: Axes, da: xr.DataArray, mesh: Any, colorbar_label: str,
               title: str, fontsize: float) -> None:
    """Axis labels from the map's (y, x) dims, the colorbar and the title."""
    ydim, xdim = (str(d) for d in da.dims)
    ax.set_xlabel(dim_label(da, xdim))
    ax.set_ylabel(dim_label(da, ydim))
    fig.colorbar(mesh, ax=ax, label=colorbar_label)
    ax.set_title(title, fontsize=fontsize)


def map_title(da: xr.DataArray) -> str:
    """Variable title plus what was selected and what was maxed over.

    Parameters
    ----------
    da : the mapped array (its attrs say what was selected and maxed over)
    """
    title = title_of(da)
    notes = []
    if da.attrs.get("selection"):
        notes.append(str(da.attrs["selection"]))
    reduced = da.attrs.get("reduced_with_max_over")
    if reduced:
        notes.append("max over " + ", ".join(map(str, reduced)))
    return title + (f" ({'; '.join(notes)})" if notes else "")


def _quiet_max(da: xr.DataArray, dims: Sequence[str]) -> xr.DataArray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return da.max(list(dims), skipna=True).compute() if dims else da.compute()


def plot_speed_map(
    ds: xr.Dataset,
    var: str,
    y: str,
    speed_dim: str = "speed",
    *,
    sel: Mapping[str, Any] | None = None,
    limit: float | None = None,
    max_panels: int = MAX_MAP_PANELS,
) -> Figure:
    """Peak map over speed (x) and a swept dim (y), small multiples over the options.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep store.
    var : str
        Response variable (colour, shared scale across panels).
    y : str
        Swept dimension along y, e.g. ``n_modes`` or ``span_fraction``.
    speed_dim : str
        Speed dimension [m/s].
    sel : mapping, optional
        Labels selected first.
    limit : float, optional
        Drawn as a white contour at that level (units of ``var``).
    max_panels : int
        The remaining option dims get one panel per combination up to this many;
        beyond, they are reduced with max (worst case, stated in the title).

    Returns
    -------
    matplotlib.figure.Figure
    """
    da = select(mask_unfinished(ds, ds[var]), sel)
    rest = [str(d) for d in da.dims if d not in (speed_dim, y) and d != "tmd_index"]
    combos = list(np.ndindex(*(da.sizes[d] for d in rest)))
    panel_dims = rest if 1 < len(combos) <= max_panels else []
    reduced = [d for d in da.dims if d not in (speed_dim, y, *panel_dims)]
    peak = _quiet_max(da, reduced)
    complete = da.notnull().all(reduced).compute() if reduced else da.notnull().compute()
    panels = list(np.ndindex(*(peak.sizes[d] for d in panel_dims))) or [()]
    fig, axes = panel_grid(len(panels), panel=(4.6, 2.9))
    values = np.asarray(peak.values, dtype=float)
    vmin, vmax = (float(np.nanmin(values)), float(np.nanmax(values))) if np.isfinite(values).any() else (0.0, 1.0)
    speeds = coord_values(peak, speed_dim).astype(float)
    mesh = None
    for ax, index in zip(axes, panels, strict=True):
        where = {d: int(i) for d, i in zip(panel_dims, index, strict=True)}
        part = peak.isel(where).transpose(y, speed_dim)
        mesh = _mesh(ax, part, cmap="viridis", vmin=vmin, vmax=vmax)
        _mask_cells(ax, part, complete.isel(where).transpose(y, speed_dim))
        labels = {d: to_python(peak[d].values[i]) for d, i in where.items()}
        psel = {**dict(sel or {}), **labels}
        mark_critical_speeds(ax, ds, float(speeds.min()), float(speeds.max()), store_modes(ds), psel)
        if limit is not None and part.shape[0] > 1 and np.isfinite(part.values).any():
            _limit_contour(ax, part, speeds, speed_dim, y, limit)
        if labels:
            ax.set_title(", ".join(value_text(d, v) for d, v in labels.items()), fontsize=9, loc="left")
        if is_bottom(axes, ax):
            ax.xaxis.set_tick_params(labelbottom=True)
            ax.set_xlabel(dim_label(ds, speed_dim))
        if ax.get_subplotspec().colspan.start == 0:
            ax.set_ylabel(dim_label(ds, y))
    cbar = fig.colorbar(mesh, ax=axes, label=short_label(ds[var], var), shrink=0.9)
    if limit is not None:
        cbar.ax.axhline(limit, color="white", lw=1.5, ls="-.")
    notes = _speed_map_notes(ds, sel, reduced, complete)
    fig.suptitle(short_title(f"{title_of(ds[var], var)}" + (f" ({'; '.join(notes)})" if notes else ""), 110),
                 fontsize=10)
    return fig


def _limit_contour(ax: Axes, part: xr.DataArray, speeds: np.ndarray, speed_dim: str, y: str,
                   limit: float) -> None:
    """The limit as a white dash-dotted contour over one panel's cells."""
    xs = speeds if _axis(part, speed_dim)[1] is None else np.arange(speeds.size)
    ys = np.arange(part.shape[0]) if _axis(part, y)[1] is not None else coord_values(part, y).astype(float)
    cs = ax.contour(xs, ys, np.asarray(part.values, float), levels=[limit], colors="white",
                    linewidths=1.5, linestyles="-.")
    cs.set_gid("limit")


def _speed_map_notes(ds: xr.Dataset, sel: Mapping[str, Any] | None, reduced: Sequence[str],
                     complete: xr.DataArray) -> list[str]:
    """What the title says beside the variable: selection, reduction, gaps, 2 f_1 L."""
    notes = [value_text(k, v) for k, v in (sel or {}).items()]
    red = [d for d in reduced if d != "tmd_index"]
    if red:
        notes.append("max over " + ", ".join(red))
    if complete.size and not bool(complete.all()):
        notes.append("grey: pending or failed")
    v1 = first_critical_speed(ds, sel)
    if v1 is not None:
        notes.append(f"2f₁L = {v1:.1f} m/s")
    return notes


def _cell_text(v: float, units: str, ref: float | None, at: float) -> str:
    """A map cell's value, its change from the baseline ``ref`` and the speed ``at``."""
    if not np.isfinite(v):
        return "pending"
    text = f"{v:.4g} {units}".replace(" -", "")
    if ref is not None and ref != 0:
        text += "\n(baseline)" if v == ref else f"\n{100 * (v - ref) / ref:+.2f} %"
    if np.isfinite(at):
        text += f"\nat {at:.1f} m/s"
    return text


def plot_category_map(
    da: xr.DataArray,
    baseline: Mapping[str, Any] | None = None,
    *,
    where: xr.DataArray | None = None,
    complete: xr.DataArray | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Option x option map with each cell's value written in it, coloured by its change.

    Parameters
    ----------
    da : xarray.DataArray
        2-D ``(y, x)``, e.g. ``peak_response_map(ds, "daf", "controller", "tmd")``.
    baseline : mapping, optional
        The reference cell, e.g. ``{"tmd": "none", "controller": "passive"}``; every
        other cell also shows its change from it [%].
    where : xarray.DataArray, optional
        Same dims: the speed [m/s] at which each cell's maximum occurs (written too).
    complete : xarray.DataArray of bool, optional
        False cells are greyed (a pending or failed scenario underneath).
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
        Coloured by the change from the baseline cell [%] on a diverging scale that is
        white at the baseline (stated on the colorbar), so a 0.6 % difference looks
        like one; without a baseline, by value with the scale starting at 0.
    """
    if da.ndim != 2:
        raise ValueError(f"a map needs exactly 2 dimensions, got {list(da.dims)}")
    ny, nx = da.shape
    fig, ax = _figure_and_axes(ax, (max(4.8, 1.6 * nx + 2.6), max(3.2, 0.9 * ny + 1.8)))
    values = np.asarray(da.values, dtype=float)
    ref = None
    if baseline:
        try:
            ref = float(da.sel({k: v for k, v in baseline.items() if k in da.dims}).values)
        except (KeyError, TypeError, ValueError):
            ref = None
    if ref is not None and ref != 0 and np.isfinite(ref):
        # colour = change from the baseline cell, white at the baseline: a 0.6 % change
        # looks like 0.6 %, not like the whole range
        with np.errstate(invalid="ignore"):
            change = 100.0 * (values - ref) / ref
        limit = max(float(np.nanmax(np.abs(change))) if np.isfinite(change).any() else 0.0,
                    MIN_CHANGE_LIMIT)
        shown = xr.DataArray(change, dims=da.dims, coords=da.coords)
        mesh = _mesh(ax, shown, cmap="RdBu_r", vmin=-limit, vmax=limit)
        base_text = ", ".join(value_text(k, v) for k, v in baseline.items() if k in da.dims)
        cbar_label = f"change from {base_text} [%]"
        norm = np.abs(change) / limit
    else:
        finite = values[np.isfinite(values)]
        vmax = float(finite.max()) if finite.size else 1.0
        vmin = 0.0 if not finite.size or finite.min() >= 0 else float(finite.min())
        mesh = _mesh(ax, da, cmap="Blues", vmin=vmin, vmax=vmax if vmax > vmin else vmin + 1.0)
        cbar_label = f"{short_label(da)} (colour from {vmin:g})"
        norm = (values - vmin) / max(vmax - vmin, 1e-300)
    _mask_cells(ax, da, complete)
    units = units_text(da.attrs.get("units"))
    for i in range(ny):
        for j in range(nx):
            at = float(where.values[i, j]) if where is not None else float("nan")
            text = _cell_text(values[i, j], units, ref, at)
            dark = bool(np.isfinite(norm[i, j]) and norm[i, j] > 0.6)
            ax.text(j, i, text, ha="center", va="center", fontsize=8,
                    color="white" if dark else "black", gid="cell-value")
    _label_map(fig, ax, da, mesh, cbar_label,
               short_title(f"{short_label(da)}: " + map_title(da), 55), 9)
    return fig


def change_limits(values: np.ndarray) -> float:
    """Symmetric colour limit [%]: the 95 % quantile of |change|, at least 1 %.

    Parameters
    ----------
    values : changes [%] (NaN ignored)
    """
    finite = np.abs(values[np.isfinite(values)])
    q = float(np.quantile(finite, CHANGE_QUANTILE)) if finite.size else 0.0
    return max(q, MIN_CHANGE_LIMIT)


def plot_reduction_map(
    da: xr.DataArray, *, cmap: str = "RdBu_r", title: str | None = None, ax: Axes | None = None
) -> Figure:
    """Change of a response between two options (from ``reduction_map``), centred on 0.

    Parameters
    ----------
    da : xarray.DataArray
        A ``reduction_map`` result [%] (positive = lower); drawn as change [%] =
        -reduction = 100 (on - off) / off, so negative = the treated option lowers
        the response. 2-D ``(y, x)`` for a heatmap, 1-D for a line or bars.
    cmap : str
        Diverging colormap (blue = lower, red = higher); limits are symmetric,
        +-max(q95 |change|, 1 %), so neither noise nor one outlier fills the scale;
        values beyond are shown by the colorbar's arrows.
    title : str, optional
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    change = -da
    change.attrs = {**da.attrs, "units": "%"}
    change.name = "change"
    values = np.asarray(change.values, dtype=float)
    limit = change_limits(values)
    on, off = da.attrs.get("on", "on"), da.attrs.get("off", "off")
    var = str(da.name).removesuffix("_reduction")
    symbol = short_label(xr.DataArray(0, name=var, attrs={"units": "-"}), var).split(" [")[0]
    notes = [f"negative = {on} lower"]
    if da.attrs.get("selection"):
        notes.append(str(da.attrs["selection"]))
    if da.attrs.get("reduced_with_max_over"):
        notes.append("max over " + ", ".join(map(str, da.attrs["reduced_with_max_over"])))
    head = title if title is not None else f"{symbol}: {on} vs {off} ({'; '.join(notes)})"
    if change.ndim == 2:
        ydim, xdim = (str(d) for d in change.dims)
        fig, ax = _figure_and_axes(ax, (7.5, 3.8))
        mesh = _mesh(ax, change, cmap=cmap, vmin=-limit, vmax=limit)
        ax.set_xlabel(dim_label(change, xdim))
        ax.set_ylabel(dim_label(change, ydim))
        fig.colorbar(mesh, ax=ax, label="change [%]", extend="both")
        ax.set_title(short_title(head, 60), fontsize=10)
        return fig
    if change.ndim != 1:
        raise ValueError(f"a change plot needs 1 or 2 dimensions, got {list(da.dims)}")
    dim = str(change.dims[0])
    fig, ax = _figure_and_axes(ax, (7.5, 3.6))
    coords = coord_values(change, dim)
    if is_numeric(coords) and coords.size > 1:
        ax.plot(coords.astype(float), values, color="#0072B2", lw=1.5, gid="curve")
    else:
        ticks = [_tick(v) for v in coords]
        ax.bar(np.arange(len(ticks)), values,
               color=["#0072B2" if v <= 0 else "#D55E00" for v in np.nan_to_num(values)], gid="curve")
        ax.set_xticks(np.arange(len(ticks)), ticks)
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.set_xlabel(dim_label(change, dim))
    ax.set_ylabel("change [%]")
    ax.set_title(short_title(head, 60), fontsize=10)
    ax.grid(True, alpha=0.3)
    return fig
