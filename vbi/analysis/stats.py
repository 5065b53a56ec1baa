"""Statistics over one dimension of a store (Monte Carlo seeds by default).

:func:`statistics` reduces every variable that has the dimension to its mean, standard
deviation, quantiles and a characteristic value mean + k std; :func:`band_curve` gives
one variable's mean and central band against speed. Unfinished scenarios
(``status`` != done) are NaN and do not count; ``count`` says how many did.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import xarray as xr

from vbi.analysis._validate import as_dataarray, require_dim

#: The dimension of Monte Carlo samples (``sweep.axes.road.seed``).
MONTE_CARLO_DIM = "seed"
#: k of the characteristic value mean + k std: 1.645 is the 95 % fractile of a normal
#: distribution (EN 1990, Annex D, known standard deviation).
DEFAULT_K = 1.645


def statistics(ds: xr.Dataset, dim: str = MONTE_CARLO_DIM, quantiles: Sequence[float] = (0.05, 0.5, 0.95),
               k: float = DEFAULT_K, variables: Sequence[str] | None = None) -> xr.Dataset:
    """Mean, standard deviation, quantiles and mean + k std over ``dim``.

    Parameters
    ----------
    ds : a sweep store (or any Dataset with ``dim``)
    dim : the dimension reduced (the Monte Carlo seeds)
    quantiles : probabilities in [0, 1] of the ``quantile`` dimension
    k : multiplier of the characteristic value
    variables : the variables to reduce; default every numeric data variable with ``dim``
        (except ``status``)

    Returns
    -------
    xarray.Dataset
        ``<var>_mean``, ``<var>_std`` (sample, ddof = 1), ``<var>_quantile``
        (dims ``quantile``, ...), ``<var>_characteristic`` and ``count`` (finished samples);
        each keeps ``units`` and says its statistic in ``long_name``; root attrs are kept
        and gain ``statistics_dim`` and ``characteristic_k``.
    """
    require_dim(ds, dim)
    probs = [float(q) for q in quantiles]
    if any(not 0.0 <= q <= 1.0 for q in probs):
        raise ValueError(f"quantiles must lie in [0, 1], got {probs}")
    if variables is None:
        variables = [str(v) for v, da in ds.data_vars.items()
                     if dim in da.dims and v != "status" and np.issubdtype(da.dtype, np.number)]
    out = xr.Dataset(attrs={**ds.attrs, "statistics_dim": dim, "characteristic_k": float(k)})
    count = None
    for var in variables:
        da = as_dataarray(ds, var).astype(np.float64)
        require_dim(da, dim)
        units = da.attrs.get("units", "")
        name = da.attrs.get("long_name", var)
        mean = da.mean(dim, skipna=True)
        std = da.std(dim, ddof=1, skipna=True)
        parts = {
            "mean": (mean, f"mean of {name} over {dim}"),
            "std": (std, f"standard deviation of {name} over {dim}"),
            "quantile": (da.quantile(probs, dim=dim, skipna=True),
                         f"quantiles of {name} over {dim}"),
            "characteristic": (mean + k * std, f"mean + {k:g} std of {name} over {dim}"),
        }
        for suffix, (value, long_name) in parts.items():
            value.attrs = {"units": units, "long_name": long_name}
            out[f"{var}_{suffix}"] = value
        if count is None:
            count = da.notnull().sum(dim)
    if count is not None:
        count.attrs = {"units": "1", "long_name": f"finished samples over {dim}"}
        out["count"] = count
    return out


def band_curve(ds: xr.Dataset | xr.DataArray, var: str | None = None, *, dim: str = MONTE_CARLO_DIM, speed_dim: str = "speed",
               level: float = 0.95) -> xr.Dataset:
    """Mean and central ``level`` band of one variable against speed.

    Parameters
    ----------
    ds : a sweep store or one of its variables
    var : the variable (None when ``ds`` is a DataArray)
    dim : the Monte Carlo dimension the statistics run over
    speed_dim : the speed dimension [m/s]
    level : the central band's probability (0.95: the 2.5 % and 97.5 % quantiles)

    Returns
    -------
    xarray.Dataset
        ``mean``, ``lower`` and ``upper`` (quantiles (1 -/+ level) / 2) over ``dim``, sorted
        by speed with speed last; attrs ``units``, ``long_name``, ``level``.
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level}")
    da = as_dataarray(ds, var)
    require_dim(da, dim)
    require_dim(da, speed_dim)
    da = da.astype(np.float64).sortby(speed_dim)
    low, high = (1.0 - level) / 2.0, (1.0 + level) / 2.0
    q = da.quantile([low, high], dim=dim, skipna=True)
    out = xr.Dataset({
        "mean": da.mean(dim, skipna=True),
        "lower": q.sel(quantile=low, drop=True),
        "upper": q.sel(quantile=high, drop=True),
    }).transpose(..., speed_dim)
    units, name = da.attrs.get("units", ""), da.attrs.get("long_name", var)
    for v, what in (("mean", "mean"), ("lower", f"{low:g} quantile"),
                    ("upper", f"{high:g} quantile")):
        out[v].attrs = {"units": units, "long_name": f"{what} of {name} over {dim}"}
    out.attrs = {"units": units, "long_name": name, "level": float(level), "variable": var}
    return out


def plot_band(curve: xr.Dataset, ax: Any = None, speed_dim: str = "speed") -> Any:
    """Draw a :func:`band_curve`: the mean against speed and its band, one line per
    combination of the other dims. Returns the matplotlib Figure (matplotlib imported here,
    so importing this module does not need it).

    Parameters
    ----------
    curve : a :func:`band_curve`
    ax : matplotlib Axes to draw into (None: a new figure)
    speed_dim : the speed dimension [m/s]
    """
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(7.0, 4.2), layout="constrained")
    else:
        fig = ax.figure
    others = [d for d in curve["mean"].dims if d != speed_dim]
    stacked = curve.stack(_combo=others) if others else curve.expand_dims(_combo=[0])
    speeds = curve[speed_dim].values
    for i in range(stacked.sizes["_combo"]):
        one = stacked.isel(_combo=i)
        label = ", ".join(f"{d}={one[d].item()}" for d in others) or None
        (line,) = ax.plot(speeds, one["mean"].values, label=label)
        ax.fill_between(speeds, one["lower"].values, one["upper"].values,
                        color=line.get_color(), alpha=0.25, linewidth=0)
    units = curve.attrs.get("units", "")
    ax.set_xlabel(f"{speed_dim} [m/s]" if speed_dim == "speed" else speed_dim)
    ax.set_ylabel(f"{curve.attrs.get('long_name', '')} [{units}]")
    ax.set_title(f"mean and central {curve.attrs.get('level', 0.95):.0%} band over "
                 f"{curve['mean'].attrs.get('long_name', '').rsplit(' over ', 1)[-1]}")
    if others:
        ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    return fig
