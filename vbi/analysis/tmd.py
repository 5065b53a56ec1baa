"""TMD effect against speed: envelopes with and without TMDs, percent reduction, limit.

Works on any Dataset with a layout dim (``tmd``: option names, e.g. from
``vbi-sweep sweep.axes.tmd=[none,paper_tuned]``, or the one ``vbi-tune`` builds) and a
speed dim; every other sweep dim (vehicles, seeds, ...) is reduced by its maximum,
which is the envelope a designer checks against a limit. Figures use
:class:`matplotlib.figure.Figure` directly (no pyplot), like :mod:`vbi.analysis.plots`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from vbi.analysis._validate import NON_SWEEP_DIMS

#: EN 1990 Annex A2 (A2.4.4.2.1): peak deck acceleration limit for ballasted track [m/s^2]
BALLASTED_LIMIT = 3.5


def tmd_envelope(ds: xr.Dataset, variable: str = "midspan_acc_max", speed_dim: str = "speed",
                 layout_dim: str = "tmd", reference: str = "none") -> xr.Dataset:
    """Envelope per layout and speed, and its reduction against ``reference``.

    Parameters
    ----------
    ds : Dataset with ``variable`` on (``layout_dim``, ``speed_dim``, other dims)
    variable : the peak variable (``midspan_acc_max`` [m/s^2], ...)
    reference : the layout without TMDs (an option of ``layout_dim``)

    Returns
    -------
    Dataset with ``envelope`` (layout, speed) [variable's units] and ``reduction``
    (layout, speed) [%] = 100 (1 - envelope / envelope of ``reference``).
    """
    for dim in (layout_dim, speed_dim):
        if dim not in ds[variable].dims:
            raise ValueError(f"{variable} has no {dim!r} dim (dims: {list(ds[variable].dims)})")
    layouts = [str(v) for v in ds[layout_dim].values]
    if reference not in layouts:
        raise ValueError(f"reference={reference!r} is not a {layout_dim} option ({layouts})")
    data = ds[variable]
    others = [d for d in data.dims if d not in (layout_dim, speed_dim, *NON_SWEEP_DIMS)]
    env = data.max(others, skipna=False) if others else data
    env = env.transpose(layout_dim, speed_dim).compute()
    env.attrs = dict(data.attrs)
    ref = env.sel({layout_dim: reference})
    reduction = 100.0 * (1.0 - env / ref)
    reduction.attrs = {"units": "%", "long_name": f"reduction of the {variable} envelope "
                       f"against {layout_dim}={reference}"}
    return xr.Dataset({"envelope": env, "reduction": reduction})


def has_layouts(ds: xr.Dataset, variable: str, speed_dim: str = "speed",
                layout_dim: str = "tmd", reference: str = "none") -> bool:
    """True where :func:`plot_tmd_envelope` applies: ``variable`` has ``speed_dim`` and a
    ``layout_dim`` holding ``reference`` and at least one other layout.

    Parameters
    ----------
    ds : the Dataset (a sweep store, or a selection of it)
    variable : the peak variable
    speed_dim, layout_dim : the speed and layout dims
    reference : the layout without TMDs
    """
    if variable not in ds or layout_dim not in ds[variable].dims:
        return False
    layouts = [str(v) for v in ds[layout_dim].values]
    return speed_dim in ds[variable].dims and reference in layouts and len(layouts) > 1


def plot_tmd_envelope(ds: xr.Dataset, variable: str = "midspan_acc_max",
                      speed_dim: str = "speed", layout_dim: str = "tmd", reference: str = "none",
                      limit: float | None = BALLASTED_LIMIT) -> Figure:
    """Two panels against speed: the envelope of each layout with the ``limit`` line
    (None: no line), and the percent reduction of each TMD layout against ``reference``.

    Parameters
    ----------
    ds : Dataset with ``variable`` on (``layout_dim``, ``speed_dim``, other dims)
    variable : the peak variable
    speed_dim, layout_dim : the speed and layout dims
    reference : the layout without TMDs
    limit : the limit line [variable's units] (3.5 m/s^2: EN 1990 A2, ballasted track);
        None draws none
    """
    table = tmd_envelope(ds, variable, speed_dim, layout_dim, reference)
    env, red = table["envelope"], table["reduction"]
    speeds = np.asarray(env[speed_dim].values, dtype=float)
    units = env.attrs.get("units", "")
    fig = Figure(figsize=(7.5, 6.0), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    for name in env[layout_dim].values:
        style = {"ls": "--", "color": "k"} if str(name) == reference else {}
        top.plot(speeds, env.sel({layout_dim: name}), label=str(name), **style)
        if str(name) != reference:
            bottom.plot(speeds, red.sel({layout_dim: name}), label=str(name))
    if limit is not None:
        top.axhline(limit, color="tab:red", lw=1.0, ls=":")
        top.annotate(f"limit {limit:g} {units}", (speeds[0], limit), color="tab:red",
                     xytext=(2, 2), textcoords="offset points", fontsize=8)
    top.set_ylabel(f"{env.attrs.get('long_name', variable)} [{units}]", fontsize=8)
    top.set_title(f"envelope of {variable} over the other dims")
    top.legend(fontsize=8)
    bottom.axhline(0.0, color="0.6", lw=0.8)
    bottom.set_ylabel(f"reduction against {reference} [%]")
    bottom.set_xlabel(_speed_label(ds, speed_dim))
    bottom.legend(fontsize=8)
    return fig


def _speed_label(ds: xr.Dataset, dim: str) -> str:
    units = ds[dim].attrs.get("units", "m/s")
    return f"{ds[dim].attrs.get('long_name', dim)} [{units}]"


def plot_convergence(values: Sequence[float], start_value: float | None = None,
                     label: str = "worst peak") -> Figure:
    """The objective of every evaluation of an optimisation and its best so far."""
    values = np.asarray(values, dtype=float)
    n = np.arange(1, values.size + 1)
    fig = Figure(figsize=(6.5, 3.8), layout="constrained")
    ax = fig.subplots()
    ax.plot(n, values, ".", color="0.55", label="evaluation")
    ax.plot(n, np.minimum.accumulate(np.where(np.isfinite(values), values, np.inf)), "-",
            color="tab:blue", label="best so far")
    if start_value is not None:
        ax.axhline(start_value, color="k", ls="--", lw=0.8, label="start (tuning rule)")
    ax.set_xlabel("evaluation (one batched engine call each)")
    ax.set_ylabel(label)
    ax.legend(fontsize=8)
    return fig
