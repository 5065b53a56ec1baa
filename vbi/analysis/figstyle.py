"""Shared figure furniture: panel grids, critical-speed ticks, the alpha axis, marks.

Every data artist carries a ``gid`` (``curve``, ``band``, ``critical``, ``limit``,
``pending``, ``failed``, ``edge-peak``, ``cell-value``) so that
:func:`vbi.analysis.figinfo.describe_figure` can say what a figure shows without
looking at pixels.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from vbi.analysis._validate import coord_values
from vbi.analysis.tables import analytic_critical_speeds

#: Colour-blind safe qualitative palette (Okabe & Ito), 8 colours.
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442")
LINESTYLES = ("-", "--", ":", "-.")
#: Lines per panel beyond which a panel shows an envelope plus a few highlighted lines.
MAX_LINES = 8
SUBSCRIPT = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
PENDING_COLOR = "0.82"


def panel_grid(
    n: int, panel: tuple[float, float] = (4.6, 3.2), sharey: bool = True
) -> tuple[Figure, list[Axes]]:
    """A figure with ``n`` panels (1, 2, 2x2, 2x3, ...) sharing x (and y).

    Parameters
    ----------
    n : number of panels
    panel : width and height of one panel [inch]
    sharey : whether the panels share the y axis
    """
    ncols = n if n <= 3 else 2 if n == 4 else 3
    nrows = int(np.ceil(n / ncols))
    fig = Figure(figsize=(panel[0] * ncols + 0.6, panel[1] * nrows + 1.0), layout="constrained")
    grid = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True, sharey=sharey, squeeze=False))
    axes = list(grid.ravel())
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes[:n]


def is_bottom(axes: Sequence[Axes], ax: Axes) -> bool:
    """True if no visible panel sits below ``ax`` (it carries the x labels).

    Parameters
    ----------
    axes : every panel of the figure
    ax : the panel asked about
    """
    spec = ax.get_subplotspec()
    below = [
        a
        for a in axes
        if a.get_subplotspec().colspan.start == spec.colspan.start
        and a.get_subplotspec().rowspan.start > spec.rowspan.start
    ]
    return not below


def _critical_groups(
    ds: xr.Dataset, lo: float, hi: float, max_modes: int, sel: Mapping[str, Any]
) -> list[tuple[float, list[tuple[str, int]]]]:
    """Analytic critical speeds in [lo, hi] for modes <= max_modes, coinciding ones merged.

    Returns ``[(speed, [(definition, j), ...]), ...]`` sorted by speed; empty when the
    speeds are unknown or depend on a dimension that is not selected (a swept span).
    """
    crit = analytic_critical_speeds(ds)
    if crit is None:
        return []
    crit = crit.sel({k: v for k, v in sel.items() if k in crit.dims}).compute()
    groups: dict[float, list[tuple[str, int]]] = {}
    for name in ("paper", "resonance"):
        arr = crit[name]
        if set(arr.dims) - {"mode"}:
            return []
        modes = coord_values(arr, "mode") if "mode" in arr.dims else np.array([1])
        for j, v in zip(modes, np.asarray(arr.values, dtype=float).reshape(-1), strict=True):
            if int(j) > max_modes or not np.isfinite(v) or not lo <= v <= hi:
                continue
            key = next((k for k in groups if abs(k - v) <= 1e-6 * max(abs(v), 1.0)), float(v))
            groups.setdefault(key, []).append((name, int(j)))
    return sorted(groups.items())


def critical_text(names: list[tuple[str, int]]) -> str:
    """Tick label: ``2f₁L`` (mode 1, both definitions), ``2f₂L/2``, ``2f₂L = 2f₄L/4``.

    Parameters
    ----------
    names : (definition, mode) of each critical speed at one tick (``paper`` or
        ``resonance``, j)
    """
    parts = []
    for name, j in sorted(names, key=lambda n: (n[0] != "paper", n[1])):
        sub = str(j).translate(SUBSCRIPT)
        text = f"2f{sub}L" if name == "paper" or j == 1 else f"2f{sub}L/{j}"
        if text not in parts:
            parts.append(text)
    return " = ".join(parts)


def mark_critical_speeds(
    ax: Axes,
    ds: xr.Dataset,
    lo: float,
    hi: float,
    max_modes: int,
    sel: Mapping[str, Any] | None = None,
    label_ticks: bool = True,
) -> list[float]:
    """Critical speeds as faint vertical guides plus labelled ticks on the top axis.

    Parameters
    ----------
    ax : the panel
    ds : the store (its modal variables)
    lo, hi : the speed range drawn [m/s]
    max_modes : highest mode number marked
    sel : selection of the modal variables (a fixed bridge), or None
    label_ticks : whether the top-axis ticks get labels

    Ticks replace text under the curves (which the curves overran). Returns the speeds.
    """
    groups = _critical_groups(ds, lo, hi, max_modes, dict(sel or {}))
    if not groups:
        return []
    speeds = [v for v, _ in groups]
    for v in speeds:
        ax.axvline(v, color="0.6", lw=0.7, ls=(0, (4, 3)), zorder=0.5, gid="critical")
    top = ax.secondary_xaxis("top")
    top.set_xticks(speeds, [critical_text(n) for _, n in groups] if label_ticks else [])
    top.tick_params(axis="x", labelsize=7, length=3, pad=1, colors="0.3")
    top.set_gid("critical-axis")
    return speeds


def store_modes(ds: xr.Dataset) -> int:
    """Highest mode number whose frequency the store holds (10 if it has none).

    Parameters
    ----------
    ds : the store
    """
    return int(np.max(coord_values(ds, "mode"))) if "mode" in ds.coords else 10


def first_critical_speed(ds: xr.Dataset, sel: Mapping[str, Any] | None = None) -> float | None:
    """2 f_1 L [m/s] if it is one number for the selection (the bridge is fixed), else None.

    Parameters
    ----------
    ds : the store
    sel : selection (e.g. one span length), or None
    """
    crit = analytic_critical_speeds(ds)
    if crit is None:
        return None
    paper = crit["paper"].sel({k: v for k, v in (sel or {}).items() if k in crit.dims})
    if "mode" in paper.dims:
        paper = paper.isel(mode=0)
    values = np.unique(np.round(np.asarray(paper.values, dtype=float).reshape(-1), 9))
    values = values[np.isfinite(values)]
    return float(values[0]) if values.size == 1 and values[0] > 0 else None


def add_alpha_axis(ax: Axes, v1: float) -> None:
    """A secondary x axis below the speed axis in alpha = v / (2 f_1 L) [-].

    Parameters
    ----------
    ax : the panel
    v1 : 2 f_1 L [m/s], the speed at alpha = 1
    """
    sec = ax.secondary_xaxis(-0.2, functions=(lambda v: v / v1, lambda a: a * v1))
    sec.set_xlabel("α = v / (2 f₁ L) [-]", fontsize=8)
    sec.tick_params(axis="x", labelsize=7)
    sec.set_gid("alpha-axis")


def shade_missing(ax: Axes, speeds: np.ndarray, missing: np.ndarray, failed: np.ndarray) -> None:
    """Grey spans where a scenario of the panel is pending, red ticks where one failed.

    Parameters
    ----------
    ax : the panel
    speeds : the speeds drawn [m/s]
    missing : per speed, whether a scenario is pending or failed
    failed : per speed, whether a scenario failed
    """
    step = np.diff(speeds).min() if speeds.size > 1 else 1.0
    for i in np.flatnonzero(missing):
        ax.axvspan(
            speeds[i] - step / 2, speeds[i] + step / 2, color=PENDING_COLOR, lw=0, zorder=0,
            gid="pending",
        )
    if failed.any():
        ax.plot(
            speeds[failed], np.zeros(int(failed.sum())), ls="none", marker="x", color="crimson",
            ms=5, transform=ax.get_xaxis_transform(), clip_on=False, gid="failed",
        )


def limit_line(ax: Axes, limit: float | None, units: str, data_max: float | None = None) -> None:
    """A horizontal limit (e.g. 3.5 m/s^2 deck acceleration) labelled in the legend.

    Parameters
    ----------
    ax : the panel
    limit : the limit in the variable's units, or None (nothing drawn)
    units : its units for the legend
    data_max : the largest value drawn, or None

    A limit far above the data (more than twice its maximum) would squash the curves
    to the bottom of the panel: it is then stated in the legend instead, with the
    margin, and the axis keeps the data's range.
    """
    if limit is None:
        return
    if data_max is not None and np.isfinite(data_max) and 0 < 2.0 * data_max < limit:
        # stated in the legend (an empty line), where it never hides data
        ax.plot([], [], ls="none", gid="limit-off-scale",
                label=f"{limit_text(limit, units)} is above the axis (max = "
                f"{100 * data_max / limit:.0f} % of it)")
        return
    ax.axhline(limit, color="crimson", lw=1.3, ls="-.", gid="limit", label=limit_text(limit, units))


def note_right(ax: Axes, text: str) -> None:
    """Add a short note to the panel's right-hand title (after any note already there).

    Parameters
    ----------
    ax : the panel
    text : the note
    """
    old = ax.get_title(loc="right")
    ax.set_title(f"{old}; {text}" if old else text, loc="right", fontsize=7, color="0.3")


def limit_text(limit: float, units: str) -> str:
    """Legend text of a limit line, ``limit 3.5 m/s^2``.

    Parameters
    ----------
    limit : the limit in the variable's units
    units : its units
    """
    return f"limit {limit:g}" + (f" {units}" if units != "-" else "")


def short_title(text: str, width: int = 70) -> str:
    """Wrap a title so it never runs past the figure edge.

    Parameters
    ----------
    text : the title
    width : characters per line
    """
    import textwrap

    return "\n".join(textwrap.wrap(text, width)) or text
