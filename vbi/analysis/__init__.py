"""Analysis of sweep stores: critical-speed curves and tables, peak and reduction maps,
statistics over Monte Carlo seeds.

Pure functions on xarray Datasets that follow the dataset contract in DESIGN.md;
figures live in :mod:`vbi.analysis.plots` (imported separately, it pulls in
matplotlib). See docs/analysis.md.
"""

from vbi.analysis.curves import critical_speed_curves, curve_peaks, detect_peaks, parabolic_vertex
from vbi.analysis.maps import peak_response_map, reduction_map
from vbi.analysis.stats import band_curve, statistics
from vbi.analysis.store_reader import StoreError, open_store
from vbi.analysis.tables import analytic_critical_speeds, critical_speed_table, markdown_table

__all__ = [
    "StoreError",
    "analytic_critical_speeds",
    "band_curve",
    "critical_speed_curves",
    "critical_speed_table",
    "curve_peaks",
    "detect_peaks",
    "markdown_table",
    "open_store",
    "parabolic_vertex",
    "peak_response_map",
    "reduction_map",
    "statistics",
]
