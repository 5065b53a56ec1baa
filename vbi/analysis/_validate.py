"""Validation, selection and labelling helpers shared by the analysis functions.

Every check raises a one-line ``ValueError`` that names the offending variable,
dimension or option and lists what the dataset actually holds.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Mapping
from typing import Any

import numpy as np
import xarray as xr

from vbi.results import STATUS_DONE

#: Dimensions that are part of a variable's shape, not sweep axes.
NON_SWEEP_DIMS = ("mode", "tmd_index", "time")

#: Fallback axis labels for well-known sweep dimensions (long_name, units).
DEFAULT_COORD_LABELS: dict[str, tuple[str, str]] = {
    "speed": ("vehicle speed", "m/s"),
    "n_modes": ("number of bridge modes", ""),
    "tmd": ("TMD layout", ""),
    "controller": ("controller", ""),
    "mass": ("mass", "kg"),
    "span_fraction": ("span fraction", "1"),
    "length": ("span length", "m"),
    "mode": ("mode", ""),
    "tmd_index": ("TMD index", ""),
}


def _names(items: Iterable[Hashable]) -> str:
    names = [str(item) for item in items]
    return ", ".join(names) if names else "(none)"


def as_dataarray(obj: xr.Dataset | xr.DataArray, var: str | None) -> xr.DataArray:
    """Return ``obj[var]`` (masked to finished scenarios) or ``obj`` if it is a DataArray."""
    if isinstance(obj, xr.DataArray):
        return obj
    if not isinstance(obj, xr.Dataset):
        raise ValueError(f"expected an xarray Dataset or DataArray, got {type(obj).__name__}")
    if var is None:
        raise ValueError("a variable name is required")
    return mask_unfinished(obj, require_var(obj, var))


def require_var(ds: xr.Dataset, var: str) -> xr.DataArray:
    """Return ``ds[var]`` or raise a ValueError listing the data variables."""
    if var not in ds.data_vars:
        raise ValueError(
            f"unknown variable {var!r}; the dataset has: {_names(sorted(map(str, ds.data_vars)))}"
        )
    return ds[var]


def require_dim(da: xr.DataArray | xr.Dataset, dim: str, what: str | None = None) -> None:
    """Raise a ValueError if ``dim`` is not a dimension of ``da``."""
    if dim not in da.dims:
        owner = what or (f"variable {da.name!r}" if isinstance(da, xr.DataArray) else "dataset")
        raise ValueError(
            f"unknown dimension {dim!r} for {owner}; its dimensions are: {_names(da.dims)}"
        )


def coord_values(da: xr.DataArray, dim: str) -> np.ndarray:
    """Coordinate labels along ``dim`` (integer positions if there is no coordinate)."""
    if dim in da.coords:
        return np.asarray(da[dim].values)
    return np.arange(da.sizes[dim])


def is_numeric(values: np.ndarray) -> bool:
    """True for int/float (not bool) arrays."""
    return values.dtype.kind in "iuf"


def to_python(value: Any) -> Any:
    """Convert a numpy scalar label to a plain Python value (str, int, float)."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bytes):
        return value.decode()
    return value


def match_label(da: xr.DataArray, dim: str, value: Any) -> Any:
    """Return the coordinate label of ``dim`` that equals ``value``.

    Strings match exactly; numbers match within a relative tolerance of 1e-9 (so a
    float that went through text or Zarr still matches). A numeric coordinate also
    accepts a numeric string (``"90"``), as typed on a command line.

    Raises
    ------
    ValueError
        Naming the value and the dimension and listing the available labels.
    """
    require_dim(da, dim)
    labels = coord_values(da, dim)
    if is_numeric(labels):
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = None
        if number is not None and labels.size:
            diff = np.abs(labels.astype(float) - number)
            i = int(np.argmin(diff))
            if diff[i] <= 1e-9 * max(abs(number), 1.0):
                return to_python(labels[i])
    else:
        for label in labels:
            if str(to_python(label)) == str(value):
                return to_python(label)
    shown = [to_python(v) for v in labels[:20]]
    more = f" ... ({labels.size} in all)" if labels.size > 20 else ""
    raise ValueError(f"unknown {dim} {value!r}; available {dim} values: {_names(shown)}{more}")


def select(da: xr.DataArray, sel: Mapping[str, Any] | None) -> xr.DataArray:
    """Select labels (a scalar drops the dimension, a list keeps it) after validating them."""
    if not sel:
        return da
    indexers: dict[str, Any] = {}
    for dim, value in sel.items():
        require_dim(da, dim)
        if isinstance(value, list | tuple | np.ndarray):
            indexers[dim] = [match_label(da, dim, v) for v in value]
        else:
            indexers[dim] = match_label(da, dim, value)
    return da.sel(indexers)


def mask_unfinished(ds: xr.Dataset, da: xr.DataArray) -> xr.DataArray:
    """Set ``da`` to NaN wherever ``ds.status`` is not *done* (pending or failed).

    Only applied when ``status`` exists and its dimensions are a subset of ``da``'s,
    so analytic variables such as ``frequency(mode)`` are left alone.
    """
    if "status" not in ds.variables or da.name == "status":
        return da
    status = ds["status"]
    if not set(status.dims) <= set(da.dims):
        return da
    if not np.issubdtype(da.dtype, np.floating):
        da = da.astype(float)
    masked = da.where(status == STATUS_DONE)
    masked.attrs = dict(da.attrs)
    return masked


def sweep_dims(ds: xr.Dataset) -> list[str]:
    """Sweep dimensions of a store: those of ``status`` if present, else all non-shape dims."""
    if "status" in ds.variables:
        return [str(d) for d in ds["status"].dims]
    return [str(d) for d in ds.dims if d not in NON_SWEEP_DIMS]


def label_of(obj: xr.DataArray, name: str | None = None) -> str:
    """Axis label ``"long_name [units]"`` from attrs, with fallbacks for known dims."""
    key = str(name if name is not None else obj.name)
    default_name, default_units = DEFAULT_COORD_LABELS.get(key, (key, ""))
    long_name = obj.attrs.get("long_name", default_name)
    units = obj.attrs.get("units", default_units)
    return f"{long_name} [{units}]" if units not in ("", None) else str(long_name)


def coord_label(da: xr.DataArray, dim: str) -> str:
    """Axis label for a dimension of ``da`` (coordinate attrs or the defaults)."""
    if dim in da.coords:
        return label_of(da[dim], dim)
    default_name, default_units = DEFAULT_COORD_LABELS.get(dim, (dim, ""))
    return f"{default_name} [{default_units}]" if default_units else default_name
