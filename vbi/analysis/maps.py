"""Peak-response maps over two dimensions and percent-reduction maps.

Rule for the dimensions that are not kept: a dimension named in ``**sel`` is
selected (a scalar label drops it, a list keeps those labels and then reduces
over them); every other dimension is reduced with ``max`` over its labels,
skipping NaN (failed or pending scenarios) - i.e. the map shows the worst case.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import xarray as xr

from vbi.analysis._validate import as_dataarray, match_label, require_dim, select


def _peak_over(da: xr.DataArray, keep: Sequence[str], sel: dict[str, Any]) -> xr.DataArray:
    """Select ``sel``, then take the NaN-skipping max over every dim not in ``keep``."""
    for dim in keep:
        require_dim(da, dim)
        if dim in sel:
            raise ValueError(
                f"dimension {dim!r} is both a map axis and selected ({dim}={sel[dim]!r})"
            )
    if len(set(keep)) != len(keep):
        raise ValueError(f"map axes must differ, got {list(keep)}")
    attrs = dict(da.attrs)
    out = select(da, sel)
    reduced = [str(d) for d in out.dims if d not in keep]
    with np.errstate(invalid="ignore"):
        out = out.max(reduced, skipna=True) if reduced else out
    out = out.transpose(*reversed(keep)).compute()
    out.attrs = attrs
    out.attrs["reduced_with_max_over"] = reduced
    out.attrs["selection"] = ", ".join(f"{k}={v}" for k, v in sel.items())
    return out


def peak_response_map(
    ds: xr.Dataset | xr.DataArray, var: str, x: str, y: str, **sel: Any
) -> xr.DataArray:
    """Peak of ``var`` over two dimensions.

    Parameters
    ----------
    ds : xarray.Dataset or xarray.DataArray
        A sweep store (or one of its variables, then ``var`` is ignored).
    var : str
        Response variable, e.g. ``"daf"`` [1] or ``"body_acc_max"`` [m/s^2].
    x, y : str
        The two dimensions to keep (``x`` along columns, ``y`` along rows).
    **sel
        Labels to select on other dimensions, e.g. ``controller="fuzzy"``.
        Dimensions neither kept nor selected are reduced with ``max`` (worst case),
        NaN skipped.

    Returns
    -------
    xarray.DataArray
        Dims ``(y, x)``, computed (not lazy), attrs of ``var`` plus
        ``reduced_with_max_over`` and ``selection``.

    Raises
    ------
    ValueError
        Unknown variable, dimension or label; ``x == y``; an axis also in ``sel``.
    """
    da = as_dataarray(ds, var)
    return _peak_over(da, [x, y], dict(sel))


def reduction_map(
    ds: xr.Dataset | xr.DataArray,
    var: str,
    dim: str,
    on: Any,
    off: Any,
    x: str | None = None,
    y: str | None = None,
    **sel: Any,
) -> xr.DataArray:
    """Percent reduction ``100 (off - on) / off`` of ``var`` between two labels of ``dim``.

    Parameters
    ----------
    ds : xarray.Dataset or xarray.DataArray
        A sweep store (or one of its variables, then ``var`` is ignored).
    var : str
        Response variable.
    dim : str
        Dimension holding the options compared, e.g. ``"controller"`` or ``"tmd"``.
    on, off : label
        The treated and the baseline option, e.g. ``on="fuzzy", off="passive"`` or
        ``on="paper", off="none"``.
    x, y : str, optional
        If given, both responses are first reduced to a peak map over ``x`` (and
        ``y``) as in :func:`peak_response_map` (other dims max-reduced, worst case),
        and the reduction of those peaks is returned. If not given, the reduction
        is elementwise over all remaining dimensions.
    **sel
        Labels to select on other dimensions before comparing.

    Returns
    -------
    xarray.DataArray
        Reduction [%]: positive where ``on`` lowers the response, negative where it
        raises it, NaN where the baseline is 0 or missing. Dims: ``(y, x)``, ``(x,)``
        or all dims of ``var`` except ``dim``.
    """
    da = as_dataarray(ds, var)
    require_dim(da, dim)
    if dim in sel:
        raise ValueError(f"dimension {dim!r} is compared and cannot also be selected")
    if y is not None and x is None:
        raise ValueError("give x before y")
    on_label, off_label = match_label(da, dim, on), match_label(da, dim, off)
    if x is not None and dim in (x, y):
        raise ValueError(f"dimension {dim!r} is compared and cannot be a map axis")
    keep = [k for k in (x, y) if k is not None]
    responses = []
    for label in (on_label, off_label):
        part_sel = {**sel, dim: label}
        responses.append(_peak_over(da, keep, part_sel) if keep else select(da, part_sel))
    r_on, r_off = responses
    with np.errstate(invalid="ignore", divide="ignore"):
        red = 100.0 * (r_off - r_on) / r_off.where(r_off != 0)
    red = red.compute() if keep else red
    long_name = da.attrs.get("long_name", str(da.name))
    red.name = f"{da.name}_reduction"
    red.attrs = {
        "units": "%",
        "long_name": f"reduction of {long_name}, {dim}={on_label} vs {off_label}",
        "on": str(on_label),
        "off": str(off_label),
        "compared_dim": dim,
        "selection": ", ".join(f"{k}={v}" for k, v in sel.items()),
    }
    if keep:
        red.attrs["reduced_with_max_over"] = [
            d for d in r_on.attrs["reduced_with_max_over"] if d != dim
        ]
    return red
