"""Cost of one scikit-fuzzy ``compute()`` versus one lookup in the tabulated surface.

Run: ``.venv/bin/python benchmarks/bench_fuzzy_compute.py``. Prints per-point costs of

* ``ControlSystemSimulation.compute()`` with scalar inputs (one call per controller step),
* the same with numpy array inputs (scikit-fuzzy's own batching),
* ``mamdani_surface`` (vectorised numpy Mamdani) per point,
* ``tabulate`` (one-off build of the default table),
* ``FuzzySurface.evaluate`` per point, vectorised over 1e5 points,

and the bilinear table's max error against the Mamdani surface at 1e6 random points.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from skfuzzy import control as ctrl

from vbi.control.fuzzy import (
    FuzzyMembership,
    build_control_system,
    mamdani_surface,
    surface_max_slopes,
    tabulate,
)

warnings.filterwarnings("ignore", "Passing more than 2 positional", DeprecationWarning)


def best_of(fn, repeat: int = 5) -> float:
    """Best wall time of ``repeat`` calls of ``fn``, seconds."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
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
    t_lookup = best_of(lambda: surface.evaluate(e_v, de_v), 20) / n_v
    t_one = best_of(lambda: surface.evaluate(0.123, -0.456), 2000)

    n_chk = 1_000_000
    e_c, de_c = rng.uniform(-1, 1, n_chk), rng.uniform(-1, 1, n_chk)
    err = np.abs(surface.evaluate(e_c, de_c) - mamdani_surface(m, e_c, de_c))
    out_range = float(surface.table.max() - surface.table.min())
    s_e, s_r = surface_max_slopes(surface)

    n_e, n_r = surface.table.shape
    print(
        f"table {n_e} x {n_r} ({surface.table.nbytes / 1e6:.1f} MB), output range {out_range:.4f}"
    )
    print(f"skfuzzy compute(), scalar inputs      : {t_scalar * 1e3:9.3f} ms / call")
    print(f"skfuzzy compute(), array inputs       : {t_array * 1e6:9.1f} us / point")
    print(f"mamdani_surface (numpy, 1e5 points)   : {t_mamdani * 1e6:9.2f} us / point")
    print(f"tabulate() build / cached call        : {t_build:9.2f} s / {t_cached * 1e6:.1f} us")
    print(f"FuzzySurface.evaluate, 1e5 points     : {t_lookup * 1e9:9.1f} ns / point")
    print(f"FuzzySurface.evaluate, one scalar call: {t_one * 1e6:9.2f} us / call")
    print(f"speed-up, scalar compute vs lookup    : {t_scalar / t_lookup:9.3g} x")
    print(
        f"bilinear vs Mamdani, 1e6 points       : max {err.max():.2e} "
        f"({100 * err.max() / out_range:.3f} % of range), rms {np.sqrt(np.mean(err**2)):.1e}"
    )
    print(f"max slopes (normalised)               : dS/de {s_e:.3f}, dS/dde {s_r:.3f}")


if __name__ == "__main__":
    main()
