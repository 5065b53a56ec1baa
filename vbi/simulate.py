"""``vbi.simulate``: one scenario in, one xarray Dataset out."""

from __future__ import annotations

from collections.abc import Mapping

import xarray as xr

from vbi.config import resolve, scenario_from_resolved
from vbi.engine import run_batch
from vbi.results import scenario_dataset


def simulate(config: Mapping | None = None) -> xr.Dataset:
    """Simulate one crossing described by a nested config mapping.

    Parameters
    ----------
    config : dict or DictConfig with any of the sections ``bridge``, ``vehicle``,
        ``tmd``, ``controller``, ``solver``, ``output`` (see DESIGN.md); missing keys
        take the paper's case, unknown keys raise :class:`vbi.errors.ConfigError`.

    Returns
    -------
    xarray.Dataset with the peaks (``midspan_disp_max`` [m], ...), ``daf``,
    ``tmd_stroke_max(tmd_index)``, ``frequency(mode)`` [Hz], both critical speeds
    [m/s], and the histories on ``time`` [s] when ``output.histories`` is true.
    """
    resolved = resolve(config)
    scenario = scenario_from_resolved(resolved)
    result = run_batch([scenario], histories=resolved["output"]["histories"])
    return scenario_dataset(scenario, result, 0, resolved)
