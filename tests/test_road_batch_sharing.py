"""What the scenarios of a Monte Carlo batch (speeds x seeds) share, and that sharing it
changes no number (issue 10).

- the stationary starts (vbi.engine.ride.stationary_states): each component's frequency
  response is computed once per (vehicle, speed, position) and shared by the seeds; every
  scenario's state is bit-identical to its own stationary_state (one call for the speeds
  that share their roads, which reads their components once), for a two-axle car at an
  axle position off zero and mixed speeds, seeds, an ISO 8608 and a harmonic road, with 3
  seeds a speed (summed one road after another) and 10 (side by side), and agrees with
  one linear solve per component (1e-10 of the state);
- the road tables: a batch holding more roads than vbi.road caches (TABLE_CACHE), seeds
  interleaved, builds each road's table once, not once per scenario;
- the superposition's smooth runs: the seeds of a speed share one (the kernel integrates
  3 smooth runs for 3 speeds x 4 seeds), and every peak, rms and final state of the batch
  is bit-identical to the scenario run alone;
- the superposition's kernel inputs: it assembles each distinct smooth scenario once (3 for
  3 speeds x 4 seeds), and the batch's arrays it derives from them
  (vbi.engine.assemble.Assembled.take) are those assemble builds from every scenario,
  value, dtype, contiguity and writability, for the half car at three output points.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
import yaml

import vbi
from vbi.config import scenario_from_config
from vbi.engine import kernel, ride, rough, run_batch
from vbi.engine.assemble import assemble
from vbi.road import ISO8608, TABLE_CACHE, Harmonic, Smooth

#: the shipped two-axle half car (VBI-2D's "Vehicle 2": 4 dofs, wheels 4 m apart)
HALF_CAR = yaml.safe_load((Path(vbi.__file__).parent / "conf" / "vehicle" / "half_car.yaml")
                          .read_text())


def _direct(vehicle, road, speed, x_first):
    """x = Re sum_k (i w_k - A)^-1 (B0 + i w_k B1) u_k, one solve per component."""
    system = ride.ride_system(vehicle.matrices)
    n, amplitude, phase = road.harmonics()
    omega = 2.0 * math.pi * n * speed
    x_axles = x_first - np.asarray(vehicle.offsets)
    u = amplitude[:, None] * np.exp(1j * (2.0 * math.pi * n[:, None] * x_axles + phase[:, None]))
    forcing = np.einsum("ia,ka->ki", system.b_disp, u) \
        + 1j * omega[:, None] * np.einsum("ia,ka->ki", system.b_rate, u)
    lhs = 1j * omega[:, None, None] * np.eye(system.a.shape[0]) - system.a
    return np.linalg.solve(lhs, forcing[:, :, None])[:, :, 0].sum(axis=0).real


@pytest.mark.parametrize("seeds", [3, 10])  # one road after another; side by side
def test_stationary_starts_are_shared_and_bit_identical(seeds):
    assert 3 < ride._SIDE_BY_SIDE <= 10
    vehicle = scenario_from_config({"vehicle": HALF_CAR}).vehicle
    roads = [ISO8608("C", seed=s) for s in range(seeds)] + [Harmonic(0.01, 7.0), Smooth()]
    cases = [(road, speed) for speed in (15.0, 27.0) for road in roads]
    calls = []
    real = ride._stationary_sums

    def counted(*args):
        calls.append((args[2].size, args[8].shape[0]))  # the speeds and roads of the call
        return real(*args)

    with mock.patch.object(ride, "_stationary_sums", counted):
        got = ride.stationary_states([vehicle.matrices] * len(cases),
                                     [vehicle.offsets] * len(cases), [r for r, _ in cases],
                                     [v for _, v in cases], [-3.5] * len(cases))
    # the two speeds' responses for the seeds in one call, for the harmonic road in another
    assert sorted(calls) == [(2, 1), (2, seeds)]
    for b, (road, speed) in enumerate(cases):
        alone = ride.stationary_state(vehicle.matrices, vehicle.offsets, road, speed, -3.5)
        np.testing.assert_array_equal(got[b], alone)
        if road.kind == "smooth":
            np.testing.assert_array_equal(alone, 0.0)
        else:
            want = _direct(vehicle, road, speed, -3.5)
            np.testing.assert_allclose(alone, want, rtol=0.0, atol=1e-10 * np.abs(want).max())


def test_a_batch_builds_each_road_table_once():
    roads = [ISO8608("C", seed=s, band=(0.011, 0.5)) for s in range(TABLE_CACHE + 6)]
    batch = [road for _ in range(3) for road in roads]  # interleaved: seeds vary fastest
    built = []
    real = ISO8608.periodic_table

    def counted(self):
        built.append(self.seed)
        return real(self)

    with mock.patch.object(ISO8608, "periodic_table", counted):
        rows, values, _ = ride.road_tables(batch)
    assert sorted(built) == list(range(TABLE_CACHE + 6))
    for b in (0, len(roads) - 1, 2 * len(roads) + 5):
        table = batch[b].periodic_table()
        start, size = int(rows[b, 4]), int(rows[b, 5])
        np.testing.assert_array_equal(values[start:start + size], table.values)


def test_the_seeds_of_a_speed_share_one_smooth_run():
    batch = [scenario_from_config({"vehicle": {"speed": v}, "solver": {"free_vibration": 0.3},
                                   "road": {"kind": "iso8608", "class": "C", "seed": s,
                                            "band": [0.011, 1.0]}})
             for s in range(4) for v in (25.0, 40.0, 70.0)]
    sizes = []
    real = kernel.integrate_batch

    def counted(lay, deck, *args):
        sizes.append(deck.beta.shape[0])
        return real(lay, deck, *args)

    with mock.patch.object(rough.kernel, "integrate_batch", counted):
        together = run_batch(batch)
    assert sizes == [3]
    for b, scenario in enumerate(batch):
        alone = run_batch([scenario])
        for name, values in together.peaks.items():
            np.testing.assert_array_equal(np.asarray(values)[b], np.asarray(alone.peaks[name])[0],
                                          err_msg=name)
        np.testing.assert_array_equal(together.final_state[b], alone.final_state[0])


def _assert_same(a, b, where: str) -> None:
    """a and b hold equal arrays (value, dtype, C-contiguity, writability) field by field."""
    if isinstance(a, np.ndarray):
        assert (a.dtype, a.shape) == (b.dtype, b.shape), where
        assert (a.flags.c_contiguous, a.flags.writeable) == (b.flags.c_contiguous,
                                                             b.flags.writeable), where
        np.testing.assert_array_equal(a, b, err_msg=where)
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            _assert_same(a[key], b[key], f"{where}[{key}]")
    elif hasattr(a, "_fields"):
        for name in a._fields:
            _assert_same(getattr(a, name), getattr(b, name), f"{where}.{name}")
    else:
        assert a == b, where


def test_the_superposition_assembles_each_smooth_run_once():
    batch = [scenario_from_config({"vehicle": {**HALF_CAR, "speed": v},
                                   "road": {"kind": "iso8608", "class": "C", "seed": s,
                                            "band": [0.011, 1.0]}})
             for s in range(4) for v in (25.0, 40.0, 70.0)]
    sizes = []

    def counted(scenarios, points):
        sizes.append(len(scenarios))
        return assemble(scenarios, points)

    with mock.patch.object(rough, "assemble", counted):
        rough.superpose_inputs(batch, (0.25, 0.5, 0.75))
    assert sizes == [3]
    smooth = [replace(scenario, road=Smooth()) for scenario in batch]
    every = assemble(smooth, (0.25, 0.5, 0.75))
    taken = assemble(smooth[:3], (0.25, 0.5, 0.75)).take(np.arange(len(batch)) % 3)
    for name in ("deck", "car", "control", "columns"):
        _assert_same(getattr(every, name), getattr(taken, name), name)
    for name in (field.name for field in fields(every.steps)):
        _assert_same(getattr(every.steps, name), getattr(taken.steps, name), f"steps.{name}")
    assert (every.layout, every.mid) == (taken.layout, taken.mid)
