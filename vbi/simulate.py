"""``vbi.simulate``: one scenario in, one xarray Dataset out."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from vbi import limits
from vbi.compile_notice import notify
from vbi.config import resolve, scenario_from_resolved
from vbi.engine import run_batch
from vbi.engine.moving_force import band_label
from vbi.results import attrs, scenario_dataset

if TYPE_CHECKING:  # xarray loads with the first Dataset built: sweep workers never need it
    import xarray as xr


def simulate(config: Mapping | None = None) -> xr.Dataset:
    """Simulate one crossing described by a nested config mapping.

    Parameters
    ----------
    config : dict or DictConfig with any of the sections ``bridge``, ``vehicle``,
        ``tmd``, ``controller``, ``solver``, ``output`` (see DESIGN.md); missing keys
        take the paper's case, unknown keys raise :class:`vbi.errors.ConfigError`, and so
        does a scenario above ``solver.max_steps`` or ``solver.max_memory`` (vbi.limits).

    Returns
    -------
    xarray.Dataset with the peaks (``midspan_disp_max`` [m], ...), ``daf``,
    ``deck_disp_max(point)`` / ``deck_acc_max(point)`` at ``output.points`` and their
    ``*_envelope`` over the points, per-body bounce/pitch peaks on ``body`` for vehicles
    with several bodies or pitch, ``tmd_stroke_max(tmd_index)``, ``frequency(mode)``
    [Hz], both critical speeds [m/s], and the histories on ``time`` [s] when
    ``output.histories`` is true (on a rough road also ``road_disp`` [m], the profile
    under the first axle).
    """
    resolved = resolve(config)
    scenario = scenario_from_resolved(resolved)
    limits.check([scenario], resolved["solver"], resolved["output"]["histories"])
    notify("vbi.simulate")
    band = resolved["output"]["acceleration_band"]
    result = run_batch([scenario], histories=resolved["output"]["histories"],
                       points=resolved["output"]["points"], acceleration_band=band,
                       vehicle_window=resolved["output"]["vehicle_window"])
    ds = scenario_dataset(scenario, result, 0, resolved)
    ds.attrs["acceleration_band"] = band_label(band)  # the modes deck_acc_max sums
    ds.attrs["vehicle_window"] = resolved["output"]["vehicle_window"]  # of the vehicle's peaks
    if scenario.road.kind != "smooth" and "time" in ds.dims:
        # the road under the first axle (issue 10), on the histories' time axis
        x_first = scenario.vehicle.speed * ds["time"].values - scenario.vehicle.offsets[0]
        ds["road_disp"] = ("time", scenario.road.evaluate(x_first)[0],
                           {"units": "m", "long_name": "road profile under the first axle"})
    history_dt = resolved["output"]["history_dt"]
    if history_dt is not None and "time" in ds.dims:
        # resample onto a uniform axis (the peaks stay those of the integrator)
        end = float(ds["time"][-1])
        uniform = np.arange(0.0, end + 0.5 * history_dt, history_dt)
        ds = ds.interp(time=uniform[uniform <= end + 1e-12])
        ds["time"].attrs.update(attrs("time"))
    return ds
