"""Cost of the fuzzy law, like for like: scikit-fuzzy against the tabulated surface.

Run: ``.venv/bin/python benchmarks/bench_fuzzy_compute.py [--quick]``. Prints

* scalar against scalar (one point per call): ``ControlSystemSimulation.compute()``,
  ``FuzzySurface.evaluate`` from Python, and ``surface_lookup`` inside compiled code (one
  call per point, as the engine makes it);
* batch against batch (per point): ``compute()`` on numpy arrays (scikit-fuzzy's own
  batching), ``mamdani_surface`` and ``FuzzySurface.evaluate`` on 1e5 points (numpy),
  a compiled loop of ``surface_lookup`` over the same points;
* one scenario at the engine's own step (paper case, 90 m/s, fuzzy on the suspension):
  the engine's whole run, against the same number of scalar ``compute()`` calls as the
  run makes law evaluations in its RK4 stages (counted from its steps; the peak search's
  few extra evaluations are left out), both timed (``--quick``: 300 calls, scaled);
* ``tabulate`` (one-off build of the default table) and the bilinear table's max error
  against the Mamdani surface at 1e6 random points.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from _timing import best_of
from numba import njit
from skfuzzy import control as ctrl

from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.control.fuzzy import (
    FuzzyMembership,
    build_control_system,
    mamdani_surface,
    surface_max_slopes,
    tabulate,
)
from vbi.engine import run_batch
from vbi.engine.assemble import choose_steps
from vbi.engine.kernel import surface_lookup

warnings.filterwarnings("ignore", "Passing more than 2 positional", DeprecationWarning)


@njit(cache=True)
def compiled_lookups(table, e, de):
    """The engine's lookup, one point per call, inside compiled code."""
    acc = 0.0
    for k in range(e.size):
        acc += surface_lookup(table, e[k], de[k])
    return acc


def per_call(fn, calls: int, repeat: int = 3) -> float:
    """Best of ``repeat`` loops of ``calls`` calls of ``fn``, per call [s]. Every row is
    timed over loops of about a second or more, so that on a loaded machine each sees the
    load alike (until 2026-12-24 the 12 us and 0.7 ms rows took the best of single calls,
    which escape the load, against loops of seconds that do not)."""
    def loop() -> None:
        for _ in range(calls):
            fn()
    return best_of(loop, repeat) / calls


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    m = FuzzyMembership()
    rng = np.random.default_rng(0)

    sim = ctrl.ControlSystemSimulation(build_control_system(m), cache=False)
    n_calls = 300
    e_s, de_s = rng.uniform(-1, 1, n_calls), rng.uniform(-1, 1, n_calls)

    def scalar_loop() -> None:
        for a, b in zip(e_s, de_s, strict=True):
            sim.input["error"] = float(a)
            sim.input["rate"] = float(b)
            sim.compute()

    t_scalar = best_of(scalar_loop, 3) / n_calls

    n_arr = 2000
    e_a, de_a = rng.uniform(-1, 1, n_arr), rng.uniform(-1, 1, n_arr)
    sim_b = ctrl.ControlSystemSimulation(build_control_system(m, include_unused=False))

    def array_call() -> None:
        sim_b.input["error"] = e_a
        sim_b.input["rate"] = de_a
        sim_b.compute()

    t_array = best_of(array_call, 3) / n_arr

    n_v = 100_000
    e_v, de_v = rng.uniform(-1, 1, n_v), rng.uniform(-1, 1, n_v)
    t_mamdani = best_of(lambda: mamdani_surface(m, e_v, de_v), 3) / n_v

    tabulate.cache_clear()
    t0 = time.perf_counter()
    surface = tabulate(m)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    tabulate(m)
    t_cached = time.perf_counter() - t0
    t_lookup = per_call(lambda: surface.evaluate(e_v, de_v), 50) / n_v
    t_one = per_call(lambda: surface.evaluate(0.123, -0.456), 100_000)

    n_chk = 1_000_000
    e_c, de_c = rng.uniform(-1, 1, n_chk), rng.uniform(-1, 1, n_chk)
    err = np.abs(surface.evaluate(e_c, de_c) - mamdani_surface(m, e_c, de_c))
    out_range = float(surface.table.max() - surface.table.min())
    s_e, s_r = surface_max_slopes(surface)

    compiled_lookups(surface.table, e_v[:10], de_v[:10])  # compile
    t_compiled = per_call(lambda: compiled_lookups(surface.table, e_v, de_v), 1000) / n_v

    # one scenario at the engine's own step
    scenario = scenario_from_config({"controller": {"kind": "fuzzy"}, "vehicle": {"speed": 90.0},
                                     "tmd": {"devices": PAPER_TMD_DEVICES}})
    run_batch([scenario])
    t_engine = per_call(lambda: run_batch([scenario]), 50)
    st = choose_steps([scenario])
    n_law = int(4 * (st.n_on[0] + st.n_free[0] * st.n_sub[0]))
    n_run = 300 if args.quick else n_law
    pts = rng.uniform(-1, 1, size=(n_run, 2))

    def law_calls() -> None:
        for a, b in pts:
            sim.input["error"] = float(a)
            sim.input["rate"] = float(b)
            sim.compute()

    t0 = time.perf_counter()
    law_calls()
    t_skf_run = (time.perf_counter() - t0) * n_law / n_run

    n_e, n_r = surface.table.shape
    print(
        f"table {n_e} x {n_r} ({surface.table.nbytes / 1e6:.1f} MB), output range {out_range:.4f}"
    )
    print("## scalar vs scalar (one point per call)")
    print(f"skfuzzy compute()                     : {t_scalar * 1e6:11.1f} us / call")
    print(f"FuzzySurface.evaluate (Python, numpy) : {t_one * 1e6:11.2f} us / call   "
          f"({t_scalar / t_one:.0f}x cheaper)")
    print(f"surface_lookup in compiled code       : {t_compiled * 1e9:11.1f} ns / call   "
          f"({t_scalar / t_compiled:.2g}x cheaper)")
    print("## batch vs batch (per point)")
    print(f"skfuzzy compute(), array inputs       : {t_array * 1e6:11.2f} us / point ({n_arr} points)")
    print(f"mamdani_surface (numpy, 1e5 points)   : {t_mamdani * 1e6:11.2f} us / point")
    print(f"FuzzySurface.evaluate, 1e5 points     : {t_lookup * 1e9:11.1f} ns / point   "
          f"({t_array / t_lookup:.0f}x cheaper than compute() on arrays)")
    print(f"surface_lookup loop, 1e5 points       : {t_compiled * 1e9:11.1f} ns / point   "
          f"({t_array / t_compiled:.0f}x)")
    print("## one scenario at the engine's step (fuzzy suspension, 90 m/s, paper TMDs)")
    print(f"engine run                            : {t_engine * 1e3:11.2f} ms "
          f"({int(st.n_on[0])} crossing steps, {int(st.n_free[0])} free steps x {int(st.n_sub[0])} "
          f"body sub-steps)")
    print(f"{n_law} scalar compute() calls          : {t_skf_run:11.2f} s "
          f"({'300 timed, scaled' if args.quick else 'all timed'}; "
          f"{t_skf_run / t_engine:.2g}x the engine's whole run)")
    print(f"tabulate() build / cached call        : {t_build:9.2f} s / {t_cached * 1e6:.1f} us")
    print(
        f"bilinear vs Mamdani, 1e6 points       : max {err.max():.2e} "
        f"({100 * err.max() / out_range:.3f} % of range), rms {np.sqrt(np.mean(err**2)):.1e}"
    )
    print(f"max slopes (normalised)               : dS/de {s_e:.3f}, dS/dde {s_r:.3f}")


if __name__ == "__main__":
    main()
