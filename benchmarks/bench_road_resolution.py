"""What an ISO 8608 road's resolution (``road.points_per_wavelength``) buys and costs.

For each resolution: the peaks of a Monte Carlo batch (``--speeds`` speeds 20-100 m/s x
``--seeds`` class C seeds, the paper's car with its TMDs or ``--no-tmd`` without, the
default band) against the same batch on a table of ``--reference`` points a shortest
wavelength (each peak's worst relative error, the median of its magnitude, its signed
median and how often it is below the reference), and the cost of the
bench_lanes batch (10 speeds x 64 seeds, as lanes) per scenario against a smooth batch of as
many scenarios, interleaved with it in one run (one resolution at a time, so that its 64
roads' tables stay cached, as a Monte Carlo sweep's do), best of ``--repeat``.

    python benchmarks/bench_road_resolution.py                    # 6, 8, 11.3, 12, 16 points
    python benchmarks/bench_road_resolution.py --no-tmd --window run
    python benchmarks/bench_road_resolution.py --no-cost --points 8 12

One core: set NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 to be sure.
"""

from __future__ import annotations

import argparse

import numpy as np
from _timing import best_of, machine
from bench_lanes import batch

from vbi.engine import run_batch
from vbi.road import ISO8608_BAND, iso_table_size

#: the peaks compared (relative errors of each scenario's peak)
NAMES = ("body_acc_max", "midspan_acc_max", "suspension_stroke_max", "body_acc_rms",
         "body_disp_max", "midspan_disp_max")


def peaks(points, speeds, seeds, tmd, window) -> dict[str, np.ndarray]:
    """The Monte Carlo batch's peaks on tables of ``points`` a shortest wavelength."""
    return run_batch(batch(speeds, seeds, tmd=tmd, points=points), vehicle_window=window).peaks


def errors(got, ref) -> dict[str, tuple[float, ...]]:
    """(worst, median of the magnitude, signed median, fraction below) of each peak's
    relative error in ``got`` against ``ref``."""
    out = {}
    for name in NAMES:
        e = (got[name] - ref[name]) / np.abs(ref[name])
        out[name] = (float(np.abs(e).max()), float(np.median(np.abs(e))), float(np.median(e)),
                     float(np.mean(e < 0)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=float, nargs="+", default=[6, 8, 11.3, 12, 16])
    parser.add_argument("--reference", type=float, default=32.0)
    parser.add_argument("--speeds", type=int, default=10)
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--window", choices=["crossing", "run"], default="run")
    parser.add_argument("--no-tmd", action="store_true")
    parser.add_argument("--no-cost", action="store_true")
    args = parser.parse_args()
    print(machine())
    tmd, window = not args.no_tmd, args.window
    upper = ISO8608_BAND[1]
    speeds = np.linspace(20.0, 100.0, args.speeds)
    car = "the paper's car with its TMDs" if tmd else "the quarter car without TMDs"
    print(f"peaks against {args.reference:g} points a wavelength "
          f"({iso_table_size(upper, args.reference)} a table), {car}, class C, "
          f"{args.speeds} speeds x {args.seeds} seeds, output.vehicle_window={window}:")
    ref = peaks(args.reference, speeds, args.seeds, tmd, window)
    for p in args.points:
        found = errors(peaks(p, speeds, args.seeds, tmd, window), ref)
        text = "; ".join(f"{n} {w * 100:.3f} % (median {m * 100:.4f} %, signed {sm * 100:+.4f} "
                         f"%, low in {low:.0%})" for n, (w, m, sm, low) in found.items())
        print(f"  {p:5g} points ({iso_table_size(upper, p):6d}): {text}", flush=True)
    if args.no_cost:
        return
    lane_speeds = np.linspace(20.0, 100.0, 10)
    smooth = batch(np.linspace(20.0, 100.0, 640), 1, road=False, tmd=tmd)
    print(f"run_batch per scenario, 10 speeds x 64 seeds against 640 smooth speeds, {car}, "
          f"output.vehicle_window={window}, interleaved with the smooth batch resolution by "
          f"resolution (64 roads at a time: their tables stay in vbi.road.TABLE_CACHE), best "
          f"of {args.repeat}:")
    for p in args.points:
        rough = batch(lane_speeds, 64, tmd=tmd, points=p)
        runs = {"smooth": smooth, "rough": rough}
        for scenarios in runs.values():
            run_batch(scenarios, vehicle_window=window)  # compile, build the tables
        times = {name: [] for name in runs}
        for _ in range(args.repeat):  # interleaved
            for name, scenarios in runs.items():
                times[name].append(best_of(
                    lambda s=scenarios: run_batch(s, vehicle_window=window), 1) / len(scenarios))
        base, cost = min(times["smooth"]), min(times["rough"])
        print(f"  {p:5g} points, lanes of 64  {cost * 1e3:7.3f} ms against {base * 1e3:7.3f} ms "
              f"smooth: {cost / base:5.2f}x", flush=True)


if __name__ == "__main__":
    main()
