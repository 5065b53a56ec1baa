"""A rough road by superposition (vbi.engine.rough, issue 10): a passive vehicle's run is
the smooth-road run + the vehicle alone on the road + the deck driven by that ride.

- against the DOP853 reference path (vbi.engine.reference, every axle on deck + road) on
  an ISO 8608 class C road (band to 1 cycle/m): the quarter car and a half car with
  wheels on a 25 m, 3-mode bridge (tests/test_road_engine.py has the paper's bridge); displacement and stroke peaks within 5e-4,
  acceleration peaks within 2e-3 (measured: 7e-5 and 3e-4; docs/roughness.md);
- against today's path (run_kernel: the road in the RK4 step) at a fine step
  (solver.dt 2e-4 s) with TMDs on the deck: every peak channel (deck points, bodies,
  strokes), the rms and the DAF within 1e-4 (measured 1.1e-5), the TMD strokes within
  1e-3 (measured 2.4e-4: after the exit the superposition samples the deck at the
  kernel's free step); the final states, both at the end of the free phase, within 1e-4 of
  each state's largest value;
- run_batch sends a passive vehicle on a rough road to the superposition and an active
  controller to the kernel (which rides the road in its step);
- the fine grid's shortcuts agree with the general forms they replace: the road looked up
  by table cell (a fixed advance per step) with vbi.road.hermite_in, across the table's
  wrap and many periods of a short one, within 1e-12 (slopes 1e-10: rounding of the
  position times the curvature); the branch-free parabola of evenly
  spaced samples with kernel._track on a noisy signal, within 1e-13.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from test_road_ride import HALF_CAR

from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.engine import run_batch
from vbi.engine.batch import run_kernel
from vbi.engine.kernel import _track
from vbi.engine.reference import reference_solve
from vbi.engine.ride import road_tables
from vbi.engine.rough import _cell_at, _road_in_cell, _track_even, run_rough, superposable
from vbi.engine.scenario import Scenario, Solver
from vbi.model import Bridge
from vbi.road import ISO8608, Harmonic, hermite_in
from vbi.vehicle import Vehicle

SHORT_BRIDGE = {"length": 25.0, "youngs_modulus": 3.5e10, "second_moment": 1.3901,
                "mass_per_length": 18358.0, "damping": None, "damping_ratio": 0.03,
                "n_modes": 3}
REFERENCE = {"samples_per_second": 4000.0, "rtol": 1e-9, "atol": 1e-13}


def quarter_car_case() -> Scenario:
    return Scenario(bridge=Bridge(**SHORT_BRIDGE), vehicle=Vehicle.quarter_car(speed=30.0),
                    road=ISO8608("C", seed=2, band=(0.011, 1.0), approach=20.0),
                    solver=Solver(free_vibration=0.3))


def half_car_case() -> Scenario:
    return scenario_from_config({"bridge": SHORT_BRIDGE, "vehicle": HALF_CAR,
                                 "road": {"kind": "iso8608", "class": "C", "seed": 3,
                                          "band": [0.011, 1.0], "approach": 20.0},
                                 "solver": {"free_vibration": 0.3}})


@pytest.mark.parametrize("case", [quarter_car_case, half_car_case])
def test_superposition_against_the_reference(case):
    s = case()
    assert superposable(s)
    got = run_rough([s])
    ref = reference_solve(s, **REFERENCE).peaks
    for name, rtol in (("midspan_disp_max", 5e-4), ("body_disp_max", 5e-4),
                       ("midspan_acc_max", 2e-3), ("body_acc_max", 2e-3),
                       ("suspension_stroke_max", 5e-4)):
        assert got.peaks[name][0] == pytest.approx(ref[name], rel=rtol), name
    body, want = got.body_peaks[0], ref["body_peaks"]
    has = np.isfinite(want)
    np.testing.assert_allclose(body[has], want[has], rtol=2e-3)


def test_superposition_against_the_road_in_the_rk4_step():
    scenarios = [scenario_from_config({
        "bridge": {"n_modes": 2}, "vehicle": {"speed": v}, "tmd": {"devices": PAPER_TMD_DEVICES},
        "road": {"kind": "iso8608", "class": "C", "seed": 5, "band": [0.011, 1.0],
                 "approach": 10.0},
        "solver": {"dt": 2e-4, "free_vibration": 0.30013}}) for v in (30.0, 80.0)]
    points = (0.25, 0.5)
    new, old = run_rough(scenarios, points), run_kernel(scenarios, points=points)
    # both end when the free phase does (0.30013 s is no whole number of fine steps)
    gap = np.abs(new.final_state - old.final_state)
    assert (gap <= 1e-4 * np.abs(old.final_state).max(axis=0)).all(), gap
    for name, value in old.peaks.items():
        assert new.peaks[name] == pytest.approx(value, rel=1e-4, abs=1e-12), name
    for name in ("deck_disp_max", "deck_acc_max"):
        np.testing.assert_allclose(getattr(new, name), getattr(old, name), rtol=1e-4)
    np.testing.assert_allclose(new.tmd_stroke_max, old.tmd_stroke_max, rtol=1e-3)
    np.testing.assert_allclose(new.body_peaks[:, :, :2], old.body_peaks[:, :, :2], rtol=1e-4)


def test_run_batch_dispatch():
    passive = quarter_car_case()
    np.testing.assert_array_equal(run_batch([passive]).peaks["body_acc_max"],
                                  run_rough([passive]).peaks["body_acc_max"])
    active = scenario_from_config({"bridge": {"n_modes": 1}, "vehicle": {"speed": 60.0},
                                   "controller": {"kind": "skyhook"},
                                   "road": {"kind": "iso8608", "class": "C", "seed": 1,
                                            "band": [0.011, 0.5], "approach": 5.0},
                                   "solver": {"free_vibration": 0.1}})
    assert not superposable(active)
    np.testing.assert_array_equal(run_batch([active]).peaks["body_acc_max"],
                                  run_kernel([active]).peaks["body_acc_max"])


@njit(cache=True)
def _lookups_both_ways(row, values, slopes, x_start, advance, steps):
    """r, r' at x_start + k advance [m]: by hermite_in, and by cells as the fine grid does."""
    out = np.zeros((steps, 4))
    cell0 = _cell_at(row, x_start)
    rate = advance / row[2]
    wrap = 0.0
    for k in range(steps):
        x = x_start + k * advance
        out[k, 0], out[k, 1] = hermite_in(row[1], row[2], row[3], int(row[4]), int(row[5]),
                                          values, slopes, x)
        p = cell0 + k * rate - wrap
        while p >= row[5]:
            wrap += row[5]
            p -= row[5]
        out[k, 2], out[k, 3] = _road_in_cell(row, values, slopes, p)
    return out


@pytest.mark.parametrize("road, x_start, advance, steps", [
    (ISO8608("C", seed=4), 2048.0 - 3.3, 0.0297, 400),   # across the table's wrap
    (ISO8608("C", seed=4), -1.7, ISO8608("C", seed=4).table().dx, 200),  # behind the entry, on nodes
    (Harmonic(amplitude=0.01, wavelength=0.7), 0.2, 0.0213, 2000),  # ~60 periods
])
def test_road_by_cells_equals_hermite(road, x_start, advance, steps):
    rows, values, slopes = road_tables([road])
    got = _lookups_both_ways(rows[0], values, slopes, x_start, advance, steps)
    scale = np.abs(got[:, :2]).max(axis=0)
    assert scale.min() > 0.0
    np.testing.assert_allclose(got[:, 2], got[:, 0], rtol=0, atol=1e-12 * scale[0])
    # a position 46,000 cells into the table is rounded to ~1e-11 of a cell either way; the
    # slope moves with the road's curvature, ~3e-12 of its scale here
    np.testing.assert_allclose(got[:, 3], got[:, 1], rtol=0, atol=1e-10 * scale[1])


@njit(cache=True)
def _peaks_both_ways(samples, h):
    peak = np.zeros(2)
    prev_s = np.full((2, 2), np.nan)
    prev_t = np.zeros((2, 2))
    count = np.zeros(2, dtype=np.int64)
    for k in range(samples.size):
        _track(0, samples[k], k * h, peak, prev_s, prev_t, count)
        _track_even(1, samples[k], peak, prev_s)
    return peak


def test_even_parabola_equals_the_kernels():
    rng = np.random.default_rng(7)
    for trial in range(50):
        # a road-like signal: a slow wave plus noise, so that local maxima are frequent
        samples = np.sin(0.01 * np.arange(3000) + trial) + 0.3 * rng.standard_normal(3000)
        kernel_peak, even_peak = _peaks_both_ways(samples, 1e-3)
        assert kernel_peak > np.abs(samples).max()  # the parabola refined the peak
        assert even_peak == pytest.approx(kernel_peak, rel=1e-13, abs=0)
