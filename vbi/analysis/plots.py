"""Matplotlib figures for sweep stores: critical-speed curves, peak maps, reduction maps.

Figures are built with :class:`matplotlib.figure.Figure` directly (no pyplot, no
global backend switch), so they render with Agg in scripts and display inline in
notebooks. Axis and colorbar labels come from ``long_name`` and ``units`` attrs.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.transforms import blended_transform_factory

from vbi.analysis._validate import (
    coord_label,
    coord_values,
    is_numeric,
    label_of,
    match_label,
    select,
    to_python,
)
from vbi.analysis.curves import critical_speed_curves, curve_peaks
from vbi.analysis.tables import DEFINITIONS, analytic_critical_speeds

LINESTYLES = {"paper": "--", "resonance": ":"}


def _figure_and_axes(ax: Axes | None, figsize: tuple[float, float]) -> tuple[Figure, Axes]:
    if ax is not None:
        return ax.figure, ax  # type: ignore[return-value]
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots()


def _combo_label(coords: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in coords.items()) or "all"


def _critical_lines(
    ds: xr.Dataset, lo: float, hi: float, max_modes: int, sel: Mapping[str, Any] | None = None
) -> list[tuple[str, int, float]]:
    """(definition, mode, speed) of analytic critical speeds inside [lo, hi].

    Where the speeds depend on a sweep dim (a swept ``length``), every distinct value
    is returned, after applying the labels of ``sel`` that concern them.
    """
    crit = analytic_critical_speeds(ds)
    if crit is None:
        return []
    crit = crit.sel({k: v for k, v in (sel or {}).items() if k in crit.dims}).compute()
    lines: list[tuple[str, int, float]] = []
    for name in DEFINITIONS:
        arr = crit[name] if "mode" in crit[name].dims else crit[name].expand_dims(mode=[1])
        modes = coord_values(arr, "mode")
        values = np.asarray(arr.transpose("mode", ...).values, dtype=float).reshape(modes.size, -1)
        for j, row in zip(modes, values, strict=True):
            if int(j) > max_modes:
                continue
            for v in np.unique(np.round(row[np.isfinite(row)], 6)):
                if lo <= v <= hi:
                    lines.append((name, int(j), float(v)))
    return lines


def _group_coinciding(
    lines: list[tuple[str, int, float]],
) -> list[tuple[float, list[tuple[str, int]]]]:
    """Merge critical speeds that coincide (2 f_j L / j = j * 2 f_1 L hits paper speeds)."""
    groups: dict[float, list[tuple[str, int]]] = {}
    for name, j, v in lines:
        key = next((k for k in groups if abs(k - v) <= 1e-6 * max(abs(v), 1.0)), v)
        groups.setdefault(key, []).append((name, j))
    return sorted(groups.items())


def _critical_text(names: list[tuple[str, int]]) -> str:
    """Label such as ``2 f2 L (paper, mode 2) = 2 f4 L / 4 (resonance, mode 4)``."""
    modes = {j for _, j in names}
    if len(names) == 2 and len(modes) == 1:  # mode j with j = 1: both definitions agree
        j = modes.pop()
        return f"2 f{j} L (paper = resonance, mode {j})"
    parts = []
    for name, j in names:
        formula = f"2 f{j} L" if name == "paper" else f"2 f{j} L / {j}"
        parts.append(f"{formula} ({name}, mode {j})")
    return " = ".join(parts)


def plot_critical_speed_curves(
    ds: xr.Dataset,
    var: str = "daf",
    speed_dim: str = "speed",
    *,
    sel: Mapping[str, Any] | None = None,
    mark_critical: bool = True,
    mark_peaks: bool = True,
    max_modes: int = 10,
    max_legend: int = 16,
    ax: Axes | None = None,
) -> Figure:
    """Response versus speed, one line per combination of the other dimensions.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep store.
    var : str
        Response variable (y axis, labelled from its ``long_name``/``units``).
    speed_dim : str
        Speed dimension [m/s] (x axis).
    sel : mapping, optional
        Labels to select first, e.g. ``{"controller": "passive"}``.
    mark_critical : bool
        Draw the analytic critical speeds inside the speed range as vertical lines:
        dashed for the paper's 2 f_j L, dotted for the resonance 2 f_j L / j (one
        line where both coincide, i.e. mode 1), labelled with definition and mode.
    mark_peaks : bool
        Mark each curve's global maximum (refined location).
    max_modes : int
        Highest mode whose critical speeds are drawn.
    max_legend : int
        Curves are listed in the legend only if there are at most this many.
    ax : matplotlib Axes, optional
        Draw into this axes instead of a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    curves = select(critical_speed_curves(ds, var, speed_dim), sel)
    speeds = coord_values(curves, speed_dim).astype(float)
    others = [str(d) for d in curves.dims if d != speed_dim]
    labels = [coord_values(curves, d) for d in others]
    values = np.asarray(curves.values, dtype=float).reshape(-1, speeds.size)
    fig, ax = _figure_and_axes(ax, (8.0, 4.8))
    n_lines = values.shape[0]
    for flat, index in enumerate(np.ndindex(*(curves.sizes[d] for d in others))):
        coords = {d: to_python(labels[k][index[k]]) for k, d in enumerate(others)}
        (line,) = ax.plot(
            speeds,
            values[flat],
            lw=1.4,
            label=_combo_label(coords) if n_lines <= max_legend else None,
        )
        if mark_peaks:
            top = [p for p in curve_peaks(speeds, values[flat]) if p["is_global"]]
            for p in top:
                ax.plot([p["speed"]], [p["value"]], marker="o", ms=4, color=line.get_color())
    if mark_critical and speeds.size:
        trans = blended_transform_factory(ax.transData, ax.transAxes)
        lines = _critical_lines(
            ds,
            float(speeds.min()),
            float(speeds.max()),
            max_modes,
            {k: match_label(ds[var], k, v) for k, v in (sel or {}).items()},
        )
        for v, names in _group_coinciding(lines):
            style = LINESTYLES["paper" if any(n == "paper" for n, _ in names) else "resonance"]
            ax.axvline(v, color="0.35", lw=1.0, ls=style)
            ax.text(
                v,
                0.98,
                f" {_critical_text(names)}",
                rotation=90,
                va="top",
                ha="right",
                fontsize=7,
                color="0.25",
                transform=trans,
            )
    ax.set_xlabel(coord_label(curves, speed_dim))
    ax.set_ylabel(label_of(curves, var))
    title = str(curves.attrs.get("long_name", var))
    if sel:
        title += " (" + _combo_label(dict(sel)) + ")"
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if 0 < n_lines <= max_legend and others:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return fig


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
    return np.arange(n + 1) - 0.5, [str(to_python(v)) for v in values]


def plot_map(
    da: xr.DataArray,
    *,
    cmap: str = "viridis",
    vmin: float | None = None,
    vmax: float | None = None,
    title: str | None = None,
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
        Defaults to the ``long_name`` plus the selection/reduction notes in attrs.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
        With a colorbar labelled ``long_name [units]``.
    """
    if da.ndim != 2:
        raise ValueError(f"a map needs exactly 2 dimensions, got {list(da.dims)}")
    ydim, xdim = (str(d) for d in da.dims)
    xedges, xticks = _axis(da, xdim)
    yedges, yticks = _axis(da, ydim)
    fig, ax = _figure_and_axes(ax, (7.5, 4.8))
    mesh = ax.pcolormesh(
        xedges,
        yedges,
        np.asarray(da.values, dtype=float),
        cmap=cmap,
        vmin=vmin,
        vmax=vmax,
        shading="flat",
    )
    if xticks is not None:
        ax.set_xticks(np.arange(len(xticks)), xticks, rotation=30 if len(xticks) > 6 else 0)
    if yticks is not None:
        ax.set_yticks(np.arange(len(yticks)), yticks)
    ax.set_xlabel(coord_label(da, xdim))
    ax.set_ylabel(coord_label(da, ydim))
    fig.colorbar(mesh, ax=ax, label=label_of(da))
    ax.set_title(title if title is not None else _map_title(da), fontsize=10)
    return fig


def _map_title(da: xr.DataArray) -> str:
    title = str(da.attrs.get("long_name", da.name))
    notes = []
    if da.attrs.get("selection"):
        notes.append(str(da.attrs["selection"]))
    reduced = da.attrs.get("reduced_with_max_over")
    if reduced:
        notes.append("max over " + ", ".join(map(str, reduced)))
    return title + (f"\n({'; '.join(notes)})" if notes else "")


def plot_reduction_map(
    da: xr.DataArray, *, cmap: str = "RdBu", title: str | None = None, ax: Axes | None = None
) -> Figure:
    """Percent-reduction map (from ``reduction_map``) on a diverging colormap centred at 0.

    Parameters
    ----------
    da : xarray.DataArray
        Reduction [%], 2-D ``(y, x)`` for a heatmap or 1-D for a line (numeric axis)
        or bar (categorical axis) plot. Positive (blue) = the treated option lowers
        the response.
    cmap : str
        Diverging colormap; limits are symmetric, +-max |reduction|.
    title : str, optional
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    finite = np.asarray(da.values, dtype=float)
    finite = finite[np.isfinite(finite)]
    limit = float(np.max(np.abs(finite))) if finite.size else 1.0
    limit = limit if limit > 0 else 1.0
    if da.ndim == 2:
        # the long name goes in the title; the colorbar only needs "reduction [%]"
        short = da.copy()
        short.attrs = {**da.attrs, "long_name": "reduction", "units": "%"}
        title = title if title is not None else _map_title(da)
        return plot_map(short, cmap=cmap, vmin=-limit, vmax=limit, title=title, ax=ax)
    if da.ndim != 1:
        raise ValueError(f"a reduction plot needs 1 or 2 dimensions, got {list(da.dims)}")
    dim = str(da.dims[0])
    fig, ax = _figure_and_axes(ax, (7.5, 4.2))
    values = np.asarray(da.values, dtype=float)
    coords = coord_values(da, dim)
    if is_numeric(coords) and coords.size > 1:
        ax.plot(coords.astype(float), values, color="tab:blue", lw=1.5)
    else:
        ticks = [str(to_python(v)) for v in coords]
        ax.bar(
            np.arange(len(ticks)),
            values,
            color=["tab:blue" if v >= 0 else "tab:red" for v in np.nan_to_num(values)],
        )
        ax.set_xticks(np.arange(len(ticks)), ticks)
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.set_xlabel(coord_label(da, dim))
    ax.set_ylabel(label_of(da))
    ax.set_title(title if title is not None else _map_title(da), fontsize=10)
    ax.grid(True, alpha=0.3)
    return fig


def save_figure(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` as PNG (Agg) and return the path; parent directories are created."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, format="png")
    return path
