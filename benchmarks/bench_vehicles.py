"""Generic-vehicle engine: paper-case throughput against a baseline tree (e.g. main before
the vehicle rewrite), measured interleaved in one run, and the mode-count scaling of a
sprung two-axle vehicle.

    git archive main vbi conf | tar -x -C /tmp/vbi_main      # the baseline tree
    python benchmarks/bench_vehicles.py --baseline /tmp/vbi_main
    python benchmarks/bench_vehicles.py --scaling            # half car, 2..32 modes

Each measurement runs in its own process (``--measure ROOT``) that imports vbi from ROOT,
compiles, then reports the best of 3 timed batches of 2,000 paper-case scenarios (speeds
10-200 m/s, the paper's TMDs, passive); baseline and candidate alternate, and the ratio of
their best rates is quoted, so that load from other users of the machine cancels.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def measure(root: str, count: int, repeat: int = 3) -> float:
    """Best-of-``repeat`` scenarios/s of the paper case with vbi imported from ``root``."""
    sys.path.insert(0, root)
    import numpy as np

    from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
    from vbi.engine import run_batch

    scenarios = [scenario_from_config({"vehicle": {"speed": float(v)},
                                       "tmd": {"devices": PAPER_TMD_DEVICES}})
                 for v in np.linspace(10.0, 200.0, count)]
    run_batch(scenarios[:4])  # compile (or load the cache)
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        run_batch(scenarios)
        best = min(best, time.perf_counter() - t0)
    return count / best


def _child(root: str, count: int) -> float:
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, __file__, "--measure", root, "--count", str(count)],
                         capture_output=True, text=True, check=True, env=env, cwd=root)
    return float(json.loads(out.stdout.strip().splitlines()[-1])["rate"])


def compare(baseline: str, rounds: int, count: int) -> None:
    rates: dict[str, list[float]] = {"baseline": [], "this tree": []}
    for _ in range(rounds):
        rates["baseline"].append(_child(baseline, count))
        rates["this tree"].append(_child(str(HERE), count))
    best = {k: max(v) for k, v in rates.items()}
    print("| tree | best scenarios/s | all rounds |")
    print("|---|---|---|")
    for k, v in rates.items():
        print(f"| {k} | {best[k]:.0f} | {', '.join(f'{r:.0f}' for r in v)} |")
    print(f"\nthis tree / baseline: {best['this tree'] / best['baseline']:.3f}")


def scaling(modes: tuple[int, ...] = (2, 4, 8, 16, 32), count: int = 100) -> None:
    """Cost per scenario of the half car (conf/vehicle/half_car.yaml) on the paper's
    bridge against the mode count, and the crossing step that bounds it: ``count`` speeds
    in one batch (until 2026-12-24 10, whose batch set-up, about 2.4 ms a call, weighed on
    the 2-mode cost and so compressed the ratios)."""
    import numpy as np
    import yaml

    from vbi.config import scenario_from_config
    from vbi.engine import run_batch
    from vbi.engine.assemble import choose_steps

    vehicle = yaml.safe_load((HERE / "vbi" / "conf" / "vehicle" / "half_car.yaml").read_text())
    base = None
    print("| modes | crossing step [ms] | steps | s per scenario | cost vs 2 modes |")
    print("|---|---|---|---|---|")
    for n in modes:
        scenarios = [scenario_from_config({"bridge": {"n_modes": n},
                                           "vehicle": {**vehicle, "speed": float(v)}})
                     for v in np.linspace(10.0, 40.0, count)]
        run_batch(scenarios[:2])
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            run_batch(scenarios)
            best = min(best, time.perf_counter() - t0)
        st = choose_steps(scenarios)
        per = best / count
        base = base or per
        print(f"| {n} | {1e3 * st.dt_on.mean():.3g} | {(st.n_on + st.n_free).mean():.0f} | "
              f"{per:.3g} | {per / base:.1f}x |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--baseline", help="root of the baseline tree (holds vbi/)")
    parser.add_argument("--measure", help=argparse.SUPPRESS)
    parser.add_argument("--count", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--scaling", action="store_true")
    args = parser.parse_args()
    if args.measure:
        print(json.dumps({"rate": measure(args.measure, args.count)}))
        return
    if args.baseline:
        compare(args.baseline, args.rounds, args.count)
    if args.scaling:
        scaling()


if __name__ == "__main__":
    main()
