"""Tidy tables of critical speeds and a dependency-free Markdown formatter."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import xarray as xr
import yaml

from vbi.analysis._validate import to_python
from vbi.analysis.curves import detect_peaks

#: Analytic critical-speed definitions: name -> (store variable, formula).
DEFINITIONS = {
    "paper": ("critical_speed_paper", "2 f_j L"),
    "resonance": ("critical_speed_resonance", "2 f_j L / j"),
}


def _config_length(ds: xr.Dataset) -> float | None:
    text = ds.attrs.get("config")
    if not isinstance(text, str):
        return None
    try:
        cfg = yaml.safe_load(text)
        return float(cfg["bridge"]["length"])
    except (yaml.YAMLError, KeyError, TypeError, ValueError):
        return None


def analytic_critical_speeds(ds: xr.Dataset) -> xr.Dataset | None:
    """Both analytic critical speeds per mode [m/s], or None if they cannot be found.

    Parameters
    ----------
    ds : a sweep store

    Uses ``critical_speed_paper`` (2 f_j L) and ``critical_speed_resonance``
    (2 f_j L / j) when stored; otherwise derives them from ``frequency`` [Hz] and the
    span L (a ``length`` coordinate, else ``bridge.length`` in the ``config`` attr).

    Returns
    -------
    xarray.Dataset or None
        Variables ``paper`` and ``resonance``, dims ``mode`` plus any sweep dims the
        frequencies depend on (e.g. ``length``).
    """
    if all(v in ds.variables for v, _ in DEFINITIONS.values()):
        return xr.Dataset({name: ds[v].astype(float) for name, (v, _) in DEFINITIONS.items()})
    if "frequency" not in ds.variables or "mode" not in ds["frequency"].dims:
        return None
    freq = ds["frequency"].astype(float)
    if "length" in ds.coords:
        length: Any = ds["length"].astype(float)
    else:
        length = _config_length(ds)
        if length is None:
            return None
    mode = (
        ds["mode"].astype(float)
        if "mode" in ds.coords
        else xr.DataArray(np.arange(1, freq.sizes["mode"] + 1, dtype=float), dims="mode")
    )
    paper = 2.0 * freq * length
    return xr.Dataset({"paper": paper, "resonance": paper / mode})


def _nearest(speed: float, crit: np.ndarray, modes: np.ndarray) -> tuple[Any, float, float]:
    ok = np.isfinite(crit)
    if not ok.any() or not np.isfinite(speed):
        return None, np.nan, np.nan
    c, m = crit[ok], modes[ok]
    k = int(np.argmin(np.abs(speed - c)))
    return to_python(m[k]), float(c[k]), float((speed - c[k]) / c[k])


def _speeds_for(crit: xr.DataArray, coords: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Critical speeds per mode at one combination of sweep labels (NaN if ambiguous)."""
    shared = {d: v for d, v in coords.items() if d in crit.dims and d != "mode"}
    arr = crit.sel(shared) if shared else crit
    modes = (
        np.asarray(arr["mode"].values)
        if "mode" in arr.coords
        else np.arange(1, arr.sizes.get("mode", 0) + 1)
    )
    if set(arr.dims) - {"mode"}:
        return np.full(modes.shape, np.nan), modes
    values = np.asarray(arr.values, dtype=float).reshape(-1)
    if "n_modes" in coords and coords["n_modes"] is not None:
        values = np.where(modes.astype(float) <= float(coords["n_modes"]), values, np.nan)
    return values, modes


def critical_speed_table(
    ds: xr.Dataset,
    var: str = "daf",
    speed_dim: str = "speed",
    *,
    min_prominence: float = 0.0,
    include_global: bool = True,
) -> pd.DataFrame:
    """One row per detected peak of ``var`` versus speed, with the analytic critical speeds.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep store.
    var : str
        Response variable.
    speed_dim : str
        Speed dimension [m/s].
    min_prominence, include_global
        Passed to :func:`vbi.analysis.detect_peaks`.

    Returns
    -------
    pandas.DataFrame
        Columns: ``variable``; one per other dimension; ``<speed_dim>`` (refined peak
        speed [m/s]); ``value`` (refined peak, units of ``var``); ``alpha`` =
        v / (2 f_1 L) [1]; for each definition ``d`` in ``paper`` (2 f_j L) and
        ``resonance`` (2 f_j L / j): ``d_mode`` (j of the nearest analytic critical
        speed), ``d_speed`` [m/s] and ``d_offset`` = (v - v_d) / v_d [1]; then
        ``is_global``, ``at_edge``, ``prominence``, ``grid_<speed_dim>``,
        ``grid_value``. Modes above ``n_modes`` are skipped where ``n_modes`` is a
        dimension; analytic columns are NaN where the store has no frequencies.
    """
    peaks = detect_peaks(
        ds, var, speed_dim, min_prominence=min_prominence, include_global=include_global
    )
    dims = list(peaks.attrs["dims"])
    crit = analytic_critical_speeds(ds) if isinstance(ds, xr.Dataset) else None
    if crit is not None:
        crit = crit.compute()
    extra = _analytic_columns(peaks, dims, speed_dim, crit)
    out = peaks.copy()
    out.insert(0, "variable", str(var if isinstance(ds, xr.Dataset) else peaks.attrs["name"]))
    pos = out.columns.get_loc("value") + 1
    for k, (name, col) in enumerate(extra.items()):
        out.insert(
            pos + k,
            name,
            pd.array(col, dtype="Int64")
            if name.endswith("_mode")
            else np.asarray(col, dtype=float),
        )
    tail = ["is_global", "at_edge", "prominence", f"grid_{speed_dim}", "grid_value"]
    out = out[[c for c in out.columns if c not in tail] + tail]
    out.attrs = dict(peaks.attrs)
    return out


def _analytic_columns(peaks: pd.DataFrame, dims: list[str], speed_dim: str,
                      crit: xr.Dataset | None) -> dict[str, list[Any]]:
    """Per peak: alpha, and the nearest analytic critical speed of each definition."""
    cache: dict[tuple[Any, ...], tuple[np.ndarray, np.ndarray]] = {}
    extra: dict[str, list[Any]] = {"alpha": []}
    for d in DEFINITIONS:
        extra.update({f"{d}_mode": [], f"{d}_speed": [], f"{d}_offset": []})
    for _, row in peaks.iterrows():
        coords = {d: to_python(row[d]) for d in dims}
        v = float(row[speed_dim])
        if crit is None:
            extra["alpha"].append(np.nan)
            for d in DEFINITIONS:
                extra[f"{d}_mode"].append(None)
                extra[f"{d}_speed"].append(np.nan)
                extra[f"{d}_offset"].append(np.nan)
            continue
        for d in DEFINITIONS:
            key = (d, *sorted((k, val) for k, val in coords.items()
                              if k in crit[d].dims or k == "n_modes"))
            if key not in cache:
                cache[key] = _speeds_for(crit[d], coords)
            values, modes = cache[key]
            mode, speed, offset = _nearest(v, values, modes)
            extra[f"{d}_mode"].append(mode)
            extra[f"{d}_speed"].append(speed)
            extra[f"{d}_offset"].append(offset)
            if d == "paper":
                first = values[modes == 1] if np.any(modes == 1) else np.array([np.nan])
                extra["alpha"].append(v / first[0] if np.isfinite(first[0]) else np.nan)
    return extra


def _fmt(value: Any, floatfmt: str) -> str:
    if value is None or value is pd.NA:
        return ""
    if isinstance(value, float | np.floating):
        return "" if np.isnan(value) else format(float(value), floatfmt)
    if isinstance(value, bool | np.bool_):
        return "yes" if value else ""
    return str(value).replace("|", "\\|")


def markdown_table(df: pd.DataFrame, floatfmt: str = ".4g") -> str:
    """Render a DataFrame as a GitHub-flavoured Markdown table (no index).

    Parameters
    ----------
    df : pandas.DataFrame
    floatfmt : str
        ``format`` spec for floats; NaN and None render as empty cells, booleans as
        ``yes`` or empty.
    """
    header = "| " + " | ".join(str(c) for c in df.columns) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    lines = [header, rule]
    for row in df.itertuples(index=False):
        lines.append("| " + " | ".join(_fmt(v, floatfmt) for v in row) + " |")
    return "\n".join(lines) + "\n"
