"""The compiled engine rides the road (issue 10): run_batch on rough roads against closed
forms and the DOP853 reference path (vbi.engine.reference), and determinism.

- a quarter car on a stiff short bridge (10 m, 160 Hz) over a harmonic road: the body
  displacement peak equals the closed-form transmissibility of a base-excited 1-DOF
  oscillator (REFERENCES.md) at r = 0.5, 1, 2 within 0.5 %;
- a quarter car on the paper's bridge (2 modes) over an ISO 8608 class C road (band to
  1 cycle/m): peaks against the reference path, displacements within 1e-3, accelerations
  within 1e-2;
- same seed, same result: the peaks of every scenario are bit-identical whether it runs
  alone, in a batch with other seeds and speeds, or in another order;
- an active controller (skyhook) rides ``road.approach`` before the entry, as the reference
  path does: the peaks of the RK4 kernel equal the reference's with a 15 m approach within
  1e-3 (measured 1.4e-5), while the same run started at the entry differs by more than 5 %
  (the controller settling on the span, not before it);
- a rough road is not refused any more (``require_smooth`` is gone);
- ``vbi.simulate`` with histories on a rough road also returns ``road_disp``, the profile
  under the first axle, on the history times (a harmonic road: its closed form, 1e-12 m);
- after the exit the histories follow the vehicle at its own sub-step, not at the free
  deck's coarser one: on a 30 Hz harmonic road the body acceleration history equals the
  reference's within 1e-3 of its range and its largest sample is within 1 % of the
  reference's peak, and recording changes no bit of the peaks or the final state;
- a fuzzy car whose force reaches the surface's flat top after the exit (where the force
  is tracked by the parabola, which overshot that top by up to 5.7 %): its force peak is
  the reference's within 1e-3 and never above force_scale times the surface's largest |S|.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_road_ride import stiff_short_bridge

from vbi import simulate
from vbi.config import scenario_from_config
from vbi.engine import run_batch
from vbi.engine.batch import run_kernel
from vbi.engine.reference import reference_solve
from vbi.engine.scenario import Scenario, Solver
from vbi.model import Bridge
from vbi.road import ISO8608, Harmonic
from vbi.vehicle import Vehicle


def test_a_rough_road_is_not_refused():
    s = Scenario(bridge=Bridge(n_modes=1), vehicle=Vehicle.quarter_car(speed=100.0),
                 road=Harmonic(approach=1.0), solver=Solver(free_vibration=0.0))
    assert run_batch([s]).ok.all()


@pytest.mark.parametrize("ratio", [0.5, 1.0, 2.0])
def test_body_amplitude_is_the_transmissibility(ratio):
    s, amplitude, want = stiff_short_bridge(ratio)
    got = run_batch([s]).peaks["body_disp_max"][0] / amplitude
    assert got == pytest.approx(want, rel=5e-3)


def test_iso_road_peaks_match_the_reference():
    s = Scenario(bridge=Bridge(n_modes=2), vehicle=Vehicle.quarter_car(speed=40.0),
                 road=ISO8608("C", seed=2, band=(0.011, 1.0), approach=20.0),
                 solver=Solver(free_vibration=0.5))
    ref = reference_solve(s, samples_per_second=4000.0, rtol=1e-9, atol=1e-13).peaks
    got = run_batch([s]).peaks
    for name, rtol in (("midspan_disp_max", 1e-3), ("body_disp_max", 1e-3),
                       ("midspan_acc_max", 1e-2), ("body_acc_max", 1e-2)):
        assert got[name][0] == pytest.approx(ref[name], rel=rtol), name


def test_same_seed_same_peaks_in_any_batch():
    def scenario(speed, seed):
        return Scenario(bridge=Bridge(n_modes=2), vehicle=Vehicle.quarter_car(speed=speed),
                        road=ISO8608("C", seed=seed, approach=10.0),
                        solver=Solver(free_vibration=0.2))

    grid = [(speed, seed) for speed in (60.0, 90.0) for seed in (0, 1, 2)]
    together = run_batch([scenario(*g) for g in grid]).peaks
    backwards = run_batch([scenario(*g) for g in grid[::-1]]).peaks
    for i, g in enumerate(grid):
        alone = run_batch([scenario(*g)]).peaks
        for name in ("midspan_disp_max", "midspan_acc_max", "body_disp_max", "body_acc_max"):
            assert together[name][i] == alone[name][0]
            assert backwards[name][len(grid) - 1 - i] == alone[name][0]
    # another seed is another road
    assert together["body_acc_max"][0] != together["body_acc_max"][1]
    assert np.all(np.isfinite(together["body_acc_max"]))


def test_simulate_records_the_road_under_the_first_axle():
    amplitude, wavelength, speed = 0.005, 10.0, 60.0
    ds = simulate({"bridge": {"n_modes": 1}, "vehicle": {"speed": speed},
                   "road": {"kind": "harmonic", "amplitude": amplitude,
                            "wavelength": wavelength, "approach": 1.0},
                   "solver": {"free_vibration": 0.1}, "output": {"histories": True}})
    want = amplitude * np.sin(2.0 * np.pi * speed * ds["time"].values / wavelength)
    np.testing.assert_allclose(ds["road_disp"].values, want, rtol=0, atol=1e-12)
    assert ds["road_disp"].attrs["units"] == "m"
    assert np.ptp(ds["road_disp"].values) > amplitude


def test_an_active_controller_rides_the_approach():
    def scenario(approach):
        return scenario_from_config({
            "bridge": {"length": 25.0, "n_modes": 2}, "vehicle": {"speed": 30.0},
            "road": {"kind": "iso8608", "class": "C", "seed": 3, "band": [0.011, 0.5],
                     "approach": approach},
            "controller": {"kind": "skyhook"}, "solver": {"free_vibration": 0.1}})

    names = ("midspan_acc_max", "body_disp_max", "body_acc_max", "suspension_stroke_max",
             "actuator_force_max")
    ref = reference_solve(scenario(15.0), samples_per_second=4000.0, rtol=1e-9,
                          atol=1e-13).peaks
    ridden = run_batch([scenario(15.0)]).peaks
    at_entry = run_batch([scenario(0.0)]).peaks
    for name in names:
        want = float(np.ravel(ref[name])[0])
        assert float(np.ravel(ridden[name])[0]) == pytest.approx(want, rel=1e-3), name
    worst = max(abs(float(np.ravel(at_entry[n])[0]) / float(np.ravel(ref[n])[0]) - 1.0)
                for n in names)
    assert worst > 0.05  # the approach matters here: the test can tell


def test_histories_after_the_exit_follow_the_vehicle_at_its_sub_step():
    # 60 m/s over a 2 m harmonic road: 30 Hz under the wheel after the exit, where the free
    # deck's own step (the paper's bridge: 0.0385 s) samples 26 Hz
    s = scenario_from_config({"bridge": {"n_modes": 2}, "vehicle": {"speed": 60.0},
                              "road": {"kind": "harmonic", "amplitude": 0.002,
                                       "wavelength": 2.0, "approach": 1.0},
                              "solver": {"free_vibration": 1.0}})
    got = run_kernel([s], histories=True)
    plain = run_kernel([s])
    for name, value in plain.peaks.items():  # recording changes no bit of the run
        np.testing.assert_array_equal(got.peaks[name], value, err_msg=name)
    np.testing.assert_array_equal(got.final_state, plain.final_state)
    t = got.time[0]
    after = t > s.crossing_time
    assert np.diff(t[after]).max() < 1.0 / (20 * 30.0)  # 20+ samples per road period
    assert np.all(np.diff(t) > 0)
    ref = reference_solve(s, samples_per_second=8000.0, rtol=1e-9, atol=1e-13)
    acc = got.histories["body_acc"][0][after]
    want = np.interp(t[after], ref.time, ref.body_acc)
    span = np.ptp(ref.body_acc[ref.time > s.crossing_time])
    np.testing.assert_allclose(acc, want, rtol=0, atol=1e-3 * span)
    # sampled at 30+ per period, a sine's largest sample is within 1 - cos(pi / 30) = 5.5e-3
    # of its peak (measured 1.5e-4 under; the free deck's step read 3.2e-2 under it)
    peak_after = np.abs(ref.body_acc[ref.time > s.crossing_time]).max()
    assert 1 - 1e-2 < np.abs(acc).max() / peak_after <= 1 + 1e-4


def test_a_fuzzy_force_on_a_rough_road_stays_under_the_surface_top_after_the_exit():
    s = scenario_from_config({
        "bridge": {"length": 25.0, "n_modes": 2}, "vehicle": {"speed": 20.0},
        "controller": {"kind": "fuzzy"},
        "road": {"kind": "iso8608", "class": "C", "seed": 2, "band": [0.011, 1.0],
                 "approach": 20.0},
        "solver": {"free_vibration": 0.5}})
    law = s.controller
    top = law.force_scale * np.abs(law.surface_table()).max()  # the engine's table
    ref = reference_solve(s, samples_per_second=4000.0, rtol=1e-9, atol=1e-13).peaks
    got = run_batch([s]).peaks
    # the reference reaches the flat top (so the case tests it), the kernel must not pass it
    assert ref["actuator_force_max"] == pytest.approx(top, rel=1e-9)
    assert got["actuator_force_max"][0] <= top * (1.0 + 1e-12)
    for name in ("actuator_force_max", "body_acc_max", "body_disp_max"):
        assert got[name][0] == pytest.approx(ref[name], rel=1e-3), name
