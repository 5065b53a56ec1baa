"""Engine throughput: scenarios/s of the batched RK4 kernel against a plain per-scenario
scipy solve_ivp loop (RK45, rtol 1e-8) measured in the same run, and how the cost grows
with the mode count and the batch size.

    python benchmarks/bench_engine.py            # full (about a minute)
    python benchmarks/bench_engine.py --quick    # smaller subsets

One core: numba's kernel is serial; set NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 to be sure.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.integrate import solve_ivp

from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.engine import run_batch
from vbi.engine.reference import reference_rhs, reference_solve


def paper_scenarios(speeds, n_modes=2):
    return [
        scenario_from_config({"bridge": {"n_modes": n_modes}, "vehicle": {"speed": float(v)},
                              "tmd": {"devices": PAPER_TMD_DEVICES}})
        for v in speeds
    ]


def best_rate(fn, count, repeat=3):
    """Best-of-`repeat` scenarios per second of fn() processing `count` scenarios."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return count / best


def solve_ivp_loop(scenarios):
    """The plain baseline: one RK45 solve per scenario of the reference path's equations,
    peaks from the dense output."""
    out = []
    for s in scenarios:
        br = s.bridge
        n = br.n_modes
        phi_mid = br.mode_shapes(br.length / 2)
        peak = 0.0
        state = np.zeros(2 * (n + 1 + len(s.tmds)) + 1)
        t0 = 0.0
        for on, dur in ((True, s.crossing_time), (False, s.free_vibration_time)):
            rhs, _ = reference_rhs(s, on)
            sol = solve_ivp(rhs, (t0, t0 + dur), state, method="RK45", rtol=1e-8, atol=1e-12,
                            dense_output=True)
            tt = np.linspace(t0, t0 + dur, 2000)
            peak = max(peak, float(np.abs(phi_mid @ sol.sol(tt)[:n]).max()))
            state = sol.y[:, -1]
            t0 += dur
        out.append(peak)
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    n_big = 1000 if args.quick else 4000
    n_ivp = 4 if args.quick else 12
    speeds = np.linspace(10.0, 200.0, n_big)
    run_batch(paper_scenarios(speeds[:2]))  # compile / load the numba cache

    batch = paper_scenarios(speeds)
    engine_rate = best_rate(lambda: run_batch(batch), len(batch))
    subset = paper_scenarios(np.linspace(10.0, 200.0, n_ivp))
    ivp_rate = best_rate(lambda: solve_ivp_loop(subset), len(subset), repeat=1)
    # accuracy of the baseline and the engine against the tight reference, same subset
    ivp_peaks = solve_ivp_loop(subset[:3])
    eng_peaks = run_batch(subset[:3]).peaks["midspan_disp_max"]
    ref = np.array([reference_solve(s).peaks["midspan_disp_max"] for s in subset[:3]])
    print("## Paper case (2 modes, 3 TMDs, passive), speeds 10-200 m/s, one core")
    print(f"engine            : {engine_rate:10.0f} scenarios/s (batch {len(batch)})")
    print(f"solve_ivp RK45 loop: {ivp_rate:10.2f} scenarios/s ({len(subset)} scenarios)")
    print(f"ratio             : {engine_rate / ivp_rate:10.0f} x")
    print(f"max rel. error of midspan_disp_max vs DOP853 rtol 1e-11: engine "
          f"{np.max(np.abs(eng_peaks / ref - 1)):.1e}, solve_ivp loop {np.max(np.abs(ivp_peaks / ref - 1)):.1e}")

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
        sc = paper_scenarios(np.linspace(10.0, 200.0, 200 if n < 32 else 40), n_modes=n)
        run_batch(sc[:1])
        rate = best_rate(lambda sc=sc: run_batch(sc), len(sc), repeat=2)
        base = base or rate
        print(f"n_modes={n:3d}: {rate:10.1f} scenarios/s   cost x{base / rate:8.1f} vs 2 modes")

    print("\n## Batch size (paper case)")
    base = None
    for size in (1, 10, 1000):
        sc = paper_scenarios(np.linspace(10.0, 200.0, size))
        reps = max(1, 1000 // size)
        def many(sc=sc, reps=reps):
            for _ in range(reps):
                run_batch(sc)
        rate = best_rate(many, size * reps)
        base = base or rate
        print(f"batch={size:5d}: {rate:10.0f} scenarios/s   x{rate / base:6.1f} vs batch 1")


if __name__ == "__main__":
    main()
