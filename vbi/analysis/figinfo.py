"""What a figure shows, read from its artists: labels, lines per panel, colour limits.

``vbi-report`` writes this next to the figures (``figures.json``) so that tests, and
anyone auditing a report, can check a figure without looking at its pixels.
"""

from __future__ import annotations

from typing import Any

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def _gids(ax: Axes) -> dict[str, int]:
    counts: dict[str, int] = {}
    for artist in [*ax.lines, *ax.collections, *ax.patches, *ax.texts]:
        gid = artist.get_gid()
        if gid:
            counts[gid] = counts.get(gid, 0) + 1
    return counts


def _secondary(ax: Axes, gid: str) -> Axes | None:
    return next((c for c in ax.child_axes if c.get_gid() == gid), None)


def _is_colorbar(ax: Axes) -> bool:
    return hasattr(ax, "_colorbar")


def describe_panel(ax: Axes) -> dict[str, Any]:
    """Labels, counts of tagged artists, top-axis ticks and the colour limits of one panel.

    Parameters
    ----------
    ax : the matplotlib Axes
    """
    gids = _gids(ax)
    crit = _secondary(ax, "critical-axis")
    alpha = _secondary(ax, "alpha-axis")
    meshes = [c for c in ax.collections if hasattr(c, "get_clim") and c.get_array() is not None
              and c.get_gid() != "pending"]
    info: dict[str, Any] = {
        "title": ax.get_title(loc="center") or ax.get_title(loc="left"),
        "note": ax.get_title(loc="right"),
        "xlabel": ax.get_xlabel(),
        "ylabel": ax.get_ylabel(),
        "lines": gids.get("curve", 0),
        "bands": gids.get("band", 0),
        "edge_peaks": gids.get("edge-peak", 0),
        "pending": gids.get("pending", 0),
        "failed": gids.get("failed", 0),
        "limit": gids.get("limit", 0) + gids.get("limit-off-scale", 0) > 0,
        "cell_values": [t.get_text() for t in ax.texts if t.get_gid() == "cell-value"],
        "critical_ticks": [t.get_text() for t in crit.get_xticklabels()] if crit else [],
        "alpha_axis": alpha.get_xlabel() if alpha else "",
        "legend": ax.get_legend() is not None,
        "clim": list(map(float, meshes[0].get_clim())) if meshes else None,
        "cmap": meshes[0].get_cmap().name if meshes else None,
    }
    return info


def describe_figure(fig: Figure, drawn: bool = False) -> dict[str, Any]:
    """Metadata of every data panel and colorbar of ``fig``, and whether text is cut.

    Parameters
    ----------
    fig : matplotlib Figure
    drawn : bool
        The figure was just saved or drawn, so its layout is final (saves a draw).

    Returns
    -------
    dict
        ``suptitle``; ``panels`` (see :func:`describe_panel`); ``colorbars`` (label,
        limits, extend); ``legend_entries`` (figure-level legends); ``clipped_text``
        (texts that run past the figure edge, e.g. a cut title; should be empty).
    """
    if not hasattr(fig.canvas, "get_renderer"):
        FigureCanvasAgg(fig)
    if not drawn:
        fig.draw_without_rendering()  # lay out (constrained) so that extents are final
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    panels, colorbars = [], []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        if _is_colorbar(ax):
            cb = ax._colorbar  # type: ignore[attr-defined]
            colorbars.append({"label": cb.ax.get_ylabel() or cb.ax.get_xlabel(),
                              "clim": [float(cb.vmin), float(cb.vmax)], "extend": cb.extend})
            continue
        if ax.get_gid() in ("critical-axis", "alpha-axis"):
            continue
        panels.append(describe_panel(ax))
    legend_entries = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    for ax in fig.axes:
        if ax.get_legend() is not None:
            legend_entries += [t.get_text() for t in ax.get_legend().get_texts()]
    box = fig.bbox
    clipped = []
    texts = [fig._suptitle] if fig._suptitle is not None else []  # type: ignore[attr-defined]
    for leg in fig.legends:
        texts += list(leg.get_texts())
    for ax in fig.axes:
        if ax.get_legend() is not None:
            texts += list(ax.get_legend().get_texts())
        if ax.get_visible():
            texts += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]  # type: ignore[attr-defined]
    for text in texts:
        if not text.get_text():
            continue
        ext = text.get_window_extent(renderer)
        if ext.x0 < box.x0 - 1 or ext.x1 > box.x1 + 1 or ext.y0 < box.y0 - 1 or ext.y1 > box.y1 + 1:
            clipped.append(text.get_text())
    return {
        "suptitle": fig._suptitle.get_text() if fig._suptitle is not None else "",  # type: ignore[attr-defined]
        "panels": panels,
        "colorbars": colorbars,
        "legend_entries": legend_entries,
        "clipped_text": clipped,
    }
