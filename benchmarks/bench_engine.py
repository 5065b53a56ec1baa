"""Engine throughput: scenarios/s of the batched RK4 kernel against a fair per-scenario
baseline measured in the same run, and how the cost grows with the mode count and the
batch size.

The baseline (``vbi.engine.phase_rhs``): one scipy ``solve_ivp`` (RK45) per scenario on a
plain vectorised numpy right-hand side whose matrices are built once per phase, peaks
from its dense output sampled at 2,000 /s (vectorised). Its tolerance is the loosest rtol
of a sweep whose peaks are at least as accurate as the engine's, both measured against
a tight DOP853 (rtol 1e-10) on the same sample: 48 speeds of the engine's grid, the
middle one of each of 48 equal strata (:func:`stratified`), whose mean crossing time the
run prints beside the grid's. Engine and baseline take turns, best of N for both.

    python benchmarks/bench_engine.py            # full (a few minutes)
    python benchmarks/bench_engine.py --quick    # smaller grid, fewer repeats
    git archive 24874fb | tar -x -C /tmp/vbi_main   # a baseline tree (e.g. main before a change)
    python benchmarks/bench_engine.py --baseline /tmp/vbi_main   # throughput ratio to it

``--baseline DIR`` measures the engine's throughput only, this tree against the tree at
DIR, in one run: each measurement is a fresh process importing vbi from its tree
(``--measure ROOT``), the two trees alternate for ``--rounds`` rounds, each reports its best
of 3 batches, and the ratio of the best rates is quoted (contention on a shared machine
hits both); rates in CPU time (one thread, what contention changes least) and wall time. Two cases: the paper case (RK4 kernel, 2 modes, the paper's TMDs, 2,000
speeds over 10-200 m/s) and HSLM-A1 on the 20 m railway deck of docs/railway.md (the exact
moving-force solver, 3 modes, 400 speeds over 40-116.7 m/s), both through ``run_batch``.

One core: numba's kernel is serial; set NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 to be sure.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]
if "--measure" in sys.argv:  # import vbi from the tree being measured, not this one
    sys.path.insert(0, sys.argv[sys.argv.index("--measure") + 1])

from _timing import machine  # noqa: E402

from vbi.config import PAPER_TMD_DEVICES, scenario_from_config  # noqa: E402
from vbi.engine import run_batch  # noqa: E402
from vbi.engine.phase_rhs import solve_peaks  # noqa: E402
from vbi.engine.reference import reference_solve  # noqa: E402

SAMPLE_SIZE = 48
RTOL_SWEEP = (1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 5e-6, 3e-6, 2e-6, 1e-6, 1e-7)
ATOL = 1e-12
PEAKS = ("midspan_disp_max", "midspan_acc_max", "body_disp_max", "body_acc_max",
         "suspension_stroke_max")


def paper_scenarios(speeds, n_modes=2):
    return [
        scenario_from_config({"bridge": {"n_modes": n_modes}, "vehicle": {"speed": float(v)},
                              "tmd": {"devices": PAPER_TMD_DEVICES}})
        for v in speeds
    ]


def elapsed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def best_rate(fn, count, repeat=3):
    """Best-of-`repeat` scenarios per second of fn() processing `count` scenarios."""
    return count / min(elapsed(fn) for _ in range(repeat))


def stratified(speeds: np.ndarray, count: int) -> np.ndarray:
    """The middle speed of each of ``count`` equal strata of the sorted ``speeds``: a
    sample that weights slow and fast crossings as the grid does (a crossing's cost grows
    as 1/v; a seeded random draw of 48 of the 4,000 speeds, used until 2026-12-24, had a
    mean crossing time 17 % above the grid's, which flattered the engine's ratio)."""
    ordered = np.sort(np.asarray(speeds, dtype=float))
    edges = np.linspace(0, ordered.size, count + 1)
    return ordered[((edges[:-1] + edges[1:]) / 2).astype(int)]


def baseline_loop(scenarios, rtol):
    """The fair baseline: one RK45 solve_ivp per scenario; its peaks, one dict each."""
    return [solve_peaks(s, method="RK45", rtol=rtol, atol=ATOL)[0] for s in scenarios]


def max_error(peaks, ref) -> float:
    """Largest relative error over PEAKS and the scenarios; peaks as a list of dicts or a
    dict of arrays."""
    worst = 0.0
    for key in PEAKS:
        want = np.array([r[key] for r in ref])
        got = (np.array([p[key] for p in peaks]) if isinstance(peaks, list)
               else np.asarray(peaks[key]))
        worst = max(worst, float(np.max(np.abs(got / want - 1))))
    return worst


def fair_ratio(quick: bool) -> None:
    speeds = np.linspace(10.0, 200.0, 1000 if quick else 4000)
    repeat = 2 if quick else 3
    run_batch(paper_scenarios(speeds[:2]))  # compile / load the numba cache
    batch = paper_scenarios(speeds)
    sample_speeds = stratified(speeds, SAMPLE_SIZE)
    sample = paper_scenarios(sample_speeds)

    ref = [solve_peaks(s, rtol=1e-10, atol=1e-15)[0] for s in sample]
    engine_err = max_error(run_batch(sample).peaks, ref)
    print("## Paper case (2 modes, 3 TMDs, passive), one core")
    length = batch[0].bridge.length + batch[0].vehicle.length
    print(f"sample: {SAMPLE_SIZE} speeds of the engine's grid of {len(speeds)} over 10-200 "
          f"m/s, the middle one of each of {SAMPLE_SIZE} equal strata; mean crossing time "
          f"{np.mean(length / sample_speeds):.3f} s against the grid's "
          f"{np.mean(length / speeds):.3f} s:")
    print("   " + " ".join(f"{v:.1f}" for v in sample_speeds))
    print(f"accuracy = max rel. error of {', '.join(PEAKS)} on the sample vs DOP853 rtol 1e-10")
    print(f"engine (default step)         : {engine_err:.1e}")
    chosen = None
    for rtol in RTOL_SWEEP:
        err = max_error(baseline_loop(sample, rtol), ref)
        mark = ""
        if chosen is None and err <= engine_err:
            chosen, mark = (rtol, err), "  <- loosest at least as accurate as the engine"
        print(f"baseline RK45 rtol {rtol:7.0e}    : {err:.1e}{mark}")
    if chosen is None:
        chosen = (RTOL_SWEEP[-1], max_error(baseline_loop(sample, RTOL_SWEEP[-1]), ref))
        print("(no swept rtol reached the engine's accuracy: the tightest is used)")
    rtol, base_err = chosen

    engine_t, base_t = [], []
    for _ in range(repeat):  # interleaved: contention on a shared machine hits both
        engine_t.append(elapsed(lambda: run_batch(batch)))
        base_t.append(elapsed(lambda: baseline_loop(sample, rtol)))
    engine_rate = len(batch) / min(engine_t)
    base_rate = len(sample) / min(base_t)
    print(f"engine             : {engine_rate:10.0f} scenarios/s (batch of the {len(batch)} "
          f"grid speeds, best of {repeat})")
    print(f"baseline RK45 loop : {base_rate:10.2f} scenarios/s ({len(sample)} sampled speeds, "
          f"rtol {rtol:.0e}, atol {ATOL:.0e}, best of {repeat})")
    print(f"ratio              : {engine_rate / base_rate:10.0f} x   (accuracy: engine "
          f"{engine_err:.1e}, baseline {base_err:.1e})")
    print("history (not comparable): 669x against reference_rhs, which rebuilt the matrices "
          "per call, at rtol 1e-8, 12 even speeds timed once (docs/engine.md)")


#: the railway case of --baseline (docs/railway.md): HSLM-A1 on a 20 m deck, 3 modes
RAIL_BRIDGE = {"length": 20.0, "youngs_modulus": 2.4e10, "second_moment": 1.0,
               "mass_per_length": 15000.0, "damping": None, "damping_ratio": 0.01,
               "n_modes": 3}


def case_scenarios(case: str, count: int):
    """The scenarios of one --baseline case, built with the API both trees share."""
    if case == "paper":
        return paper_scenarios(np.linspace(10.0, 200.0, count))
    import yaml

    root = Path(sys.modules["vbi"].__file__).resolve().parent
    train = yaml.safe_load((root / "conf" / "vehicle" / "hslm_a1.yaml").read_text())
    return [scenario_from_config({"bridge": RAIL_BRIDGE, "vehicle": {**train, "speed": float(v)}})
            for v in np.linspace(40.0, 116.7, count)]


def measure(case: str, count: int, repeat: int = 3) -> dict[str, float]:
    """Best-of-``repeat`` scenarios/s of one case through run_batch (after a warm-up), in
    wall time and in the process's CPU time (one thread: what contention changes least)."""
    scenarios = case_scenarios(case, count)
    run_batch(scenarios[:4])  # compile (or load the cache)
    best = {"wall": np.inf, "cpu": np.inf}
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        run_batch(scenarios)
        best["wall"] = min(best["wall"], time.perf_counter() - w0)
        best["cpu"] = min(best["cpu"], time.process_time() - c0)
    return {k: count / v for k, v in best.items()}


def _child(root: str, case: str, count: int) -> dict[str, float]:
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, __file__, "--measure", root, "--case", case,
                          "--count", str(count)], capture_output=True, text=True,
                         check=True, env=env, cwd=root)
    return json.loads(out.stdout.strip().splitlines()[-1])


def compare(baseline: str, rounds: int) -> None:
    """This tree's throughput over the baseline tree's, per case, interleaved."""
    cases = {"paper": 2000, "hslm_a1": 400}
    for case in cases:  # compile both trees' kernels outside the timing
        for root in (baseline, str(HERE)):
            _child(root, case, 4)
    print(f"load average before: {os.getloadavg()[0]:.1f}")
    for case, count in cases.items():
        rates: dict[str, list[dict[str, float]]] = {"baseline": [], "this tree": []}
        for _ in range(rounds):
            rates["baseline"].append(_child(baseline, case, count))
            rates["this tree"].append(_child(str(HERE), case, count))
        print(f"\n## {case}: {count} scenarios per batch, best of 3 batches per process, "
              f"{rounds} rounds (scenarios/s)")
        print("| tree | best, CPU time | best, wall | all rounds, CPU time |")
        print("|---|---|---|---|")
        best = {}
        for k, v in rates.items():
            best[k] = {c: max(r[c] for r in v) for c in ("cpu", "wall")}
            print(f"| {k} | {best[k]['cpu']:.0f} | {best[k]['wall']:.0f} | "
                  f"{', '.join(str(round(r['cpu'])) for r in v)} |")
        print(f"this tree / baseline: {best['this tree']['cpu'] / best['baseline']['cpu']:.3f} "
              f"(CPU time), {best['this tree']['wall'] / best['baseline']['wall']:.3f} (wall)")
    print(f"load average after: {os.getloadavg()[0]:.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--baseline", help="root of a baseline tree (holds vbi/): the "
                        "throughput ratio only")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--measure", help=argparse.SUPPRESS)
    parser.add_argument("--case", default="paper", help=argparse.SUPPRESS)
    parser.add_argument("--count", type=int, default=2000, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        print(json.dumps(measure(args.case, args.count)))
        return
    print(machine())
    if args.baseline:
        compare(args.baseline, args.rounds)
        return
    fair_ratio(args.quick)

    print("\n## Accuracy at the default step vs DOP853 (7 speeds over 10-200 m/s)")
    for label, devices in (("no TMD", []), ("paper TMDs", PAPER_TMD_DEVICES)):
        sc = [scenario_from_config({"vehicle": {"speed": float(v)}, "tmd": {"devices": devices}})
              for v in np.linspace(10.0, 200.0, 4 if args.quick else 7)]
        got = run_batch(sc).peaks
        refs = [reference_solve(s, samples_per_second=4000).peaks for s in sc]
        for kind, names in (("displacement", ("midspan_disp_max", "body_disp_max",
                                              "suspension_stroke_max")),
                            ("acceleration", ("midspan_acc_max", "body_acc_max"))):
            err = max(np.max(np.abs(got[k] / np.array([r[k] for r in refs]) - 1)) for k in names)
            print(f"{label:10s} {kind} peaks: max rel. error {err:.1e}")

    print("\n## Mode count (batch 200 speeds over 10-200 m/s)")
    base = None
    for n in (2, 8, 32):
        sc = paper_scenarios(np.linspace(10.0, 200.0, 200), n_modes=n)
        run_batch(sc[:1])
        rate = best_rate(lambda sc=sc: run_batch(sc), len(sc), repeat=2)
        base = base or rate
        print(f"n_modes={n:3d}: {rate:10.1f} scenarios/s   cost x{base / rate:8.1f} vs 2 modes")

    # every row runs the same 1,000 speeds, in batches of its size (until 2026-12-24 the
    # batch of 1 was the 10 m/s crossing alone, the slowest of the grid)
    grid = paper_scenarios(np.linspace(10.0, 200.0, 1000))
    print(f"\n## Batch size (paper case, the same {len(grid)} speeds over 10-200 m/s in "
          "batches of each size)")
    base = None
    for size in (1, 10, 1000):
        parts = [grid[i:i + size] for i in range(0, len(grid), size)]

        def every(parts=parts):
            for part in parts:
                run_batch(part)
        rate = best_rate(every, len(grid), repeat=2)
        base = base or rate
        print(f"batch={size:5d}: {rate:10.0f} scenarios/s   x{rate / base:6.1f} vs batch 1")


if __name__ == "__main__":
    main()
