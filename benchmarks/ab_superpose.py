"""Paired A/B of the superposition's fine grid (vbi.engine.rough.superpose): this
checkout's against other versions of vbi/engine/rough.py, on the same inputs.

    git show aaae01d:vbi/engine/rough.py > /tmp/rough_aaae01d.py
    python benchmarks/ab_superpose.py /tmp/rough_aaae01d.py [more variants] [--pairs 40]

The inputs are those of bench_road.py --engine's default band (the paper's case with TMDs,
50 speeds 20..100 m/s, class C, seeds 0..24 in turn), prepared once by this checkout
(rough.superpose_inputs). Each pair times every version's superpose on the whole fine grid
and on the span alone (the free phase cut), back to back; printed: the median over pairs of
each version's ratio to this checkout's (whole, span, free phase = whole - span) and the
best times per scenario. A whole-engine run (bench_road.py --engine) cannot resolve a 10 %
change on a shared machine; the pairing can. A variant must take the same arguments (it
builds its own scratch). The first call of each variant compiles it (about a minute).

One core: set NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 to be sure.
"""

from __future__ import annotations

import argparse
import importlib.util
import time
from pathlib import Path

import numpy as np

from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.engine import rough


def _load(path: Path, tag: int):
    """A version of vbi/engine/rough.py as its own module."""
    spec = importlib.util.spec_from_file_location(f"rough_variant_{tag}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _inputs():
    """superpose's arguments for the whole fine grid and for the span alone."""
    scenarios = [scenario_from_config({"vehicle": {"speed": float(v)},
                                       "road": {"kind": "iso8608", "class": "C", "seed": i % 25},
                                       "tmd": {"devices": PAPER_TMD_DEVICES}})
                 for i, v in enumerate(np.linspace(20.0, 100.0, 50))]
    _, _, args = rough.superpose_inputs(scenarios)
    fine = args[5]
    span = fine._replace(n_total=fine.to_exit.copy())
    return len(scenarios), args, (*args[:5], span, *args[6:])


def _timed(module, args) -> float:
    """One call of module.superpose on fresh outputs and its own scratch [s]."""
    outputs = rough.Outputs(*(a.copy() for a in args[9]))
    call = (*args[:9], outputs, module.scratch(args[0], args[10].qr.shape[0]))
    t0 = time.perf_counter()
    module.superpose(*call)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("variants", nargs="+", type=Path, help="versions of vbi/engine/rough.py")
    parser.add_argument("--pairs", type=int, default=40)
    options = parser.parse_args()
    nb, whole, span = _inputs()
    versions = {"this checkout": rough}
    versions.update({str(p): _load(p, i) for i, p in enumerate(options.variants)})
    for name, module in versions.items():
        print(f"{name}: first call {_timed(module, whole):.1f} s", flush=True)
    times = {name: ([], []) for name in versions}
    for _ in range(options.pairs):
        for name, module in versions.items():
            times[name][0].append(_timed(module, whole))
            times[name][1].append(_timed(module, span))
    base_whole, base_span = (np.array(t) for t in times["this checkout"])
    print(f"{options.pairs} pairs, per scenario ({nb} scenarios), median ratio to this checkout:")
    for name, (w, s) in times.items():
        w, s = np.array(w), np.array(s)
        free = np.median((w - s) / (base_whole - base_span))
        print(f"  {name:30s} whole {np.median(w / base_whole):.3f}  span "
              f"{np.median(s / base_span):.3f}  free {free:.3f}  | best whole "
              f"{w.min() / nb * 1e3:.3f} ms, span {s.min() / nb * 1e3:.3f} ms")


if __name__ == "__main__":
    main()
