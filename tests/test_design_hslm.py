"""TMD design on a railway resonance: vbi.design with HSLM-A trains (issue 11, HSLM parts).

The case (docs/tmd.md): the 20 m railway deck of docs/railway.md (f_1 = 4.97 Hz, zeta 1 %,
3 modes) under HSLM-A1 (D = 18 m) at speeds around its first resonance v = f_1 D = 89.4 m/s,
a mid-span TMD of 1 % of mode 1's modal mass. Validates, on a small grid (8 speeds):
- the case is a resonance the TMD works against: without a TMD the worst mid-span
  acceleration is more than twice that with the Den Hartog device;
- the optimiser's optimum is better than the Den Hartog device (the start) by at least
  1 % (measured 3.8 %), and that is not bookkeeping: the optimum layout and the Den Hartog
  layout, rebuilt from their configs and run through vbi.engine.run_batch afresh, give
  the reported worst peaks (rel 1e-12).
"""

from pathlib import Path

import numpy as np
import yaml

from vbi.config import scenario_from_config
from vbi.design import EngineEnvelope, OneDevice, optimise
from vbi.engine import run_batch

CONF = Path(__file__).resolve().parents[1] / "vbi" / "conf" / "vehicle"
RAIL = {"length": 20.0, "youngs_modulus": 2.4e10, "second_moment": 1.0,
        "mass_per_length": 15000.0, "damping": None, "damping_ratio": 0.01, "n_modes": 3}
DEN_HARTOG = {"span_fraction": 0.5, "mass_ratio": 0.01, "tune": {"mode": 1, "rule": "den_hartog"}}
SPEEDS = np.linspace(86.0, 93.0, 8)


def worst_fresh(vehicle: dict, devices: list) -> float:
    scenarios = [scenario_from_config({"bridge": RAIL, "vehicle": {**vehicle, "speed": v},
                                       "tmd": {"devices": devices}}) for v in SPEEDS]
    return float(run_batch(scenarios).peaks["midspan_acc_max"].max())


def test_optimum_beats_den_hartog_on_hslm_resonance():
    vehicle = yaml.safe_load((CONF / "hslm_a1.yaml").read_text())
    envelope = EngineEnvelope({"bridge": RAIL, "tmd": {"devices": [DEN_HARTOG]}}, SPEEDS,
                              [{"vehicle": vehicle}])
    design = OneDevice(tuple(envelope.base_devices), envelope.bridge)
    result = optimise(envelope, design, max_evaluations=30)
    no_tmd = float(envelope([]).max())
    assert no_tmd > 2.0 * result.start_value
    assert result.value < 0.99 * result.start_value
    assert np.isclose(worst_fresh(vehicle, [DEN_HARTOG]), result.start_value, rtol=1e-12,
                      atol=0.0)
    assert np.isclose(worst_fresh(vehicle, result.layout), result.value, rtol=1e-12, atol=0.0)
