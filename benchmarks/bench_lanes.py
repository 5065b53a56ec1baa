"""Can the seeds of one speed as SIMD lanes (``lanes.py``) meet issue 10's 1.5x?

A Monte Carlo batch (``--speeds`` speeds x ``--seeds`` seeds of class C, the paper's car
and bridge with its TMDs, default band, ``output.vehicle_window=crossing``) through
``run_batch`` with ``rough.superpose`` as it is (generic and unrolled) and replaced by the
lane prototype at several lane counts, against the smooth crossing scenario of the same
speeds, interleaved in one run, best of N. First it checks that the lanes' outputs are
``array_equal`` to ``rough.superpose``'s.

    python benchmarks/bench_lanes.py                      # 10 speeds x 64 seeds
    python benchmarks/bench_lanes.py --speeds 20 --seeds 25 --lanes 1 8 25
    VBI_LANES_PLAIN=1 python benchmarks/bench_lanes.py   # plain-max trackers: a bound

With VBI_LANES_PLAIN=1 every lane tracker is a plain max of |s| (wrong peaks, timed only)
and the rows "fused lanes" time ``lanes._fused_crossing`` (each lane's whole step in one
loop, the paper's layout only), first checked ``array_equal`` to the per-field lanes.

One core: set NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 to be sure.
"""

from __future__ import annotations

import argparse
from unittest import mock

import numpy as np
from _timing import best_of
from lanes import PLAIN, lane_superpose, lanes, plan_groups

from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.engine import rough, run_batch, unrolled


def batch(speeds, seeds, road=True):
    return [scenario_from_config({"vehicle": {"speed": float(v)},
                                  "road": ({"kind": "iso8608", "class": "C", "seed": i}
                                           if road else {"kind": "smooth"}),
                                  "tmd": {"devices": PAPER_TMD_DEVICES}})
            for i in range(seeds) for v in speeds]


def lane_run(g_max: int, fused: bool = False):
    """A stand-in for rough.superpose that steps each speed's seeds as lanes."""
    def run(*args):
        order, starts = plan_groups(args, g_max)
        lay, modes, w = args[0], args[8], args[10]
        lane_superpose(order, starts, *args[:10], w, lanes(lay, modes.lam.shape[1], g_max),
                       fused)
    return run


def check(scenarios, g_max: int) -> None:
    """The lanes' outputs array_equal to rough.superpose's (the generic path); with
    plain trackers, the fused lanes' to the per-field lanes'."""
    results = []
    for run in ((lane_run(g_max), lane_run(g_max, True)) if PLAIN else (None, lane_run(g_max))):
        with mock.patch.object(unrolled, "BATCH", 10**9):
            if run is None:
                res = run_batch(scenarios, vehicle_window="crossing")
            else:
                with mock.patch.object(rough, "superpose", run):
                    res = run_batch(scenarios, vehicle_window="crossing")
        results.append(res)
    ref, new = results
    for name in ref.peaks:
        assert np.array_equal(ref.peaks[name], new.peaks[name], equal_nan=True), name
    assert np.array_equal(ref.final_state, new.final_state)
    print(f"lanes of {g_max}: {len(ref.peaks)} peak arrays and the final states array_equal "
          f"to {'the per-field lanes (plain trackers)' if PLAIN else 'rough.superpose'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=int, default=10)
    parser.add_argument("--seeds", type=int, default=64)
    parser.add_argument("--lanes", type=int, nargs="+", default=[1, 16, 64])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    speeds = np.linspace(20.0, 100.0, args.speeds)
    rough_batch = batch(speeds, args.seeds)
    smooth = batch(np.linspace(20.0, 100.0, 50), 1, road=False)
    check(rough_batch[: 3 * args.speeds], max(args.lanes))
    check(rough_batch, max(args.lanes))

    def generic():
        with mock.patch.object(unrolled, "BATCH", 10**9):
            run_batch(rough_batch, vehicle_window="crossing")

    def fixed():
        with mock.patch.object(rough, "superpose", lambda *a: None), \
                mock.patch.object(unrolled, "BATCH", 10**9):
            run_batch(rough_batch, vehicle_window="crossing")

    runs = {"smooth, crossing (50 speeds)": lambda: run_batch(smooth, vehicle_window="crossing"),
            "rough, generic superpose": generic,
            "rough, unrolled superpose": lambda: run_batch(rough_batch,
                                                           vehicle_window="crossing"),
            "rough, before any road sample": fixed}
    for g in args.lanes:
        def with_lanes(g=g):
            with mock.patch.object(rough, "superpose", lane_run(g)), \
                    mock.patch.object(unrolled, "BATCH", 10**9):
                run_batch(rough_batch, vehicle_window="crossing")
        runs[f"rough, lanes of {g}"] = with_lanes
        if PLAIN:
            def fused(g=g):
                with mock.patch.object(rough, "superpose", lane_run(g, True)), \
                        mock.patch.object(unrolled, "BATCH", 10**9):
                    run_batch(rough_batch, vehicle_window="crossing")
            runs[f"rough, fused lanes of {g}"] = fused
    size = {name: len(rough_batch) for name in runs}
    size["smooth, crossing (50 speeds)"] = len(smooth)
    for run in runs.values():
        run()  # compile, build the tables
    times = {name: [] for name in runs}
    for _ in range(args.repeat):  # interleaved
        for name, run in runs.items():
            times[name].append(best_of(run, 1) / size[name])
    base = min(times["smooth, crossing (50 speeds)"])
    print(f"run_batch per scenario, paper's case with TMDs, class C, default band, "
          f"{args.speeds} speeds x {args.seeds} seeds, output.vehicle_window=crossing, "
          f"interleaved, best of {args.repeat}{', lane trackers plain' if PLAIN else ''}:")
    for name, values in times.items():
        print(f"  {name:32s} {min(values) * 1e3:8.3f} ms  {min(values) / base:6.2f}x smooth")


if __name__ == "__main__":
    main()
