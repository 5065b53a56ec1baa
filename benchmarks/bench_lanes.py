"""The seeds of one speed as lanes (vbi.engine.lanes) against the scalar superposition.

A Monte Carlo batch (``--speeds`` speeds x ``--seeds`` seeds of class C, the paper's car
and bridge with its TMDs, the default band or ``--band``, ``output.vehicle_window`` from
``--window``) through ``run_batch``: the lanes at several lane counts (``lanes.MAX_LANES``), and the scalar
``rough.superpose`` (generic and unrolled, with ``lanes.MIN_LANES`` and
``lanes.MIN_LANES_GENERIC`` out of reach), against
the smooth road on a batch of as many scenarios (that many distinct speeds over the same range,
the same window), interleaved in one run, best of N. First it checks that the lanes' outputs
are ``array_equal`` to the scalar path's.

The smooth baseline is a batch of the rough batch's size because a smooth scenario's cost
falls with its batch's size (the batch's Python set-up is shared): 0.19-0.20 ms a scenario
in a batch of 50, 0.127 ms in one of 640 and 0.122-0.125 ms in one of 2000 (a sweep's
chunk), measured 2026-12-24. Until then this benchmark divided by a batch of 50 speeds,
which made every lane ratio about 1.5 times too favourable; the row "smooth, 50 speeds"
keeps that figure for comparison.

    python benchmarks/bench_lanes.py                      # 10 speeds x 64 seeds
    python benchmarks/bench_lanes.py --speeds 20 --seeds 25 --lanes 8 25
    python benchmarks/bench_lanes.py --window run         # the vehicle rides on after the exit
    python benchmarks/bench_lanes.py --band 0.011 0.5     # roads without the short waves
    python benchmarks/bench_lanes.py --no-tmd --window run  # the README grid's car

The two forms measured as bounds in session 18 (every lane tracker a plain max; each
lane's whole step in one loop) are in ``git show 4467f8d:benchmarks/lanes.py``
(docs/roughness.md, What is left).

One core: set NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 to be sure.
"""

from __future__ import annotations

import argparse
import contextlib
from unittest import mock

import numpy as np
from _timing import best_of, machine

from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.engine import lanes, run_batch, unrolled
from vbi.road import ISO8608_BAND, ISO8608_POINTS_PER_WAVELENGTH, iso_table_size


def batch(speeds, seeds: int, road: bool = True, band=ISO8608_BAND, tmd: bool = True,
          points: float = ISO8608_POINTS_PER_WAVELENGTH) -> list:
    """The paper's case (with its TMDs unless not ``tmd``) at ``speeds`` for ``seeds`` class
    C seeds over ``band`` [cycle/m] (seeds slowest), their tables ``points`` a shortest
    wavelength (``road.points_per_wavelength``)."""
    rough = {"kind": "iso8608", "class": "C", "band": [float(b) for b in band],
             "points_per_wavelength": float(points)}
    return [scenario_from_config({"vehicle": {"speed": float(v)},
                                  "road": {**rough, "seed": i} if road else {"kind": "smooth"},
                                  "tmd": {"devices": PAPER_TMD_DEVICES if tmd else []}})
            for i in range(seeds) for v in speeds]


def scalar(generic: bool):
    """rough.superpose instead of the lanes (``generic``: not the unrolled one either)."""
    stack = contextlib.ExitStack()
    stack.enter_context(mock.patch.object(lanes, "MIN_LANES", 10**9))
    stack.enter_context(mock.patch.object(lanes, "MIN_LANES_GENERIC", 10**9))
    if generic:
        stack.enter_context(mock.patch.object(unrolled, "BATCH", 10**9))
    return stack


def check(scenarios, most: int, window: str) -> None:
    """The lanes' outputs array_equal to the generic scalar path's."""
    with scalar(True):
        ref = run_batch(scenarios, vehicle_window=window)
    with mock.patch.object(lanes, "MAX_LANES", most), mock.patch.object(lanes, "MIN_LANES", 1), \
            mock.patch.object(lanes, "MIN_LANES_GENERIC", 1):
        new = run_batch(scenarios, vehicle_window=window)
    for name in ref.peaks:
        assert np.array_equal(ref.peaks[name], new.peaks[name], equal_nan=True), name
    assert np.array_equal(ref.final_state, new.final_state)
    print(f"lanes of {most}: {len(ref.peaks)} peak arrays and the final states array_equal "
          "to rough.superpose")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=int, default=10)
    parser.add_argument("--seeds", type=int, default=64)
    parser.add_argument("--lanes", type=int, nargs="+", default=[16, 64])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--window", choices=["crossing", "run"], default="crossing",
                        help="output.vehicle_window of the rough batch (the smooth one's too)")
    parser.add_argument("--band", type=float, nargs=2, default=list(ISO8608_BAND),
                        metavar=("LOWER", "UPPER"), help="the roads' band [cycle/m]")
    parser.add_argument("--no-tmd", action="store_true",
                        help="the quarter car without TMDs (the README's Monte Carlo grid)")
    args = parser.parse_args()
    print(machine())
    tmd = not args.no_tmd
    window = args.window
    speeds = np.linspace(20.0, 100.0, args.speeds)
    rough_batch = batch(speeds, args.seeds, band=args.band, tmd=tmd)
    # as many smooth scenarios as rough ones (distinct speeds): the batch's fixed cost shared
    # alike
    smooth = batch(np.linspace(20.0, 100.0, len(rough_batch)), 1, road=False, tmd=tmd)
    smooth_50 = batch(np.linspace(20.0, 100.0, 50), 1, road=False, tmd=tmd)
    check(rough_batch[: 3 * args.speeds], max(args.lanes), window)
    check(rough_batch, max(args.lanes), window)

    def path(generic):
        with scalar(generic):
            run_batch(rough_batch, vehicle_window=window)

    def fixed():  # everything before the first road sample
        with scalar(True), mock.patch("vbi.engine.rough.superpose", lambda *a: None):
            run_batch(rough_batch, vehicle_window=window)

    smooth_row = f"smooth, {window} ({len(smooth)} speeds)"
    runs = {smooth_row: lambda: run_batch(smooth, vehicle_window=window),
            "smooth, 50 speeds (not the baseline)": lambda: run_batch(smooth_50,
                                                                      vehicle_window=window),
            "rough, generic superpose": lambda: path(True),
            "rough, unrolled superpose": lambda: path(False),
            "rough, before any road sample": fixed}
    for most in args.lanes:
        def with_lanes(most=most):
            with mock.patch.object(lanes, "MAX_LANES", most), \
                    mock.patch.object(lanes, "MIN_LANES", 1), \
                    mock.patch.object(lanes, "MIN_LANES_GENERIC", 1):
                run_batch(rough_batch, vehicle_window=window)
        runs[f"rough, lanes of {most}"] = with_lanes
    size = {name: len(rough_batch) for name in runs}
    size[smooth_row] = len(smooth)
    size["smooth, 50 speeds (not the baseline)"] = len(smooth_50)
    for run in runs.values():
        run()  # compile, build the tables
    times = {name: [] for name in runs}
    for _ in range(args.repeat):  # interleaved
        for name, run in runs.items():
            times[name].append(best_of(run, 1) / size[name])
    base = min(times[smooth_row])
    print(f"run_batch per scenario, paper's case {'with TMDs' if tmd else 'without TMDs'}, class C, band "
          f"{args.band[0]:g}..{args.band[1]:g} cycle/m ({iso_table_size(args.band[1])}-point "
          f"tables), {args.speeds} speeds x {args.seeds} "
          f"seeds, output.vehicle_window={window}, interleaved, best of {args.repeat}:")
    for name, values in times.items():
        print(f"  {name:36s} {min(values) * 1e3:8.3f} ms  {min(values) / base:6.2f}x smooth")


if __name__ == "__main__":
    main()
