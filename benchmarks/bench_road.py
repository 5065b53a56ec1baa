"""Road profile cost: building an ISO 8608 table (inverse FFT, per seed) and evaluating
r, r' by cubic Hermite interpolation (numba, per call) against a plain sum of cosines over
the same components (numpy, the direct form of the harmonic superposition); then the
vehicle alone on the road (vbi.engine.ride): the stationary start at the entry (over 25
roads back to back, as a batch) and the exact ride of the 100 m approach at one step per
table cell, against one smooth-road scenario of the paper's case in a batch of 200
(run_batch), all measured in the same run, interleaved, best of N.

    python benchmarks/bench_road.py            # default band [0.011, 2.83] cycle/m
    python benchmarks/bench_road.py --quick
    python benchmarks/bench_road.py --engine --modes 2 4 10   # the cost against the mode count
    python benchmarks/bench_road.py --engine --vehicle half_car
    python benchmarks/bench_road.py --engine --free-vibration 0   # the crossing alone

It first prints the on-span step multipliers (the road's rate joined to the accuracy
rates) and what the road needs in an RK4 step (sampled peaks against the exact ride).

One core: set NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 to be sure.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
from unittest import mock

import numba
import numpy as np
import yaml
from _timing import best_of, machine

from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.engine import lanes, rough, run_batch, unrolled
from vbi.engine.batch import run_kernel
from vbi.engine.ride import (
    ride,
    ride_propagator,
    ride_system,
    ride_table,
    road_tables,
    road_under_axles,
    stationary_state,
)
from vbi.road import ISO8608, ROAD_PERIOD, TABLE_CACHE, Smooth, hermite_many
from vbi.vehicle import Vehicle


def step_multipliers() -> None:
    """On-span RK4 steps if the road's fastest rate joins the accuracy rates (30 steps per
    period), against the smooth road's: the paper's case, class C."""
    from vbi.engine.assemble import _columns, _rates

    print("on-span steps, road rate joined / smooth (paper's case, class C):")
    for n_modes in (2, 10):
        for upper in (2.83, 0.5):
            row = []
            for v in (10.0, 30.0, 90.0, 200.0):
                s = scenario_from_config({"bridge": {"n_modes": n_modes},
                                          "vehicle": {"speed": v},
                                          "tmd": {"devices": PAPER_TMD_DEVICES}})
                smooth_rate = _rates(_columns([s]), True, True)[0]
                road_rate = ISO8608("C", 0, (0.011, upper)).rate(v)
                row.append(f"{v:g} m/s {max(1.0, road_rate / smooth_rate):6.1f}x")
            print(f"  {n_modes:2d} modes, band to {upper:4g} cycle/m: " + "  ".join(row))


def sampling_study(speed: float = 30.0, distance: float = 100.0) -> None:
    """What bounds the step when the road is in the RK4 step: the quarter car alone on a
    class C road (seed 1, default band), RK4 with the road at its stage times, against the
    exact ride (vbi.engine.ride at a quarter table cell); errors of the sampled peaks and
    the RMS of the body acceleration, and of the body displacement peak."""
    car = Vehicle.quarter_car(speed=speed)
    road = ISO8608("C", 1)
    system = ride_system(car.matrices)
    start = stationary_state(car.matrices, car.offsets, road, speed, 0.0)
    h = road.table().dx / speed / 4
    n = round(distance / speed / h)
    exact = ride(ride_propagator(system, h), road, speed, car.offsets, 0.0, n, start)

    def deriv(t, x):
        r, rate = road_under_axles(road, speed, car.offsets, speed * t)
        return system.a @ x + system.b_disp @ r + system.b_rate @ rate

    acc = np.array([deriv(i * h, x)[1] for i, x in enumerate(exact)])
    peak, rms, disp = np.abs(acc).max(), np.sqrt(np.mean(acc**2)), np.abs(exact[:, 0]).max()
    print(f"RK4 with the road in the step, quarter car at {speed:g} m/s over {distance:g} m, "
          f"class C (exact body acc peak {peak:.3f} m/s^2, RMS {rms:.3f}):")
    top = road.rate(speed)
    for spp in (30, 16, 8, 4, 2, 1):
        steps = int(np.ceil(distance / speed * spp * top / (2 * np.pi)))
        dt = distance / speed / steps
        x, got, sq, got_disp = start.copy(), 0.0, 0.0, 0.0
        for i in range(steps):
            t = i * dt
            k1 = deriv(t, x)
            k2 = deriv(t + dt / 2, x + dt / 2 * k1)
            k3 = deriv(t + dt / 2, x + dt / 2 * k2)
            k4 = deriv(t + dt, x + dt * k3)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            a = deriv(t + dt, x)[1]
            got, sq, got_disp = max(got, abs(a)), sq + a * a, max(got_disp, abs(x[0]))
        print(f"  {spp:3g} steps per period of 2 pi v n_upper ({steps:5d} steps): body acc peak "
              f"{got / peak - 1:+.4f}, RMS {np.sqrt(sq / steps) / rms - 1:+.4f}, body disp peak "
              f"{got_disp / disp - 1:+.1e}")


#: the vehicle files (vbi/conf/vehicle/<name>.yaml)
VEHICLES = Path(__file__).resolve().parents[1] / "vbi" / "conf" / "vehicle"

#: distinct roads per band in the engine benchmark: both bands' tables stay in the
#: process's cache (vbi.road.TABLE_CACHE), as a sweep's do when a worker's roads fit it
ENGINE_SEEDS = 25
#: the Monte Carlo row's batch, seeds x speeds: 500 scenarios (the unrolled path's
#: threshold) on the default band's ENGINE_SEEDS roads
MC_SEEDS, MC_SPEEDS = ENGINE_SEEDS, 20


def engine_ratio(quick: bool, n_modes: int = 2, vehicle: str = "quarter_car",
                 free_vibration: float | None = None) -> None:
    """Rough against smooth road per scenario through run_batch: the paper's case (TMDs,
    ``n_modes`` modes, ``vehicle`` from vbi/conf/vehicle, ``solver.free_vibration`` [s],
    None = one fundamental period as by default) at the same speeds, class C (seeds
    0..24 in turn), default band and band to 0.5 cycle/m; with the default band also the
    superposition without its fine grid (its fixed part), a Monte Carlo batch (MC_SEEDS
    seeds at each of MC_SPEEDS speeds, sharing per speed what does not depend on the road)
    and, for the quarter car, the cheapest sampling loop (:func:`sampling_floor`); with
    ``output.vehicle_window=crossing`` the default band's batch and the Monte Carlo batch
    (the deck alone after the exit; its seeds as lanes, vbi.engine.lanes, and on the
    scalar path); interleaved, best of N. Each row is divided by a smooth batch of as many
    scenarios under the same window (until 2026-12-24 the Monte Carlo rows were divided by
    the batch of 50 speeds, whose scenarios cost about 1.5 times those of a batch of 500)."""
    speeds = np.linspace(20.0, 100.0, 20 if quick else 50)
    repeat = 2 if quick else 3
    assert 2 * ENGINE_SEEDS <= TABLE_CACHE
    car = yaml.safe_load((VEHICLES / f"{vehicle}.yaml").read_text())
    solver = {"free_vibration": free_vibration}

    def batch(road, at=speeds):
        """The case at the speeds ``at``, the i-th on the road ``road(i)``."""
        return [scenario_from_config({"bridge": {"n_modes": n_modes},
                                      "vehicle": {**car, "speed": float(v)}, "road": road(i),
                                      "tmd": {"devices": PAPER_TMD_DEVICES}, "solver": solver})
                for i, v in enumerate(at)]

    cases = {
        "smooth": batch(lambda i: {"kind": "smooth"}),
        "C, band to 2.83": batch(lambda i: {"kind": "iso8608", "class": "C",
                                            "seed": i % ENGINE_SEEDS}),
        "C, band to 0.5": batch(lambda i: {"kind": "iso8608", "class": "C",
                                           "seed": i % ENGINE_SEEDS, "band": [0.011, 0.5]}),
    }
    runs = {name: (lambda s=scenarios: run_batch(s)) for name, scenarios in cases.items()}
    runs["smooth, crossing"] = lambda s=cases["smooth"]: run_batch(s, vehicle_window="crossing")
    # the Monte Carlo rows' baseline: a smooth batch of as many scenarios (distinct speeds),
    # since a smooth scenario's cost falls with its batch's size (its set-up is shared)
    mc_smooth = batch(lambda i: {"kind": "smooth"},
                      np.linspace(20.0, 100.0, MC_SPEEDS * MC_SEEDS))
    mc_base = f"smooth, {len(mc_smooth)} speeds"
    runs[mc_base] = lambda: run_batch(mc_smooth)
    runs[f"{mc_base}, crossing"] = lambda: run_batch(mc_smooth, vehicle_window="crossing")

    def fixed_part(s=cases["C, band to 2.83"]):
        with mock.patch.object(rough, "superpose", lambda *args: None):
            run_batch(s)

    def unrolled_path(s=cases["C, band to 2.83"]):
        with mock.patch.object(unrolled, "BATCH", 1):  # a sweep's chunks take it by size
            run_batch(s)

    runs["C, 2.83, unrolled"] = unrolled_path
    # a Monte Carlo batch: MC_SEEDS seeds at each of MC_SPEEDS speeds share per speed the
    # smooth run and the stationary starts' frequency response (a sweep's chunk of
    # 1000 speeds x 2 seeds shares them by two)
    monte_carlo = batch(lambda i: {"kind": "iso8608", "class": "C", "seed": i // MC_SPEEDS},
                        np.tile(np.linspace(20.0, 100.0, MC_SPEEDS), MC_SEEDS))
    runs[f"C, 2.83, {MC_SPEEDS} x {MC_SEEDS} seeds"] = lambda: run_batch(monte_carlo)
    # output.vehicle_window=crossing: after the exit the deck alone (no ride of the vehicle)
    runs["C, 2.83, crossing"] = lambda s=cases["C, band to 2.83"]: run_batch(
        s, vehicle_window="crossing")
    runs[f"C, 2.83, {MC_SPEEDS} x {MC_SEEDS}, crossing"] = lambda: run_batch(
        monte_carlo, vehicle_window="crossing")

    def monte_carlo_scalar():  # the same on the scalar path (unrolled), not as lanes
        with mock.patch.object(lanes, "MIN_LANES", 10**9), \
                mock.patch.object(lanes, "MIN_LANES_GENERIC", 10**9):
            run_batch(monte_carlo, vehicle_window="crossing")

    runs[f"C, 2.83, {MC_SPEEDS} x {MC_SEEDS}, crossing, scalar"] = monte_carlo_scalar

    def monte_carlo_fixed():  # the same without its fine grid: its part before any sample
        with mock.patch.object(rough, "superpose", lambda *args: None), \
                mock.patch.object(lanes, "MIN_LANES", 10**9), \
                mock.patch.object(lanes, "MIN_LANES_GENERIC", 10**9), \
                mock.patch.object(unrolled, "BATCH", 10**9):  # the generic path, mocked
            run_batch(monte_carlo, vehicle_window="crossing")

    runs[f"C, 2.83, {MC_SPEEDS} x {MC_SEEDS}, crossing, fixed"] = monte_carlo_fixed
    # the superposition with its fine grid free: what any path that keeps its smooth run
    # and its stationary starts costs before a single road sample
    runs["C, 2.83, no fine grid"] = fixed_part
    if vehicle == "quarter_car":  # the floor's loop is a 1-DOF car's
        runs["C, 2.83, sampling floor"] = sampling_floor(cases["C, band to 2.83"])
    if not quick:  # today's path for context: the road in the RK4 step (slow)
        runs["C, 2.83, road in RK4"] = lambda s=cases["C, band to 2.83"]: run_kernel(s)
    for scenarios in cases.values():
        run_batch(scenarios[:2])  # compile, build the tables
    unrolled_path()  # compile (or load) the unrolled layout
    run_kernel(cases["C, band to 2.83"][:1])
    times = {name: [] for name in runs}
    size = {name: len(speeds) for name in runs}
    size[f"C, 2.83, {MC_SPEEDS} x {MC_SEEDS} seeds"] = len(monte_carlo)
    size[f"C, 2.83, {MC_SPEEDS} x {MC_SEEDS}, crossing"] = len(monte_carlo)
    size[f"C, 2.83, {MC_SPEEDS} x {MC_SEEDS}, crossing, fixed"] = len(monte_carlo)
    size[f"C, 2.83, {MC_SPEEDS} x {MC_SEEDS}, crossing, scalar"] = len(monte_carlo)
    size[mc_base] = size[f"{mc_base}, crossing"] = len(mc_smooth)
    run_batch(monte_carlo)  # its roads' tables and components, cached like the others'
    for _ in range(repeat):  # interleaved
        for name, run in runs.items():
            times[name].append(best_of(run, 1) / size[name])
    free = "one fundamental period" if free_vibration is None else f"{free_vibration:g} s"
    print(f"run_batch per scenario, paper's case, {vehicle}, {n_modes} modes, "
          f"{len(speeds)} speeds 20..100 m/s, free phase {free}, "
          f"interleaved, best of {repeat}; each row against the smooth batch of its size "
          "and window:")
    for name, values in times.items():
        base = "smooth" if size[name] == len(speeds) else mc_base
        base += ", crossing" if "crossing" in name else ""
        print(f"  {name:35s} {min(values) * 1e3:8.3f} ms  {min(values) / min(times[base]):7.2f}x "
              f"{base}")


@numba.njit(cache=True)
def _ride_peaks(transition, hold, acc_row, acc_disp, acc_rate, values, slopes, speed, steps):
    """The cheapest sampled body-acceleration peak: a 1-DOF car (2 states, one axle) alone
    on the rigid road, one exact step per table node (no interpolation), one max."""
    peaks = np.zeros(steps.size)
    for b in range(steps.size):
        v = speed[b]
        x0 = 0.0
        x1 = 0.0
        peak = 0.0
        for k in range(steps[b]):
            r0, d0 = values[k], slopes[k] * v
            r1, d1 = values[k + 1], slopes[k + 1] * v
            y0 = (transition[b, 0, 0] * x0 + transition[b, 0, 1] * x1 + hold[b, 0, 0, 0] * r0
                  + hold[b, 1, 0, 0] * d0 + hold[b, 2, 0, 0] * r1 + hold[b, 3, 0, 0] * d1)
            y1 = (transition[b, 1, 0] * x0 + transition[b, 1, 1] * x1 + hold[b, 0, 1, 0] * r0
                  + hold[b, 1, 1, 0] * d0 + hold[b, 2, 1, 0] * r1 + hold[b, 3, 1, 0] * d1)
            x0 = y0
            x1 = y1
            acc = acc_row[b, 0] * x0 + acc_row[b, 1] * x1 + acc_disp[b] * r1 + acc_rate[b] * d1
            peak = max(peak, abs(acc))
        peaks[b] = peak
    return peaks


def sampling_floor(scenarios):
    """A timed call of :func:`_ride_peaks` over each scenario's fine grid (the span and the
    free phase, one step per road table cell), its propagators built beforehand: the least
    that sampling the road's content costs (no deck, no feedback, no smooth part, one
    tracker), against which the superposition's ~150-160 ns a fine step (benchmarks/ab_superpose.py)
    compares."""
    from vbi.engine.assemble import assemble
    from vbi.engine.rough import _propagator, fine_grid

    asm = assemble([replace(s, road=Smooth()) for s in scenarios], (0.5,))
    rows, values, slopes = road_tables([s.road for s in scenarios])
    steps = fine_grid(asm.steps, rows[:, 2], asm.car.speed)[2]
    first = int(rows[0, 4])
    length = int(steps.max()) + 2
    values = np.ascontiguousarray(values[first:first + length])
    slopes = np.ascontiguousarray(slopes[first:first + length])
    h = rows[:, 2] / asm.car.speed
    props = [_propagator(s.vehicle.matrices, float(hb)) for s, hb in zip(scenarios, h,
                                                                          strict=True)]
    transition, hold, a, b_disp, b_rate = (np.array([p[i] for p in props]) for i in range(5))
    args = (transition, hold, np.ascontiguousarray(a[:, 1, :]), b_disp[:, 1, 0].copy(),
            b_rate[:, 1, 0].copy(), values, slopes, asm.car.speed, steps.astype(np.int64))
    assert values.size > steps.max() + 1  # one table, no wrap
    _ride_peaks(*args)  # compile
    return lambda: _ride_peaks(*args)


def superposition_cases() -> list[tuple[str, object]]:
    """(label, scenario): the paper's bridge with TMDs, a 25 m 3-mode bridge, the stiff
    short bridge of the transmissibility test (harmonic road at resonance)."""
    iso = {"kind": "iso8608", "class": "C", "seed": 1, "approach": 20.0}
    car = Vehicle.quarter_car()
    omega_n = float(np.sqrt(car.stiffness / car.mass))
    return [
        ("paper 100 m + TMDs, 30 m/s, C     ", scenario_from_config({
            "vehicle": {"speed": 30.0}, "tmd": {"devices": PAPER_TMD_DEVICES}, "road": iso,
            "solver": {"free_vibration": 0.5}})),
        ("25 m, 3 modes, 30 m/s, C to 1     ", scenario_from_config({
            "bridge": {"length": 25.0, "youngs_modulus": 3.5e10, "second_moment": 1.3901,
                       "mass_per_length": 18358.0, "damping": None, "damping_ratio": 0.03,
                       "n_modes": 3},
            "vehicle": {"speed": 30.0}, "road": {**iso, "band": [0.011, 1.0]},
            "solver": {"free_vibration": 0.3}})),
        ("10 m 160 Hz, harmonic 10 m, r = 1 ", scenario_from_config({
            "bridge": {"length": 10.0, "second_moment": 10.0, "n_modes": 1},
            "vehicle": {"speed": omega_n * 10.0 / (2 * np.pi)},
            "road": {"kind": "harmonic", "amplitude": 0.005, "wavelength": 10.0,
                     "approach": 5.0},
            "solver": {"free_vibration": 1.0}})),
    ]


def accuracy() -> None:
    """The superposition (run_batch on a rough road, vbi.engine.rough) against the DOP853
    reference path on three cases: relative peak errors (the neglected deck feedback, the
    fine grid's sampling and the linear force hold together)."""
    from vbi.engine.reference import reference_solve

    names = ("midspan_disp_max", "midspan_acc_max", "body_disp_max", "body_acc_max",
             "suspension_stroke_max")
    print("run_batch (the superposition) and run_kernel (the road in the RK4 step) against "
          "DOP853 (rtol 1e-9, 4 kHz samples), peak / reference - 1:")
    print(" " * 38 + "".join(f"{n:>22s}" for n in names), flush=True)
    for label, s in superposition_cases():
        ref = reference_solve(s, samples_per_second=4000.0, rtol=1e-9, atol=1e-13).peaks
        for path, run in (("superposition", run_batch), ("road in RK4", run_kernel)):
            got = run([s]).peaks
            row = "".join(f"{got[n][0] / ref[n] - 1:+22.1e}" for n in names)
            print(f"  {label}{path:>14s}{row}", flush=True)


def active() -> None:
    """Active controllers on a rough road (the road in the RK4 step): their cost against
    their own smooth run (10 speeds 20..100 m/s, paper's case, class C, best of 3; the
    vehicle's window over the run and the crossing: output.vehicle_window), then the
    peaks against the DOP853 reference path with and without the approach the kernel now
    rides (25 m bridge, 2 modes, class C to 1 cycle/m, 60 m approach)."""
    from vbi.engine.reference import reference_solve

    speeds = np.linspace(20.0, 100.0, 10)
    for kind in ("fuzzy", "skyhook"):
        def batch(road, kind=kind):
            return [scenario_from_config({"vehicle": {"speed": float(v)}, "road": road(i),
                                          "controller": {"kind": kind}})
                    for i, v in enumerate(speeds)]

        smooth = batch(lambda i: {"kind": "smooth"})
        rough = batch(lambda i: {"kind": "iso8608", "class": "C", "seed": i})
        run_batch(smooth[:2])
        run_batch(rough[:2])
        for window in ("run", "crossing"):  # output.vehicle_window
            times = {"smooth": [], "rough": []}
            for _ in range(3):
                for name, scenarios in (("smooth", smooth), ("rough", rough)):
                    times[name].append(best_of(lambda s=scenarios, w=window: run_batch(
                        s, vehicle_window=w), 1) / len(speeds))
            print(f"{kind:8s} {window:8s} smooth {min(times['smooth']) * 1e3:7.3f} ms  rough "
                  f"{min(times['rough']) * 1e3:7.3f} ms  "
                  f"{min(times['rough']) / min(times['smooth']):6.1f}x", flush=True)
    names = ("midspan_acc_max", "body_disp_max", "body_acc_max", "actuator_force_max")
    print("kernel peak / reference - 1 (reference with the 60 m approach; in brackets "
          "the reference's own peak without it / with it - 1):")
    for kind, speed in (("skyhook", 15.0), ("fuzzy", 20.0)):
        def scenario(approach, kind=kind, speed=speed):
            return scenario_from_config({
                "bridge": {"length": 25.0, "n_modes": 2}, "vehicle": {"speed": speed},
                "road": {"kind": "iso8608", "class": "C", "seed": 3, "band": [0.011, 1.0],
                         "approach": approach},
                "controller": {"kind": kind}, "solver": {"free_vibration": 0.1}})
        refs = [reference_solve(scenario(a), samples_per_second=4000.0, rtol=1e-9,
                                atol=1e-13).peaks for a in (60.0, 0.0)]
        got = run_batch([scenario(60.0)]).peaks
        row = "".join(f"{n}: {float(got[n][0]) / float(refs[0][n]) - 1:+.1e} "
                      f"({float(refs[1][n]) / float(refs[0][n]) - 1:+.1e})  " for n in names)
        print(f"  {kind:8s} {speed:4.0f} m/s  {row}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--engine", action="store_true",
                        help="only the rough-against-smooth cost through run_batch")
    parser.add_argument("--accuracy", action="store_true",
                        help="only the superposition against the DOP853 reference")
    parser.add_argument("--modes", type=int, nargs="+", default=[2],
                        help="mode counts of the engine rows (default: 2, the paper's)")
    parser.add_argument("--vehicle", default="quarter_car",
                        help="the engine rows' vehicle, a file of vbi/conf/vehicle (half_car)")
    parser.add_argument("--active", action="store_true",
                        help="only active controllers: cost, and the approach's effect")
    parser.add_argument("--free-vibration", type=float, default=None,
                        help="solver.free_vibration [s] of the engine rows (default: one "
                             "fundamental period)")
    args = parser.parse_args()
    print(machine())
    if args.accuracy:
        accuracy()
        return
    if args.active:
        active()
        return
    for n_modes in args.modes:
        engine_ratio(args.quick, n_modes, args.vehicle, args.free_vibration)
    if args.engine:
        return
    step_multipliers()
    sampling_study()
    repeat = 3 if args.quick else 7
    road = ISO8608(road_class="C", seed=0)
    table = road.table()
    k, amplitude, phase = road.components()
    n_points = 20_000 if args.quick else 200_000
    x = np.random.default_rng(0).uniform(-100.0, 400.0, n_points)
    hermite_many(table.x0, table.dx, table.period, table.values, table.slopes, x[:10])  # compile
    xs = x[:200]  # the direct sum is K cosines per point: time it on fewer points

    def direct():
        arg = 2 * np.pi * np.outer(xs, k / ROAD_PERIOD) + phase
        return (amplitude * np.cos(arg)).sum(axis=1)

    speed = 30.0
    smooth = [scenario_from_config({"vehicle": {"speed": float(v)},
                                    "tmd": {"devices": PAPER_TMD_DEVICES}})
              for v in np.linspace(10.0, 200.0, 200)]
    run_batch(smooth[:2])  # compile / load the numba cache
    vm = smooth[0].vehicle.matrices
    offsets = smooth[0].vehicle.offsets
    prop = ride_propagator(ride_system(vm), table.dx / speed)
    n_approach = round(road.approach / table.dx)
    start = stationary_state(vm, offsets, road, speed, -road.approach)
    road_row, values, slopes = road_tables([road])

    def approach():
        return ride_table(prop.transition, prop.hold, start, road_row[0], values, slopes,
                          speed, offsets, -road.approach, prop.step, n_approach)

    approach()  # compile
    # at the entry, back to back over the engine benchmark's 25 roads, as a batch does
    start_roads = [ISO8608(road_class="C", seed=i) for i in range(ENGINE_SEEDS)]

    def starts():
        for r in start_roads:
            stationary_state(vm, offsets, r, speed, 0.0)

    starts()  # build the roads' components
    seeds = iter(range(10**6, 2 * 10**6))  # never built before in this run (the engine rows use 0..24)
    rows = {"table build (per seed)": [], "hermite eval (per point)": [],
            "cosine sum (per point)": [], "stationary start (per scenario)": [],
            "100 m approach ride (per scenario)": [],
            "smooth scenario, batch of 200 (per scenario)": []}
    for _ in range(repeat):  # interleaved
        rows["table build (per seed)"].append(
            best_of(lambda: ISO8608(road_class="C", seed=next(seeds)).table(), 1))
        rows["hermite eval (per point)"].append(best_of(lambda: hermite_many(
            table.x0, table.dx, table.period, table.values, table.slopes, x), 1) / x.size)
        rows["cosine sum (per point)"].append(best_of(direct, 1) / xs.size)
        rows["stationary start (per scenario)"].append(best_of(starts, 1) / len(start_roads))
        rows["100 m approach ride (per scenario)"].append(best_of(approach, 1))
        rows["smooth scenario, batch of 200 (per scenario)"].append(
            best_of(lambda: run_batch(smooth), 1) / len(smooth))
    print(f"ISO 8608 C, band {road.band} cycle/m: {k.size} components, table of "
          f"{table.values.size} points (dx = {table.dx:.4g} m, {2 * table.values.nbytes / 1e6:.2f}"
          " MB with slopes)")
    for name, values in rows.items():
        print(f"  {name:26s} best {min(values) * 1e6:10.3f} us")
    ratio = min(rows["cosine sum (per point)"]) / min(rows["hermite eval (per point)"])
    print(f"  cosine sum / hermite per point: {ratio:.0f}x")
    smooth_cost = min(rows["smooth scenario, batch of 200 (per scenario)"])
    for name in ("stationary start (per scenario)", "100 m approach ride (per scenario)"):
        print(f"  {name} / smooth scenario: {min(rows[name]) / smooth_cost:.3f}x "
              f"({n_approach} exact steps at {speed:g} m/s)" if "ride" in name else
              f"  {name} / smooth scenario: {min(rows[name]) / smooth_cost:.3f}x")
    # check they agree (the table is the sum at its grid, Hermite in between)
    r_table, _ = table(xs)
    print(f"  max |hermite - cosine sum| = {np.max(np.abs(r_table - direct())):.2e} m "
          f"(profile std {np.sqrt(road.variance()):.3e} m)")


if __name__ == "__main__":
    main()
