"""The seeds of one speed as lanes (vbi.engine.lanes): bit-identical to the scalar
superposition (rough.superpose), so a seed's peaks do not depend on the path or the batch.

Validated: every peak array, the rms and the final states ``array_equal`` to
rough.superpose under both ``output.vehicle_window`` settings for the paper's car with its
TMDs on class C (one dof), a half car on two axles with three modes and two output
points (with and without a free phase), a body on one axle with a wheel mass (2 dofs, one
mode) and a half car without its second wheel mass (3 dofs, four modes; both windows for
these two), groups split into parts and groups of different sizes, and roads whose lanes sit
at different table cells (both cars) or whose crossing runs across their tables' end (both
windows); a seed run alone equals the same seed among 20 at its speed; the
dispatch: lanes only with enough seeds a speed, fewer against the generic scalar path than
against the unrolled one.
"""

from __future__ import annotations

from pathlib import Path
from unittest import mock

import numba
import numpy as np
import pytest
import yaml

from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.engine import kernel, lanes, rough, run_batch, unrolled

CROSSING = "crossing"
HALF_CAR = yaml.safe_load((Path(__file__).resolve().parents[1] / "vbi" / "conf" / "vehicle"
                           / "half_car.yaml").read_text())


def scenarios(speeds, seeds, **extra):
    """Class C seeds (slowest) at each speed, the paper's car and TMDs unless ``extra``."""
    base = {"tmd": {"devices": PAPER_TMD_DEVICES}, **extra}
    return [scenario_from_config({**base, "vehicle": {**base.get("vehicle", {}),
                                                      "speed": float(v)},
                                  "road": {"kind": "iso8608", "class": "C", "seed": i}})
            for i in seeds for v in speeds]


def scalar(batch, points=(0.5,), window=CROSSING):
    """rough.superpose, generic (no lanes, no unrolled module)."""
    with mock.patch.object(lanes, "MIN_LANES", 10**9), \
            mock.patch.object(lanes, "MIN_LANES_GENERIC", 10**9), \
            mock.patch.object(unrolled, "BATCH", 10**9):
        return run_batch(batch, points=points, vehicle_window=window)


def as_lanes(batch, points=(0.5,), most=None, window=CROSSING):
    """The lanes, with any group size."""
    with mock.patch.object(lanes, "MIN_LANES", 1), \
            mock.patch.object(lanes, "MIN_LANES_GENERIC", 1), \
            mock.patch.object(lanes, "MAX_LANES", most or lanes.MAX_LANES), \
            mock.patch.object(unrolled, "BATCH", 10**9), \
            mock.patch.object(rough, "superpose", side_effect=AssertionError("scalar path")):
        return run_batch(batch, points=points, vehicle_window=window)


def assert_identical(a, b):
    assert a.peaks.keys() == b.peaks.keys()
    for name in a.peaks:
        assert np.array_equal(a.peaks[name], b.peaks[name], equal_nan=True), name
    assert np.array_equal(a.final_state, b.final_state)


@pytest.mark.parametrize("window", [CROSSING, "run"])
def test_lanes_equal_the_scalar_superposition_on_the_papers_case(window):
    batch = scenarios([30.0, 70.0], range(6))
    new = as_lanes(batch, window=window)
    assert_identical(scalar(batch, window=window), new)
    assert np.all(new.peaks["body_acc_max"] > 0.0)
    if window == "run":  # the vehicle rode the road after the exit: peaks beyond the crossing
        crossing = as_lanes(batch).peaks["body_acc_max"]
        assert np.any(new.peaks["body_acc_max"] > crossing)
        assert np.all(new.peaks["body_acc_max"] >= crossing)


@pytest.mark.parametrize(("window", "free"), [(CROSSING, 0.0), ("run", 0.0), ("run", 0.3)])
def test_lanes_equal_the_scalar_superposition_on_a_half_car_with_two_points(window, free):
    batch = scenarios([25.0], range(5), vehicle=HALF_CAR, tmd={"devices": []},
                      bridge={"length": 30.0, "n_modes": 3}, solver={"free_vibration": free})
    assert_identical(scalar(batch, (0.25, 0.5), window), as_lanes(batch, (0.25, 0.5),
                                                                   window=window))


#: a body on one axle with a wheel mass: 2 dofs
WHEELED = {"model": "half_car",
           "axles": [{"offset": 0.0, **{k: HALF_CAR["axles"][0][k]
                                        for k in ("suspension", "wheel")}}],
           "bodies": [{"mass": 2000.0, "position": 0.0, "axles": [0]}]}
#: the half car without its second wheel mass: 3 dofs, an odd number of acceleration rows
THREE_DOF = {**HALF_CAR, "axles": [HALF_CAR["axles"][0],
                                   {k: v for k, v in HALF_CAR["axles"][1].items()
                                    if k != "wheel"}]}


@pytest.mark.parametrize("window", [CROSSING, "run"])
@pytest.mark.parametrize(("vehicle", "dofs", "modes"), [(WHEELED, 2, 1), (THREE_DOF, 3, 4)],
                         ids=["wheeled_quarter_car_one_mode", "three_dofs_four_modes"])
def test_lanes_equal_the_scalar_superposition_on_other_cars(vehicle, dofs, modes, window):
    """Also a deck of one mode and one of four (the paper's case has two, the half car
    above three)."""
    batch = scenarios([25.0], range(4), vehicle=vehicle, tmd={"devices": []},
                      bridge={"length": 30.0, "n_modes": modes})
    assert batch[0].vehicle.matrices.n_dofs == dofs
    new = as_lanes(batch, window=window)
    assert_identical(scalar(batch, window=window), new)
    assert np.all(new.peaks["body_acc_max"] > 0.0)


def test_groups_split_and_of_different_sizes():
    # 7 seeds at one speed (split 4 + 3 with at most 4 lanes), 2 at another
    batch = scenarios([40.0], range(7)) + scenarios([55.0], range(2))
    args = rough.superpose_inputs(batch, (0.5,), CROSSING)[2]
    groups, starts = lanes.plan(args, most=4)
    assert sorted(np.diff(starts).tolist()) == [2, 3, 4]
    assert sorted(groups.tolist()) == list(range(len(batch)))
    assert_identical(scalar(batch), as_lanes(batch, most=4))


def _shifted(batch, x0, window=CROSSING):
    """rough.Outputs of the scalar superposition and of the lanes with the batch's tables
    shifted by ``x0`` [m], one per scenario."""
    results = []
    for path in ("scalar", "lanes"):
        args = rough.superpose_inputs(batch, (0.5,), window)[2]
        args[7].rows[:, 1] = x0  # the tables' x0 [m]
        if path == "scalar":
            rough.superpose(*args)
        else:
            groups, starts = lanes.plan(args)
            assert len(starts) == 2  # one group: the cells are not part of its key
            lanes.superpose(*args, lanes.lanes(args[0], args[8].lam.shape[1], groups, starts))
        results.append(args[9])  # rough.Outputs
    for a, b in zip(*results, strict=True):
        assert np.array_equal(a, b)
    return results


@pytest.mark.parametrize("extra", [{}, {"vehicle": HALF_CAR, "tmd": {"devices": []},
                                     "solver": {"free_vibration": 0.2}}],
                         ids=["quarter_car", "half_car"])
def test_lanes_at_different_table_cells(extra):
    """Roads shifted by different amounts (x0): each lane, and each of its axles,
    interpolates its own cell."""
    results = _shifted(scenarios([35.0], range(4), **extra), [0.0, 0.013, -0.4, 2.5])
    assert not np.array_equal(results[0].peaks[0], results[0].peaks[1])


@pytest.mark.parametrize("window", [CROSSING, "run"])
def test_lanes_across_the_end_of_their_tables(window):
    """Every lane enters 3 m before its periodic table ends (x0 = 3.013 m, one cell for
    all, between two table points so that both points of a cell weigh): the axles'
    windows of road cells (lanes._fill_window) wrap to the table's start as
    rough.superpose's lookup does."""
    batch = scenarios([35.0], range(4))
    args = rough.superpose_inputs(batch, (0.5,), window)[2]
    row = args[7].rows[0]
    cell = rough._cell_at(row, 0.0 - 3.013)
    assert row[5] - 100 < cell < row[5] and cell % 1.0 > 0.1  # near the end, inside a cell
    results = _shifted(batch, 3.013, window)
    assert not np.array_equal(results[0].peaks[0], results[0].peaks[1])


def test_a_seed_alone_equals_the_seed_among_its_speeds_seeds():
    batch = scenarios([45.0], range(20))
    with mock.patch.object(unrolled, "BATCH", 10**9):
        many = run_batch(batch, vehicle_window=CROSSING)  # 20 seeds: the lanes
        one = run_batch(batch[7:8], vehicle_window=CROSSING)
    for name in many.peaks:
        assert np.array_equal(many.peaks[name][7:8], one.peaks[name], equal_nan=True), name


@pytest.mark.parametrize(("window", "seeds", "taken"), [
    (CROSSING, lanes.MIN_LANES, True), (CROSSING, lanes.MIN_LANES - 1, False),
    ("run", lanes.MIN_LANES, True), ("run", lanes.MIN_LANES - 1, False)])
def test_the_dispatch(window, seeds, taken):
    batch = scenarios([50.0], range(seeds))
    args = rough.superpose_inputs(batch, (0.5,), window)[2]
    with mock.patch.object(lanes, "superpose") as run:
        assert lanes.run(args) is taken
    assert run.called is taken


@pytest.mark.parametrize(("batch_at", "seeds", "path"), [
    (10**9, lanes.MIN_LANES_GENERIC, "lanes"), (10**9, lanes.MIN_LANES_GENERIC - 1, "generic"),
    (1, lanes.MIN_LANES - 1, "unrolled"), (1, lanes.MIN_LANES, "lanes")])
def test_run_rough_needs_fewer_seeds_for_the_lanes_against_the_generic_path(batch_at, seeds,
                                                                           path):
    """Below unrolled.BATCH (or for a layout too large for it) the lanes are taken from
    MIN_LANES_GENERIC seeds a speed; against the unrolled path from MIN_LANES."""
    batch = scenarios([50.0, 70.0], range(seeds))
    taken = []

    def record(name):
        return lambda *args: taken.append(name)

    generated = mock.Mock(superpose=record("unrolled"))
    with mock.patch.object(unrolled, "BATCH", batch_at), \
            mock.patch.object(unrolled, "fits", return_value=True), \
            mock.patch.object(unrolled, "module_for", return_value=generated), \
            mock.patch.object(lanes, "superpose", record("lanes")), \
            mock.patch.object(rough, "superpose", record("generic")):
        rough.run_rough(batch, vehicle_window=CROSSING)
    assert taken == [path]


def _signals(rng, lanes_n, n, even):
    """Samples (n, lanes_n) at times (n,) that stress the parabola tracker: noisy tones of
    many frequencies, slow tones a few samples a period, plateaus and ties, signs that
    flip, zeros, and uneven steps (the exit's) unless ``even``."""
    t = np.cumsum(rng.choice([1e-3] if even else [1e-3, 1e-3, 1e-3, 7e-4, 2.2e-3], size=n))
    f = rng.uniform(0.5, 400.0, lanes_n)
    s = np.sin(2 * np.pi * f * t[:, None] + rng.uniform(0, 6, lanes_n))
    s *= rng.uniform(0.2, 3.0, lanes_n) * (1 + 0.5 * np.sin(7 * t[:, None]))
    s += rng.normal(0.0, rng.uniform(0.0, 0.3, lanes_n), s.shape)
    s[:, 0] = np.round(s[:, 0], 1)  # plateaus and ties
    s[:, 1] = 0.0
    s[:, 2] = np.where(np.arange(n) % 7 == 3, 1.0, 0.99)  # the same local maximum again
    return t, s


@numba.njit(error_model="numpy")
def _both_trackers(t, s, even):
    """Every step's peaks (n, G) of lanes._track_lanes and of kernel._track lane by lane
    (``even``: lanes._track_even_lanes and rough._track_even), the lanes' vertex
    computations (not counted when ``even``) and the local maxima of |s| (numba, with the
    engine's error model)."""
    n, ng = s.shape
    peak, prev_s = np.zeros((1, ng)), np.zeros((1, 2, ng))
    prev_t, prev_d = np.zeros((1, 2, ng)), np.zeros((1, 2, ng))
    count, hit = np.zeros((1, ng), dtype=np.int64), np.zeros(ng, dtype=np.bool_)
    want = np.zeros((ng, 1))
    w_s, w_t, w_count = np.zeros((ng, 1, 2)), np.zeros((ng, 1, 2)), np.zeros((ng, 1), np.int64)
    got, ref = np.zeros((n, ng)), np.zeros((n, ng))
    hits = maxima = 0
    if even:  # the free ride's tracker, which starts from NaN samples
        prev_s[:] = np.nan
        w_s[:] = np.nan
    for i in range(n):
        for g in range(ng):
            y0, y1 = prev_s[0, 0, g], prev_s[0, 1, g]
            if i >= 2 and abs(y1) >= abs(y0) and abs(y1) >= abs(s[i, g]):
                maxima += 1
        if even:
            lanes._track_even_lanes(0, ng, s[i], peak, prev_s)
        else:
            lanes._track_lanes(0, ng, s[i], t[i], peak, prev_s, prev_t, prev_d, count, hit)
        hits += hit.sum() if i >= 2 and not even else 0
        for g in range(ng):
            if even:
                rough._track_even(0, s[i, g], want[g], w_s[g])
            else:
                kernel._track(0, s[i, g], t[i], want[g], w_s[g], w_t[g], w_count[g])
            ref[i, g] = want[g, 0]
        got[i] = peak[0]
    return got, ref, hits, maxima


@pytest.mark.parametrize("even", [False, True])
def test_the_lane_trackers_keep_the_scalar_vertices_bit_for_bit(even):
    """lanes._track_lanes skips the vertex where a bound says it cannot reach the peak:
    every lane's peak array_equal to kernel._track's after every sample, and the bound does
    skip most local maxima (else it would be no saving); lanes._track_even_lanes (every
    vertex, branch-free) array_equal to rough._track_even's on an even grid."""
    t, s = _signals(np.random.default_rng(7), 64, 3000, even)
    got, ref, hits, maxima = _both_trackers(t, s, even)
    assert np.array_equal(got, ref)
    assert (ref[-1] > np.abs(s).max(axis=0)).sum() > 10  # peaks that are vertices, not samples
    assert even or 0 < hits < 0.2 * maxima, (hits, maxima)
