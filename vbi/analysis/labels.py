"""Short axis labels with units for figures: ``DAF [-]``, ``a_deck,max [m/s^2]``.

The store's ``long_name`` attrs are sentences (``dynamic amplification
midspan_disp_max / (m g L^3 / 48 EI)``); on an axis they crowd the plot and get cut
off, so figures use a short symbol plus units, and give the sentence once, in the
caption or title.
"""

from __future__ import annotations

import xarray as xr

from vbi.defaults import default_options

#: The reference option of each group dim in comparisons (reduction maps, baseline cells):
#: the one the primary config picks, no actuator and no TMD.
BASELINES: dict[str, str] = {dim: default_options()[dim] for dim in ("controller", "tmd")}

#: Short symbol and plain-language title of each contract variable.
SHORT: dict[str, tuple[str, str]] = {
    "daf": ("DAF", "dynamic amplification of the mid-span deflection"),
    "midspan_disp_max": ("w_mid,max", "peak mid-span deflection"),
    "midspan_acc_max": ("a_deck,max", "peak mid-span deck acceleration"),
    "body_disp_max": ("z_body,max", "peak vehicle body displacement"),
    "body_acc_max": ("a_body,max", "peak vehicle body acceleration"),
    "body_acc_rms": ("a_body,rms", "rms vehicle body acceleration"),
    "suspension_stroke_max": ("stroke_max", "peak suspension stroke"),
    "actuator_force_max": ("F_act,max", "peak actuator force"),
    "tmd_stroke_max": ("s_TMD,max", "peak TMD stroke"),
}

#: Short names of well-known sweep dimensions (used in panel titles and legends).
DIM_SHORT: dict[str, tuple[str, str]] = {
    "speed": ("v", "m/s"),
    "n_modes": ("n_modes", ""),
    "tmd": ("TMD", ""),
    "controller": ("controller", ""),
    "span_fraction": ("x_TMD / L", "-"),
    "mass": ("mass", "kg"),
    "length": ("L", "m"),
}


def units_text(units: object) -> str:
    """Units for a bracket: dimensionless ``1`` (or none) becomes ``-``.

    Parameters
    ----------
    units : the ``units`` attribute (any value, None for none)
    """
    text = "" if units is None else str(units)
    return "-" if text in ("", "1") else text


def short_label(da: xr.DataArray, name: str | None = None) -> str:
    """``symbol [units]`` for a response variable, e.g. ``DAF [-]``.

    Parameters
    ----------
    da : the variable
    name : its name if ``da`` has none

    Unknown variables fall back to their name; the units come from the attrs.
    """
    key = str(name if name is not None else da.name)
    symbol = SHORT.get(key, (key, ""))[0]
    return f"{symbol} [{units_text(da.attrs.get('units'))}]"


def title_of(da: xr.DataArray, name: str | None = None) -> str:
    """Plain-language title of a variable (the ``long_name`` for unknown ones).

    Parameters
    ----------
    da : the variable
    name : its name if ``da`` has none
    """
    key = str(name if name is not None else da.name)
    if key in SHORT:
        return SHORT[key][1]
    return str(da.attrs.get("long_name", key))


def dim_label(da: xr.DataArray | xr.Dataset, dim: str) -> str:
    """Axis label of a sweep dimension with units, e.g. ``v [m/s]``, ``n_modes``.

    Parameters
    ----------
    da : an array or dataset holding the dimension's coordinate
    dim : the dimension
    """
    symbol, units = DIM_SHORT.get(dim, (dim, ""))
    if dim in da.coords and da[dim].attrs.get("units") not in (None, ""):
        units = units_text(da[dim].attrs["units"])
    return f"{symbol} [{units}]" if units else symbol


def value_text(dim: str, value: object) -> str:
    """``n_modes=8``, ``TMD=paper``, ``x_TMD / L=0.5`` for legends and panel titles.

    Parameters
    ----------
    dim : the dimension
    value : its label
    """
    symbol = DIM_SHORT.get(dim, (dim, ""))[0]
    if isinstance(value, float):
        value = f"{value:.4g}"
    return f"{symbol}={value}"
