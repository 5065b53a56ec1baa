"""Response-versus-speed curves and their peaks (the critical speeds).

A *curve* is one variable (``daf``, ``midspan_acc_max``, ...) as a function of the
vehicle speed, for one combination of all the other dimensions of the store.
Failed and pending scenarios (``status`` != done) are NaN and never count as peaks.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from vbi.analysis._validate import (
    as_dataarray,
    coord_values,
    is_numeric,
    require_dim,
    to_python,
)


def critical_speed_curves(
    ds: xr.Dataset | xr.DataArray, var: str = "daf", speed_dim: str = "speed"
) -> xr.DataArray:
    """Response versus speed for every combination of the other dimensions.

    Parameters
    ----------
    ds : xarray.Dataset or xarray.DataArray
        A sweep store (or one of its variables).
    var : str
        Variable to take from ``ds`` (ignored if ``ds`` is a DataArray).
    speed_dim : str
        Name of the speed dimension [m/s].

    Returns
    -------
    xarray.DataArray
        ``ds[var]`` with unfinished scenarios set to NaN, sorted by increasing speed,
        speed as the last dimension; attrs (``units``, ``long_name``) kept.

    Raises
    ------
    ValueError
        Unknown variable or dimension, or a speed coordinate that is not numeric,
        not finite or has duplicates.
    """
    da = as_dataarray(ds, var)
    require_dim(da, speed_dim)
    speeds = coord_values(da, speed_dim)
    if not is_numeric(speeds) or not np.all(np.isfinite(speeds)):
        raise ValueError(f"dimension {speed_dim!r} must have finite numeric coordinates")
    if np.unique(speeds).size != speeds.size:
        raise ValueError(f"dimension {speed_dim!r} has duplicate coordinate values")
    attrs = dict(da.attrs)
    out = da.sortby(speed_dim).transpose(..., speed_dim)
    out.attrs = attrs
    return out


def parabolic_vertex(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Vertex of the parabola through three points (any spacing).

    Parameters
    ----------
    x, y : array_like, shape (3,)
        Abscissae (strictly increasing) and ordinates; the middle point is the
        grid maximum.

    Returns
    -------
    (x_v, y_v) : tuple of float
        Location and value of the vertex, with ``x_v`` clamped to ``[x[0], x[2]]``.
        If the three points are collinear or the parabola opens upward, the middle
        point is returned unchanged.
    """
    x0, x1, x2 = (float(v) for v in x)
    y0, y1, y2 = (float(v) for v in y)
    d0, d2 = x0 - x1, x2 - x1
    det = d0 * d2 * (d2 - d0)
    if det == 0.0:
        return x1, y1
    b = ((y0 - y1) * d2**2 - (y2 - y1) * d0**2) / det
    c = ((y2 - y1) * d0 - (y0 - y1) * d2) / det
    if not c < 0.0:
        return x1, y1
    dx = min(max(-b / (2.0 * c), d0), d2)
    return x1 + dx, y1 + b * dx + c * dx**2


def _prominence(y: np.ndarray, i: int) -> float:
    """Height of ``y[i]`` above the higher of its two bases (scipy's definition).

    A base is the minimum between the peak and the nearest higher point on that side
    (or the end of the curve). Sides without points are ignored; NaNs are skipped.
    """
    p = y[i]
    bases = []
    left = y[:i]
    if left.size:
        higher = np.nonzero(left > p)[0]
        seg = left[higher[-1] + 1 :] if higher.size else left
        if np.isfinite(seg).any():
            bases.append(np.nanmin(seg))
    right = y[i + 1 :]
    if right.size:
        higher = np.nonzero(right > p)[0]
        seg = right[: higher[0]] if higher.size else right
        if np.isfinite(seg).any():
            bases.append(np.nanmin(seg))
    if not bases:
        return 0.0
    return float(p - max(min(b, p) for b in bases))


def _local_maxima(y: np.ndarray) -> list[int]:
    """Indices of interior local maxima with finite neighbours (plateaus: middle point)."""
    n = y.size
    if n < 3:
        return []
    with np.errstate(invalid="ignore"):
        cand = np.nonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:]))[0] + 1
    peaks = []
    for i in cand:
        j = i
        while j + 1 < n and y[j + 1] == y[i]:
            j += 1
        if j + 1 >= n or not np.isfinite(y[j + 1]) or y[j + 1] > y[i]:
            continue  # plateau that reaches the end, a NaN, or rises again
        peaks.append((i + j) // 2)
    return peaks


def curve_peaks(
    speed: np.ndarray,
    values: np.ndarray,
    *,
    min_prominence: float = 0.0,
    include_global: bool = True,
    refine: bool = True,
) -> list[dict[str, Any]]:
    """Peaks of one response-versus-speed curve.

    Parameters
    ----------
    speed : ndarray, shape (n,)
        Strictly increasing speeds [m/s].
    values : ndarray, shape (n,)
        Response; NaN marks a missing scenario (it is never a peak, and a point next
        to a NaN is not a local maximum because its shape is unknown).
    min_prominence : float
        Drop local maxima whose prominence is below this fraction of the curve's
        global maximum (0 keeps all). The global maximum is never dropped.
    include_global : bool
        Also report the global maximum when it is not an interior local maximum
        (at an end of the speed range or beside a NaN); it is then not refined.
    refine : bool
        Refine interior peaks with a 3-point parabola on the grid.

    Returns
    -------
    list of dict
        Keys ``speed``, ``value`` (refined), ``grid_speed``, ``grid_value``,
        ``prominence`` (same units as ``values``), ``is_global``, ``at_edge``;
        sorted by speed.
    """
    x = np.asarray(speed, dtype=float)
    y = np.asarray(values, dtype=float)
    finite = np.isfinite(y)
    if not finite.any():
        return []
    g = int(np.nanargmax(y))
    gmax = float(y[g])
    threshold = min_prominence * abs(gmax)
    peaks: dict[int, dict[str, Any]] = {}
    for i in _local_maxima(y):
        prom = _prominence(y, i)
        if y[i] != gmax and prom < threshold:
            continue
        xs, ys = float(x[i]), float(y[i])
        if refine and y[i - 1] != y[i] and y[i + 1] != y[i]:
            xs, ys = parabolic_vertex(x[i - 1 : i + 2], y[i - 1 : i + 2])
        peaks[i] = {
            "speed": xs,
            "value": ys,
            "grid_speed": float(x[i]),
            "grid_value": float(y[i]),
            "prominence": prom,
            "is_global": False,
            "at_edge": False,
        }
    if g not in peaks:
        # a maximum on a plateau is reported at the plateau's middle index
        same = [i for i in peaks if y[i] == gmax]
        if same:
            g = same[0]
        elif include_global:
            peaks[g] = {
                "speed": float(x[g]),
                "value": gmax,
                "grid_speed": float(x[g]),
                "grid_value": gmax,
                "prominence": _prominence(y, g),
                "is_global": False,
                "at_edge": g in (0, y.size - 1),
            }
    if g in peaks:
        peaks[g]["is_global"] = True
    return [peaks[i] for i in sorted(peaks)]


def detect_peaks(
    ds: xr.Dataset | xr.DataArray,
    var: str = "daf",
    speed_dim: str = "speed",
    *,
    min_prominence: float = 0.0,
    include_global: bool = True,
    refine: bool = True,
) -> pd.DataFrame:
    """Speeds at which the response has local maxima, for every combination of other dims.

    Parameters
    ----------
    ds : xarray.Dataset or xarray.DataArray
        A sweep store (or one of its variables, then ``var`` is ignored).
    var : str
        Response variable, e.g. ``"daf"`` [1] or ``"midspan_acc_max"`` [m/s^2].
    speed_dim : str
        Speed dimension [m/s].
    min_prominence, include_global, refine
        See :func:`curve_peaks`.

    Returns
    -------
    pandas.DataFrame
        One row per peak: one column per other dimension (its coordinate label),
        then ``<speed_dim>`` (refined speed [m/s]), ``value`` (refined peak, units of
        ``var``), ``grid_<speed_dim>``, ``grid_value`` (the grid maximum), ``prominence``,
        ``is_global`` (the curve's global maximum), ``at_edge`` (the global maximum
        sits at an end of the speed range, so the true peak may lie outside it).
        ``df.attrs`` holds the variable's ``units``, ``long_name`` and ``name``.
    """
    da = critical_speed_curves(ds, var, speed_dim)
    others = [str(d) for d in da.dims if d != speed_dim]
    speeds = coord_values(da, speed_dim).astype(float)
    values = np.asarray(da.values, dtype=float).reshape(-1, speeds.size)
    labels = [coord_values(da, d) for d in others]
    shape = tuple(da.sizes[d] for d in others)
    peak_keys = {speed_dim: "speed", "value": "value", f"grid_{speed_dim}": "grid_speed",
                 "grid_value": "grid_value", "prominence": "prominence",
                 "is_global": "is_global", "at_edge": "at_edge"}
    rows = []
    for flat, index in enumerate(np.ndindex(*shape)):
        found = curve_peaks(speeds, values[flat], min_prominence=min_prominence,
                            include_global=include_global, refine=refine)
        coords = {d: to_python(labels[k][index[k]]) for k, d in enumerate(others)}
        rows += [{**coords, **{col: peak[key] for col, key in peak_keys.items()}}
                 for peak in found]
    columns = [*others, *peak_keys]
    df = pd.DataFrame(rows, columns=columns)
    df = df.astype({"is_global": bool, "at_edge": bool})
    df.attrs = {
        "name": str(da.name),
        "units": da.attrs.get("units", ""),
        "long_name": da.attrs.get("long_name", str(da.name)),
        "speed_dim": speed_dim,
        "dims": others,
    }
    return df
