"""vbi.simulate follows the dataset contract of DESIGN.md: peak variables with units and
long names, opt-in histories on `time`, frequency(mode) and both critical speeds, and
peaks consistent with the histories and with the batched engine."""

import numpy as np
import pytest
from omegaconf import OmegaConf

import vbi
from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.engine import run_batch
from vbi.results import PEAKS

PAPER = {"tmd": {"name": "paper", "devices": PAPER_TMD_DEVICES}}


def test_contract_variables_and_units():
    ds = vbi.simulate(PAPER)
    for name in [*PEAKS, "tmd_stroke_max", "frequency", "critical_speed_paper",
                 "critical_speed_resonance"]:
        assert name in ds, name
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"], name
    assert ds["tmd_stroke_max"].dims == ("tmd_index",) and ds.sizes["tmd_index"] == 3
    np.testing.assert_allclose(ds["frequency"].values, [0.2108, 0.8432], atol=5e-5)
    assert "time" not in ds.dims  # histories are opt-in
    assert "bridge:" in ds.attrs["config"]


def test_histories_opt_in_and_consistent_with_peaks():
    ds = vbi.simulate({**PAPER, "output": {"histories": True}})
    for name in ("midspan_disp", "midspan_acc", "body_disp", "body_acc", "contact_disp",
                 "actuator_force"):
        assert ds[name].dims == ("time",)
    assert ds["tmd_disp"].dims == ("tmd_index", "time")
    # refined peaks are never below the sampled ones, and only slightly above
    sampled = float(np.abs(ds["midspan_disp"]).max())
    assert sampled <= float(ds["midspan_disp_max"]) <= sampled * 1.01
    # time runs from entry to one fundamental period after the exit
    t_end = 100.0 / 90.0 + 1.0 / float(ds["frequency"][0])
    assert float(ds["time"][-1]) == pytest.approx(t_end, rel=1e-9)
    # the contact point is on the rigid road (0) once the vehicle has left
    after = ds["contact_disp"].where(ds["time"] > 100.0 / 90.0 + 1e-9, drop=True)
    assert np.all(after.values == 0.0)
    # deflection under the vehicle's weight is downward (z up)
    assert float(ds["midspan_disp"].min()) < -0.5 * float(ds["midspan_disp_max"])


def test_dictconfig_accepted_and_defaults_are_the_paper_case():
    ds_dict = vbi.simulate({})
    ds_omega = vbi.simulate(OmegaConf.create({"vehicle": {"speed": 90.0}}))
    assert float(ds_dict["midspan_disp_max"]) == float(ds_omega["midspan_disp_max"])
    s = scenario_from_config({})
    assert (s.bridge.length, s.vehicle.speed, s.bridge.n_modes) == (100.0, 90.0, 2)


def test_simulate_equals_engine():
    ds = vbi.simulate({"vehicle": {"speed": 55.0}})
    r = run_batch([scenario_from_config({"vehicle": {"speed": 55.0}})])
    for name in PEAKS:
        assert float(ds[name]) == r.peaks[name][0]


def test_daf_definition():
    ds = vbi.simulate({"vehicle": {"speed": 30.0}})
    static = 2172.0 * 9.81 * 100.0**3 / (48 * 207e9 * 0.174)
    assert float(ds["daf"]) == pytest.approx(float(ds["midspan_disp_max"]) / static, rel=1e-12)


def test_moving_force_has_no_body_outputs():
    ds = vbi.simulate({"vehicle": {"model": "moving_force"}})
    assert np.isnan(float(ds["body_disp_max"]))
    assert float(ds["midspan_disp_max"]) > 0
