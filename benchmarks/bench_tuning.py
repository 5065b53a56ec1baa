"""The CPU model numba tunes for (vbi.jit_target): smooth and rough batches under numba's
own model of the host (``VBI_CPU_TUNING=native``) and under vbi's choice, in one run.

Each measurement is a fresh process (numba's model is process-wide), the two models
alternate for ``--rounds`` rounds, each process reports its best of ``--repeat`` calls of
``run_batch`` per batch; the table gives each model's range over the rounds and the ratio
of the two models' best times. Batches: the paper's car on smooth roads (640 speeds
20-100 m/s with its TMDs, under the run's window and the crossing's; 1,000 speeds 10-200
m/s; 640 speeds without TMDs) and a rough Monte Carlo batch run as lanes (10 speeds x 64
class C seeds, the run's window). On a host that vbi does not retune both arms are the
same model.

    python benchmarks/bench_tuning.py [--rounds 4] [--repeat 10]

Each model compiles into numba's cache once (minutes) on its first round.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def measure(repeat: int) -> dict:
    """ms per scenario of each batch in this process (best of ``repeat``)."""
    sys.path.insert(0, HERE)
    from _timing import best_of
    from bench_lanes import batch

    from vbi import jit_target
    from vbi.engine import run_batch

    speeds = np.linspace(20.0, 100.0, 640)
    cases = {
        "smooth, 640 speeds, TMDs, run window": (batch(speeds, 1, road=False), "run"),
        "smooth, 640 speeds, TMDs, crossing window": (batch(speeds, 1, road=False), "crossing"),
        "smooth, 1000 speeds 10-200 m/s, TMDs": (batch(np.linspace(10.0, 200.0, 1000), 1,
                                                       road=False), "run"),
        "smooth, 640 speeds, no TMD": (batch(speeds, 1, road=False, tmd=False), "run"),
        "rough lanes, 10 speeds x 64 seeds, TMDs": (batch(np.linspace(20.0, 100.0, 10), 64),
                                                    "run"),
    }
    out = {"model": jit_target.tuned_for()}
    for name, (scenarios, window) in cases.items():
        run_batch(scenarios, vehicle_window=window)  # compile or load, build the tables
        best = best_of(lambda s=scenarios, w=window: run_batch(s, vehicle_window=w), repeat)
        out[name] = best / len(scenarios) * 1e3
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--measure", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        print(json.dumps(measure(args.repeat)))
        return
    from _timing import machine

    print(machine())
    arms = {"numba's own": {"VBI_CPU_TUNING": "native"}, "vbi's choice": {}}
    runs: dict[str, list[dict]] = {arm: [] for arm in arms}
    for _ in range(args.rounds):
        for arm, extra in arms.items():
            env = {k: v for k, v in os.environ.items() if k != "VBI_CPU_TUNING"}
            env.update(extra, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1")
            done = subprocess.run([sys.executable, __file__, "--measure", "--repeat",
                                   str(args.repeat)], env=env, capture_output=True,
                                  text=True, check=True)
            runs[arm].append(json.loads(done.stdout.strip().splitlines()[-1]))
    own, chosen = runs["numba's own"], runs["vbi's choice"]
    print(f"run_batch per scenario [ms], {args.rounds} alternated rounds, best of "
          f"{args.repeat} a process: numba's own model {own[0]['model']}, vbi's choice "
          f"{chosen[0]['model']}")
    for name in own[0]:
        if name == "model":
            continue
        a = [r[name] for r in own]
        b = [r[name] for r in chosen]
        print(f"  {name:42s} {min(a):.4f}-{max(a):.4f}  {min(b):.4f}-{max(b):.4f}  "
              f"ratio {min(b) / min(a):.2f}")


if __name__ == "__main__":
    main()
