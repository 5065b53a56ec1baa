"""HSLM-A envelope of one 20 m railway bridge through the exact moving-force solver, against
a plain per-scenario scipy solve_ivp loop on the same model, measured in the same run.

    python benchmarks/bench_trains.py            # full: 10 trains x 400 speeds, 48-scenario baseline
    python benchmarks/bench_trains.py --quick    # 10 trains x 40 speeds, 12-scenario baseline
    python benchmarks/bench_trains.py --sweep    # also the README's vbi-sweep command, end to end
    python benchmarks/bench_trains.py --modes    # only: mode scaling through output.acceleration_band

Bridge: simply supported, L = 20 m, EI = 2.4e10 N m^2, mu = 15 t/m: f_1 = 4.97 Hz, inside
EN 1991-2 Figure 6.10's band for 20 m (80/L = 4.0 Hz to 94.76 L^-0.748 = 10.1 Hz), as a
prestressed-concrete single-track deck (E = 35 GPa, I = 0.69 m^4); zeta = 1 % (EN 1991-2
Table 6.6, prestressed concrete, L >= 20 m); 3 modes. Speeds 40 .. 116.7 m/s (1.2 x a
350 km/h line), free vibration 1/f_1 after the last axle.

Baseline: one RK45 solve_ivp per scenario of M y'' + C y' + K y = f(t) (numpy right-hand
side, matrices built once), split at every axle entry and exit, peaks from its dense output
on a grid 4x finer than vbi's output step, the same two outputs (mid-span displacement and
acceleration peaks). Accuracies are the largest relative error of the displacement and
acceleration peaks over the baseline's sample against vbi at 640 samples per period (whose
state is exact: tests/test_moving_force.py checks it against DOP853 to 1e-12). Matched
accuracy (issue 16): the baseline's rtol is the loosest of 1e-5 ... 1e-9 whose peak errors
(both), on the first scenarios of the sample, are within vbi's accuracy, its larger peak
error (``--rtol`` fixes it). vbi
runs at the sweep's default, 30 samples per period (``solver.steps_per_period``). One core
for both; on a shared machine the ratio, not the rate, is the figure (both are best-of-N,
interleaved).
"""

from __future__ import annotations

import argparse
import itertools
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import yaml
from scipy.integrate import solve_ivp

from vbi.engine.moving_force import (
    default_band,
    grouped_arguments,
    output_step,
    run_force_trains,
)

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "vbi" / "conf" / "vehicle"
SPAN, EI, MU, ZETA, N_MODES = 20.0, 2.4e10, 15000.0, 0.01, 3
SAMPLES = 30.0  # the sweep's default solver.steps_per_period
RTOLS = (1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
#: the README's command (docs/railway.md), store path appended
SWEEP = ["sweep.axes.vehicle.option=[" + ",".join(f"hslm_a{k}" for k in range(1, 11)) + "]",
         "sweep.axes.vehicle.speed=linspace(40,116.7,400)", "sweep.axes.bridge.n_modes=[3]",
         "sweep.axes.tmd=[none]", "sweep.axes.controller=[passive]", "bridge.length=20",
         "bridge.youngs_modulus=2.4e10", "bridge.second_moment=1.0",
         "bridge.mass_per_length=15000", "bridge.damping=null", "bridge.damping_ratio=0.01"]


def trains():
    out = []
    for k in range(1, 11):
        axles = yaml.safe_load((CONF / f"hslm_a{k}.yaml").read_text())["axles"]
        out.append((np.array([a["offset"] for a in axles]), np.array([a["load"] for a in axles])))
    return out


def frequency_1():
    return (np.pi / SPAN) ** 2 * np.sqrt(EI / MU) / (2 * np.pi)


def envelope_inputs(speeds, n_modes=N_MODES):
    """run_force_trains keywords for every (train, speed): trains padded with load 0."""
    tr = trains()
    width = max(o.size for o, _ in tr)
    offs = np.zeros((len(tr), width))
    loads = np.zeros((len(tr), width))
    for i, (o, p) in enumerate(tr):
        offs[i, :o.size], loads[i, :p.size] = o, p
    nt, ns = len(tr), len(speeds)
    nb = nt * ns
    return {
        "length": np.full(nb, SPAN), "flexural_rigidity": np.full(nb, EI),
        "mass_per_length": np.full(nb, MU), "damping_ratio": np.full((nb, n_modes), ZETA),
        "speed": np.tile(speeds, nt), "axle_offset": np.repeat(offs, ns, axis=0),
        "axle_load": np.repeat(loads, ns, axis=0), "tmd_span_fraction": np.zeros((nb, 0)),
        "tmd_mass": np.zeros((nb, 0)), "tmd_stiffness": np.zeros((nb, 0)),
        "tmd_damping": np.zeros((nb, 0)), "points": np.array([0.5]),
        "free_vibration": np.full(nb, 1.0 / frequency_1()),
    }


def solve(kw, **extra):
    """run_force_trains on the flat columns ``kw`` (see envelope_inputs)."""
    return run_force_trains(**grouped_arguments({**kw, **extra}))


def subset(kw, rows):
    return {k: (v if k == "points" else v[rows]) for k, v in kw.items()}


def baseline(kw, rtol):
    """Plain per-scenario solve_ivp loop; returns (disp_max, acc_max) at mid-span."""
    n = kw["damping_ratio"].shape[1]
    j = np.arange(1, n + 1)
    omega = (j * np.pi / SPAN) ** 2 * np.sqrt(EI / MU)
    modal = MU * SPAN / 2
    inv_m = np.eye(n) / modal
    stiff = np.diag(modal * omega**2)
    damp = np.diag(2 * ZETA * modal * omega)
    phi_mid = np.sin(j * np.pi / 2)
    f1 = frequency_1()
    grid = output_step(default_band(np.array([f1])), np.array([n]), kw["speed"], SPAN,
                       SAMPLES) / 4
    disp, acc = np.zeros(len(kw["speed"])), np.zeros(len(kw["speed"]))
    for b, v in enumerate(kw["speed"]):
        on_span = kw["axle_load"][b] > 0
        off, load = kw["axle_offset"][b][on_span], kw["axle_load"][b][on_span]

        def force(t, off=off, load=load, v=v):
            x = v * t - off
            live = (x >= 0.0) & (x <= SPAN)
            return -(load[live] @ np.sin(np.pi * np.outer(x[live], j) / SPAN))

        def forces(tt, off=off, load=load, v=v):  # (T, n), vectorised over the samples
            x = v * tt[:, None] - off[None, :]
            live = (x >= 0.0) & (x <= SPAN)
            return -np.einsum("ta,taj->tj", load * live,
                              np.sin(np.pi * x[:, :, None] * j / SPAN))

        def rhs(t, y, force=force):
            return np.concatenate([y[n:], inv_m @ (force(t) - damp @ y[n:] - stiff @ y[:n])])

        end = (off[-1] + SPAN) / v + kw["free_vibration"][b]
        cuts = np.unique(np.concatenate([[0.0, end], off / v, (off + SPAN) / v]))
        y = np.zeros(2 * n)
        for a, c in itertools.pairwise(cuts[cuts <= end]):
            sol = solve_ivp(rhs, (a, c), y, method="RK45", rtol=rtol, atol=1e-12,
                            dense_output=True)
            tt = np.linspace(a, c, max(int(np.ceil((c - a) / grid[b])), 2) + 1)
            ys = sol.sol(tt)
            disp[b] = max(disp[b], np.abs(phi_mid @ ys[:n]).max())
            a_modal = (forces(tt) - ys[n:].T @ damp - ys[:n].T @ stiff) @ inv_m
            acc[b] = max(acc[b], np.abs(a_modal @ phi_mid).max())
            y = sol.y[:, -1]
    return disp, acc


def _half(args):
    """One worker's half of the envelope (a fresh process: imports and kernel cache load)."""
    speeds, part = args
    kw = envelope_inputs(speeds)
    rows = np.arange(kw["speed"].size)[part::2]
    return solve(subset(kw, rows), samples_per_period=SAMPLES)["deck_acc_max"].max()


def two_process_envelope(speeds):
    """Wall time of the envelope split over two fresh worker processes, start included."""
    t0 = time.perf_counter()
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        peak = max(pool.map(_half, [(speeds, 0), (speeds, 1)]))
    return time.perf_counter() - t0, peak


def sweep_end_to_end(repeat):
    """Best wall time [s] of the README's vbi-sweep command (a fresh process each time:
    imports, plan, a 2-worker LocalCluster, the store), with the load average around it."""
    exe = Path(sys.executable).with_name("vbi-sweep")
    best, loads = np.inf, []
    for _ in range(repeat):
        where = tempfile.mkdtemp(prefix="bench_trains_")
        try:
            loads.append(os.getloadavg()[0])
            t0 = time.perf_counter()
            subprocess.run([str(exe), *SWEEP, f"store.path={where}/hslm.zarr",
                            "sweep.progress=false"], check=True, cwd=ROOT,
                           stdout=subprocess.DEVNULL)
            best = min(best, time.perf_counter() - t0)
            loads.append(os.getloadavg()[0])
        finally:
            shutil.rmtree(where, ignore_errors=True)
    return best, min(loads), max(loads)


def matched_rtol(sample, ref, target, count=4):
    """The loosest RTOLS entry whose baseline peak errors (disp and acc) on the first
    ``count`` scenarios are both within ``target``, vbi's accuracy (its larger peak error);
    the tightest if none is."""
    rows = slice(0, count)
    part = subset(sample, rows)
    for rtol in RTOLS:
        disp, acc = baseline(part, rtol)
        e = (np.abs(disp / ref["deck_disp_max"][rows, 0] - 1).max(),
             np.abs(acc / ref["deck_acc_max"][rows, 0] - 1).max())
        if max(e) <= target:
            return rtol
    return RTOLS[-1]


def best_time(fn, repeat, clock=time.perf_counter):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = clock()
        out = fn()
        best = min(best, clock() - t0)
    return best, out


#: speeds per train of the mode-scaling run, per band: every mode at 32 modes samples
#: for f_32 = 5.1 kHz (about 1.5 million output steps a scenario), hence fewer there
SCALING_SPEEDS = {"en1990": 40, None: 2}


def mode_scaling_through_the_key(repeat=3, counts=(2, 32)):
    """Cost of the ten HSLM-A trains x SCALING_SPEEDS speeds at each mode count, per
    ``output.acceleration_band`` (en1990 and every mode), through the sweep's own path: the
    plan of a config carrying the key (``vbi.sweep.build_plan``), its grid's scenarios, and
    the runner's call ``run_batch(..., acceleration_band=<the key>)`` (as
    ``vbi.sweep.runner.chunk_arrays`` makes it), timed without building the scenarios.
    Interleaved over the mode counts, best of ``repeat``, wall and CPU time."""
    from vbi.engine import run_batch
    from vbi.sweep import build_plan
    from vbi.sweep.plan import file_option_loader

    trains_ = [f"hslm_a{k}" for k in range(1, 11)]
    batches = {}
    for band, n_speeds in SCALING_SPEEDS.items():
        speeds = [float(v) for v in np.linspace(40.0, 1.2 * 350 / 3.6, n_speeds)]
        for n in counts:
            config = {"bridge": {"length": SPAN, "youngs_modulus": EI, "second_moment": 1.0,
                                 "mass_per_length": MU, "damping": None,
                                 "damping_ratio": ZETA, "n_modes": n},
                      "output": {"acceleration_band": band},
                      "sweep": {"axes": {"vehicle": {"option": trains_, "speed": speeds}},
                                "progress": False}}
            grid = build_plan(config, file_option_loader()).grid
            key = grid.base["output"]["acceleration_band"]
            groups = [grid.scenarios(grid.chunk_region(c)) for c in range(grid.n_chunks)]
            for group in groups:
                run_batch(group[:1], acceleration_band=key)  # compile / load the cache
            batches[band, n] = (groups, key)
    best = {k: [np.inf, np.inf] for k in batches}
    for _ in range(repeat):  # interleaved: a slow spell of a shared machine hits all
        for k, (groups, key) in batches.items():
            for i, clock in enumerate((time.perf_counter, time.process_time)):
                t0 = clock()
                for group in groups:
                    run_batch(group, acceleration_band=key)
                best[k][i] = min(best[k][i], clock() - t0)
    for band, n_speeds in SCALING_SPEEDS.items():
        nb = len(trains_) * n_speeds
        for i, what in enumerate(("wall", "CPU")):
            base = best[band, counts[0]][i]
            print(f"mode scaling through output.acceleration_band={band or 'null'} "
                  f"({nb} scenarios, run_batch per sweep chunk, best of {repeat}, {what}): "
                  + ", ".join(f"{n} modes {best[band, n][i]:.3f} s = "
                              f"{best[band, n][i] / base:.2f}x" for n in counts))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--rtol", type=float, default=None,
                        help="baseline RK45 rtol (default: matched to vbi's accuracy)")
    parser.add_argument("--sweep", action="store_true",
                        help="also time the README's vbi-sweep command end to end")
    parser.add_argument("--modes", action="store_true", help="only the mode scaling "
                        "through the output.acceleration_band key (2 and 32 modes)")
    args = parser.parse_args()
    if args.modes:
        mode_scaling_through_the_key()
        return
    n_speeds, n_sample, repeat = (40, 12, 2) if args.quick else (400, 48, 3)
    speeds = np.linspace(40.0, 1.2 * 350 / 3.6, n_speeds)
    kw = envelope_inputs(speeds)
    nb = kw["speed"].size
    print(f"HSLM-A envelope: 10 trains x {n_speeds} speeds = {nb} scenarios, {N_MODES} modes, "
          f"L = {SPAN} m, f1 = {frequency_1():.3f} Hz, zeta = {ZETA}")
    solve(subset(kw, slice(0, 2)))  # compile / load the kernel cache
    rng = np.random.default_rng(20261216)
    rows = np.sort(rng.choice(nb, size=n_sample, replace=False))
    sample = subset(kw, rows)
    ref = solve(sample, samples_per_period=640.0)

    def err(res, key):
        return float(np.abs(res / ref[key][:, 0] - 1).max())

    def vbi_run(kw):
        return solve(kw, samples_per_period=SAMPLES)

    mine = vbi_run(sample)
    target = (err(mine["deck_disp_max"][:, 0], "deck_disp_max"),
              err(mine["deck_acc_max"][:, 0], "deck_acc_max"))
    rtol = args.rtol if args.rtol is not None else matched_rtol(sample, ref, max(target))
    if args.rtol is None:
        print(f"baseline rtol matched to vbi's accuracy (peak errors disp {target[0]:.1e}, "
              f"acc {target[1]:.1e}: {max(target):.1e}): {rtol:g}")
    t_vbi, t_base, t_env, t_cpu = np.inf, np.inf, np.inf, np.inf
    for _ in range(repeat):  # interleaved, best of `repeat`
        t, mine = best_time(lambda: vbi_run(sample), 1)
        t_vbi = min(t_vbi, t)
        t, base = best_time(lambda: baseline(sample, rtol), 1)
        t_base = min(t_base, t)
        t, env = best_time(lambda: vbi_run(kw), 1)
        t_env = min(t_env, t)
        t_cpu = min(t_cpu, best_time(lambda: vbi_run(kw), 1, time.process_time)[0])

    e_mine = (err(mine["deck_disp_max"][:, 0], "deck_disp_max"),
              err(mine["deck_acc_max"][:, 0], "deck_acc_max"))
    e_base = (err(base[0], "deck_disp_max"), err(base[1], "deck_acc_max"))
    print(f"sample: {n_sample} scenarios (seed 20261216), best of {repeat}, interleaved")
    print(f"  vbi exact recurrence ({SAMPLES:g} samples/period): {t_vbi:.4f} s "
          f"({n_sample / t_vbi:,.0f} scenarios/s); peak errors disp {e_mine[0]:.1e}, "
          f"acc {e_mine[1]:.1e}")
    print(f"  solve_ivp RK45 loop (rtol {rtol:g}, atol 1e-12, dense output on a 4x finer "
          f"grid): {t_base:.3f} s ({n_sample / t_base:,.2f} scenarios/s); peak errors disp "
          f"{e_base[0]:.1e}, acc {e_base[1]:.1e}")
    print(f"  ratio: {t_base / t_vbi:,.0f}x")
    print(f"envelope: {nb} scenarios in {t_env:.3f} s wall on one core ({nb / t_env:,.0f} "
          f"scenarios/s); {t_cpu:.3f} s of CPU time")
    worst = env["deck_acc_max"][:, 0].reshape(10, n_speeds)
    k, i = np.unravel_index(np.argmax(worst), worst.shape)
    print(f"  max mid-span acceleration {worst[k, i]:.2f} m/s^2 (HSLM-A{k + 1} at "
          f"{speeds[i]:.2f} m/s); max displacement "
          f"{env['deck_disp_max'].max() * 1e3:.2f} mm")
    wall, _ = two_process_envelope(speeds)
    print(f"  the same envelope on 2 fresh processes (half each, start and cache load "
          f"included): {wall:.2f} s")
    if args.sweep:
        t_sweep, lo, hi = sweep_end_to_end(repeat)
        loop = t_base / n_sample * nb  # the whole envelope at the baseline's rate, one core
        print(f"vbi-sweep, the README's command end to end (fresh process, 2-worker "
              f"LocalCluster, store written), best of {repeat}: {t_sweep:.2f} s "
              f"(load average {lo:.1f} to {hi:.1f}); the solve_ivp loop over the {nb} "
              f"scenarios on one core: {loop:,.0f} s, {loop / t_sweep:,.0f}x the sweep "
              f"({loop / (2 * t_sweep):,.0f}x per core)")
    # mode-count scaling on a slice of the envelope: accelerations in the EN 1990 band
    # (modes above it still in the state and the displacements), and over every mode
    cols = slice(0, n_speeds, max(n_speeds // 40, 1))
    for band, counts in (("en1990", (2, 8, 32)), (None, (2, 4, 8))):
        per = {}
        for n in counts:
            kw_n = envelope_inputs(speeds[cols], n_modes=n)
            solve(subset(kw_n, slice(0, 1)))
            per[n] = [best_time(lambda kw_n=kw_n, band=band: solve(
                kw_n, samples_per_period=SAMPLES, max_frequency=band), repeat, clock)[0]
                for clock in (time.perf_counter, time.process_time)]
        for i, what in enumerate(("wall", "CPU")):
            print(f"mode scaling, accelerations over {band or 'every mode'} "
                  f"({kw_n['speed'].size} scenarios, {what} time): "
                  + ", ".join(f"{n} modes {per[n][i] / per[2][i]:.2f}x" for n in per)
                  + (" (target: 32 modes <= 20x 2 modes)" if band else ""))


if __name__ == "__main__":
    main()
