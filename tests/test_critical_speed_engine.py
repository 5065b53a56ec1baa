"""Critical-speed detection on an engine sweep: a moving force over speed on the paper's
bridge (undamped, 9 modes, of which the odd ones act at mid-span) puts the detected
peak of the mid-span DAF at alpha = 0.617 within the speed grid's resolution, with the
value of REFERENCES.md (1.7317) within 0.5 %."""

import numpy as np
import pytest
import xarray as xr

from vbi.analysis import detect_peaks
from vbi.config import scenario_from_config
from vbi.engine import run_batch
from vbi.model import Bridge
from vbi.results import attrs


def test_daf_peak_at_alpha_0617():
    f1 = Bridge().frequencies[0]
    alpha = np.round(np.arange(0.40, 0.8001, 0.01), 10)
    speeds = alpha * 2 * f1 * 100.0
    scenarios = [scenario_from_config({"bridge": {"damping": 0.0, "n_modes": 9},
                                       "vehicle": {"model": "moving_force", "speed": float(v)}})
                 for v in speeds]
    daf = run_batch(scenarios).peaks["daf"]
    ds = xr.Dataset({"daf": ("speed", daf, attrs("daf"))},
                    coords={"speed": ("speed", speeds, {"units": "m/s", "long_name": "speed"})})
    peaks = detect_peaks(ds, "daf")
    top = peaks.loc[peaks["value"].idxmax()]
    step = speeds[1] - speeds[0]
    assert abs(top["speed"] - 0.617 * 2 * f1 * 100.0) <= step
    assert top["value"] == pytest.approx(1.7317, rel=5e-3)
