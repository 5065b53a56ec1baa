"""run_batch sends vehicles without degrees of freedom to the exact moving-force solver.

Validates:
- dispatch: run_batch (and so vbi.simulate and the sweep) gives, for a moving force and an
  HSLM-A train, exactly what vbi.engine.batch.run_forces gives, and for a quarter car what
  the RK4 kernel gives;
- the two paths agree where both are accurate (RK4 at 240 steps per period): every peak
  variable, the TMD strokes, the deck points and the final state, for the paper bridge's
  moving force with a damped TMD (4 modes, two points) to 1e-6 relative and for HSLM-A1 on
  a 20 m railway deck (3 modes, 1 % damping) to 1e-6 (displacement) and 1e-5 (acceleration);
- histories on the same time grid (explicit dt, events on whole steps): mid-span
  displacement and acceleration, the deck under the first axle, the TMD, and the zero body
  and actuator series agree with the kernel's to 1e-5 of their peak;
- failure semantics: a nearly defective deck + TMD matrix (no eigenbasis) falls back to
  the kernel, so a force train fails only where the kernel would; the work limits of
  vbi.limits refuse a moving force too (one line naming solver.max_steps).
"""

from pathlib import Path

import numpy as np
import pytest
import yaml

import vbi
from vbi.config import scenario_from_config
from vbi.engine import run_batch
from vbi.engine.batch import run_forces, run_kernel
from vbi.errors import ConfigError

CONF = Path(__file__).resolve().parents[1] / "vbi" / "conf" / "vehicle"
RAIL = {"length": 20.0, "youngs_modulus": 2.4e10, "second_moment": 1.0,
        "mass_per_length": 15000.0, "damping": None, "damping_ratio": 0.01, "n_modes": 3}
TMD = [{"span_fraction": 0.5, "mass": 2000.0, "stiffness": 2.0e6, "damping": 5.0e3}]
PEAKS = ("midspan_disp_max", "midspan_acc_max", "daf", "deck_disp_max_envelope",
         "deck_acc_max_envelope")


def hslm_a1() -> dict:
    return yaml.safe_load((CONF / "hslm_a1.yaml").read_text())


def scenarios(vehicle: dict, bridge: dict, speeds, **solver) -> list:
    return [scenario_from_config({"bridge": bridge, "vehicle": {**vehicle, "speed": v},
                                  "tmd": {"devices": TMD}, "solver": solver})
            for v in speeds]


def test_run_batch_dispatches_on_the_vehicle():
    force = scenarios({"model": "moving_force"}, {"n_modes": 3}, [40.0, 90.0])
    train = scenarios(hslm_a1(), RAIL, [89.4])
    car = scenarios({"model": "quarter_car"}, {"n_modes": 2}, [90.0])
    for batch in (force, train):
        got, ref = run_batch(batch, points=(0.3,)), run_forces(batch, points=(0.3,))
        for name in ref.peaks:
            np.testing.assert_array_equal(got.peaks[name], ref.peaks[name], err_msg=name)
        np.testing.assert_array_equal(got.final_state, ref.final_state)
    got, ref = run_batch(car), run_kernel(car)
    np.testing.assert_array_equal(got.peaks["body_acc_max"], ref.peaks["body_acc_max"])
    ds = vbi.simulate({"vehicle": {"model": "moving_force", "speed": 40.0},
                       "bridge": {"n_modes": 3}, "tmd": {"devices": TMD}})
    assert float(ds["midspan_acc_max"]) == run_forces(force).peaks["midspan_acc_max"][0]


@pytest.mark.parametrize("case", ["moving_force", "hslm_a1"])
def test_force_path_agrees_with_the_kernel(case):
    if case == "moving_force":
        batch = scenarios({"model": "moving_force"}, {"n_modes": 4}, [30.0, 89.4],
                          steps_per_period=240.0)
        rtol = {"disp": 1e-6, "acc": 1e-6}
    else:
        batch = scenarios(hslm_a1(), RAIL, [60.0, 89.4], steps_per_period=240.0,
                          free_vibration=0.1)
        rtol = {"disp": 1e-6, "acc": 1e-5}
    points = (0.3, 0.5)
    k, f = run_kernel(batch, points=points), run_forces(batch, points=points)
    assert f.ok.all() and k.ok.all()
    for name in PEAKS:
        tol = rtol["acc"] if "acc" in name else rtol["disp"]
        np.testing.assert_allclose(f.peaks[name], k.peaks[name], rtol=tol, err_msg=name)
    np.testing.assert_allclose(f.deck_disp_max, k.deck_disp_max, rtol=rtol["disp"])
    np.testing.assert_allclose(f.deck_acc_max, k.deck_acc_max, rtol=rtol["acc"])
    np.testing.assert_allclose(f.tmd_stroke_max, k.tmd_stroke_max, rtol=rtol["disp"])
    scale = np.abs(k.final_state).max(axis=1, keepdims=True)
    assert np.abs(f.final_state - k.final_state).max() <= 1e-5 * scale.min()
    for name in ("body_disp_max", "body_acc_max", "suspension_stroke_max", "body_acc_rms"):
        assert np.isnan(f.peaks[name]).all() and np.isnan(k.peaks[name]).all(), name
    np.testing.assert_array_equal(f.peaks["actuator_force_max"], k.peaks["actuator_force_max"])
    assert f.body_peaks.shape == k.body_peaks.shape == (2, 0, 4)


def test_histories_agree_with_the_kernel():
    # one force, L / v = 2 s and 0.5 s of free vibration: whole steps of dt on both paths
    batch = scenarios({"model": "moving_force"}, {"n_modes": 3}, [50.0], dt=1e-3,
                      free_vibration=0.5)
    k, f = run_kernel(batch, histories=True), run_forces(batch, histories=True)
    np.testing.assert_allclose(f.time[0], k.time[0], atol=1e-12)
    for name in k.histories:
        ref, got = k.histories[name][0], f.histories[name][0]
        scale = max(np.abs(ref).max(), 1e-300)
        assert np.abs(got - ref).max() <= 1e-5 * scale, name
    assert np.abs(f.histories["contact_disp"][0]).max() > 0.0
    assert np.all(f.histories["contact_disp"][0][f.time[0] > 2.0] == 0.0)  # off the span
    np.testing.assert_allclose(f.tmd_disp[0], k.tmd_disp[0],
                               atol=1e-5 * np.abs(k.tmd_disp[0]).max())


def test_defective_structure_falls_back_to_the_kernel():
    """A critically damped TMD at a support (a double eigenvalue, no eigenbasis)."""
    mt, kt = 1000.0, 1.0e6
    dev = [{"span_fraction": 0.0, "mass": mt, "stiffness": kt,
            "damping": 2.0 * np.sqrt(kt * mt)}]
    batch = [scenario_from_config({"bridge": RAIL, "tmd": {"devices": dev},
                                   "vehicle": {"model": "moving_force", "speed": v}})
             for v in (50.0, 60.0)]
    got, ref = run_batch(batch, histories=True), run_kernel(batch, histories=True)
    assert got.ok.all()
    for name in PEAKS:
        np.testing.assert_array_equal(got.peaks[name], ref.peaks[name], err_msg=name)
    np.testing.assert_array_equal(got.histories["midspan_acc"][1], ref.histories["midspan_acc"][1])


def test_work_limits_refuse_a_moving_force():
    with pytest.raises(ConfigError, match=r"solver\.max_steps"):
        vbi.simulate({"vehicle": {"model": "moving_force", "speed": 1e-3},
                      "solver": {"max_steps": 1000}})
