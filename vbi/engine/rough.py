"""A passive vehicle on a rough road by superposition: the smooth run + the road response.

A passive vehicle (every vehicle with a body, controller ``passive``) on the deck is linear,
so the coupled run on a road r is exactly the smooth-road run plus the coupled system's
response to the road, computed here in four steps (docs/roughness.md measures the result
against the DOP853 reference path):

1. the smooth-road coupled run, as today (the RK4 kernel at its coarse step; it records
   its states and their derivatives at its steps, ``kernel.Out.hist_state``), one per
   distinct smooth scenario: the seeds of a speed share it;
2. the vehicle alone on the rigid road (:mod:`vbi.engine.ride`, the exact propagator with
   a cubic Hermite road hold, one step per road table cell), from its stationary state at
   the entry (``stationary_state``) through the crossing and the free phase;
3. the deck (+ TMDs) driven by that ride's contact force under each axle on the span: the
   moving-force path's eigenbasis with the force held linearly over a fine step
   (:func:`vbi.engine.moving_force.linear_hold`), exact for that hold;
4. the outputs on the fine grid: the smooth part by cubic Hermite interpolation of the
   kernel's states between its steps (accelerations as the derivative of the interpolated
   rates) plus the road part, tracked by the kernel's trackers (cubic Hermite with the
   rate for displacements and TMD strokes, a three-point parabola for accelerations and
   suspension strokes). At the last exit the smooth run's exit state joins the road part,
   which then carries the whole state (the deck free, the vehicle riding the road), so the
   free phase needs no kernel steps.

The deck's feedback on the road-driven vehicle (the deck motion of step 3 under the axles,
which the vehicle of step 2 does not see) is taken to first order on the same grid: the
vehicle alone riding that motion (the same exact propagator, the motion as its input) and
the deck driven by that ride. What is left out is second order in the deck's compliance
(without the term the body peaks were 4e-3 off on the paper's bridge). Active controllers
are not linear: they keep the kernel with the road in the RK4 step
(``vbi.engine.batch.run_kernel``).
"""

from __future__ import annotations

import math
import operator
import warnings
from collections.abc import Sequence
from dataclasses import fields, replace
from typing import NamedTuple

import numpy as np
from numba import njit

from vbi.engine import kernel, unrolled
from vbi.engine.assemble import assemble, stationary_starts
from vbi.engine.free import free_propagators
from vbi.engine.kernel import _copy_row, _track, _track_smooth
from vbi.engine.moving_force import _re as _re_dot
from vbi.engine.moving_force import held_force_structures, linear_hold
from vbi.engine.ride import (
    ride_eigen,
    ride_propagator,
    road_tables,
)
from vbi.engine.scenario import Scenario
from vbi.road import Smooth, hermite_cell, hermite_unit

#: ride propagators by (vehicle matrices, step): a speed x seed sweep shares them
_PROPAGATORS: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
_PROPAGATOR_CACHE = 4096
#: a scenario's fields but its road: equal for the seeds of a speed (their smooth run)
_not_the_road = operator.attrgetter(*(f.name for f in fields(Scenario) if f.name != "road"))


def superposable(scenario: Scenario) -> bool:
    """True when the scenario's rough-road run can be superposed (:func:`run_rough`): a
    rough road, a vehicle with a body and the passive controller (a linear system).

    Parameters
    ----------
    scenario : the scenario
    """
    return (scenario.road.kind != "smooth" and scenario.vehicle.has_body
            and not scenario.controller.active)


def run_rough(scenarios: Sequence[Scenario], points: Sequence[float] = (0.5,),
              vehicle_window: str = "run"):
    """Peaks of passive vehicles on rough roads by superposition (module docstring).

    Returns the :class:`vbi.engine.batch.BatchResult` of :func:`vbi.engine.batch.run_kernel`
    (same names and shapes, no histories), or None when a deck of the batch has no
    well-conditioned eigenbasis (the caller then runs the kernel with the road).

    Parameters
    ----------
    scenarios : the batch, sharing one structure, every one :func:`superposable`
    points : span fractions x / L of the deck output points
    vehicle_window : the window of the vehicle's peaks (vbi.engine.batch.run_batch)
    """
    from vbi.engine import lanes  # lanes builds on this module, batch dispatches here
    from vbi.engine.batch import kernel_result

    prepared = superpose_inputs(scenarios, points, vehicle_window)
    if prepared is None:
        return None
    asm, out, args = prepared
    key = unrolled.key_of(args) if len(scenarios) >= unrolled.BATCH else None
    takes_unrolled = key is not None and unrolled.fits(key)
    # many seeds a speed: bit-identical, faster (fewer needed against the generic path)
    if lanes.run(args, lanes.fewest_lanes(takes_unrolled)):
        return kernel_result(scenarios, asm, out, points, False, vehicle_window)
    run = superpose
    if takes_unrolled:  # bit-identical, faster, a compile per layout
        try:
            run = unrolled.module_for(key).superpose
        except OSError as error:  # no writable cache directory: the generic path
            warnings.warn(f"vbi: the unrolled fine grid is unavailable ({error}); running "
                          "the generic one", stacklevel=2)
    run(*args)
    return kernel_result(scenarios, asm, out, points, False, vehicle_window)


def superpose_inputs(scenarios: Sequence[Scenario], points: Sequence[float] = (0.5,),
                     vehicle_window: str = "run"):
    """Step 1 of the module docstring and the inputs of :func:`superpose` (steps 2-4).

    Returns (the smooth batch's vbi.engine.assemble.Assembled, the kernel.Out that
    :func:`superpose` fills, its histories one per distinct smooth run; its arguments), or
    None when a deck of the batch has no well-conditioned eigenbasis.
    ``benchmarks/ab_superpose.py`` times :func:`superpose` alone on these.

    Parameters
    ----------
    scenarios : the batch, sharing one structure, every one :func:`superposable`
    points : span fractions x / L of the deck output points
    vehicle_window : ``"crossing"``: after the last exit the deck alone (Fine.ride_after)
    """
    # each distinct smooth scenario once: the seeds of a speed share one (found by what is
    # not the road, so that only the distinct ones are rebuilt on a smooth road)
    first: dict[tuple, int] = {}
    distinct: list[Scenario] = []
    row = np.empty(len(scenarios), dtype=np.int64)
    for b, s in enumerate(scenarios):
        at = row[b] = first.setdefault(_not_the_road(s), len(first))
        if at == len(distinct):
            distinct.append(replace(s, road=Smooth()))
    kasm = assemble(distinct, points)
    asm = kasm if len(distinct) == len(scenarios) else kasm.take(row)
    lay, st = asm.layout, asm.steps
    structures = held_force_structures(asm.deck, asm.points)
    index, exact, n_keep, lam, gmat, gains, state_inverse = structures
    if not exact.all():
        return None
    out = _smooth_runs(kasm, len(scenarios))
    roads, values, slopes = road_tables([s.road for s in scenarios])
    grid = fine_grid(st, roads[:, 2], asm.car.speed)
    ride_arrays = _ride_arrays(scenarios, grid[0], grid[3])
    # the smooth exit state in the deck's eigenbasis, joined to the road part at the exit
    n_on = st.n_on.astype(np.int64)
    exit_state = out.hist_state[row, n_on, :lay.size]
    deck_part = np.concatenate([exit_state[:, :lay.q], exit_state[:, lay.z:lay.ua]], axis=1)
    k = lam.shape[1]
    re_im = np.einsum("bij,bj->bi", state_inverse[index], deck_part)
    q_exit = np.ascontiguousarray(re_im[:, :k] + 1j * re_im[:, k:])
    modes = Modes(index, n_keep, lam, gmat, *(gains[name] for name in Modes._fields[4:11]), q_exit)
    args = (lay, asm.deck, asm.car, asm.convective, Coarse(out.hist_t, out.hist_state, n_on, row),
            Fine(*grid, st.dt_free, np.full(len(scenarios), vehicle_window == "run")),
            Ride(*ride_arrays), Roads(roads, values, slopes), modes,
            Outputs(out.peaks, out.body_acc_rms, out.final_state, out.peaks_crossing),
            scratch(lay, k))
    return asm, out, args


def _smooth_runs(kasm, nb: int):
    """Step 1: the smooth runs' crossings, recorded (kernel.Out.hist_state), one per
    distinct smooth scenario (``kasm``, their batch assembled): the seeds of a speed share
    one, so a Monte Carlo batch runs each once (a scenario's run does not depend on its
    batch: the same numbers).

    Returns the kernel.Out, its peaks, rms and final states sized for the whole batch of
    ``nb`` scenarios for :func:`superpose` to fill (its histories a row per smooth run).
    """
    lay = kasm.layout
    ks = kasm.steps
    nu = ks.n_on.shape[0]
    n_rows = int(ks.n_on.max()) + 1
    out = kernel.Out(
        peaks=np.zeros((nu, lay.n_channels)), peaks_crossing=np.zeros((nu, lay.n_channels)),
        body_acc_rms=np.zeros((nu, lay.nbody)), final_state=np.zeros((nu, lay.size)),
        record=True,
        hist_t=np.full((nu, n_rows), np.nan), hist=np.full((nu, n_rows, kernel.N_HIST), np.nan),
        hist_tmd=np.full((nu, n_rows, lay.m), np.nan),
        hist_vehicle=np.full((nu, n_rows, lay.n_hist_vehicle), np.nan),
        hist_state=np.full((nu, n_rows, 3 * lay.size), np.nan))
    # the crossing only: the free phase is the fine grid's (step 4)
    no_free = np.zeros_like(ks.n_free)
    free = free_propagators(kasm.arrays, lay.n, lay.m, ks.dt_free, ks.n_sub)
    kernel.integrate_batch(lay, kasm.deck, kasm.car, kasm.control, kasm.convective, kasm.mid,
                           ks.kernel()._replace(n_free=no_free), free, out)
    out = out._replace(peaks=np.zeros((nb, lay.n_channels)),
                       peaks_crossing=np.zeros((nb, lay.n_channels)),
                       body_acc_rms=np.zeros((nb, lay.nbody)),
                       final_state=np.zeros((nb, lay.size)))
    return out


def fine_grid(steps, dx: np.ndarray, speed: np.ndarray) -> tuple[np.ndarray, ...]:
    """The fine grid of each scenario: one step per road table cell (dx / v), never longer
    than the smooth run's steps, a whole number of steps to the last exit; in the free
    phase a whole number of steps no longer than that, ending with the kernel's free phase.

    Parameters
    ----------
    steps : the batch's vbi.engine.assemble.Steps
    dx : (B,) road table spacing [m]
    speed : (B,) [m/s]

    Returns
    -------
    (h [s], exit steps, total steps, free-phase step [s]), each (B,)
    """
    h0 = np.minimum(dx / speed, steps.dt_on)
    crossing = steps.crossing_time
    to_exit = np.maximum(1, np.ceil(crossing / h0 - 1e-9)).astype(np.int64)
    h = crossing / to_exit
    free = steps.n_free * steps.dt_free
    n_free = np.maximum(np.ceil(free / h - 1e-9).astype(np.int64), 0)
    h_free = np.where(n_free > 0, free / np.maximum(n_free, 1), h)
    return h, to_exit, to_exit + n_free, h_free


def _ride_arrays(scenarios: Sequence[Scenario], h: np.ndarray,
                 h_free: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per scenario: the ride's exact step over h (transition, hold), its system (A, B0, B1),
    the stationary state at the entry (vbi.engine.ride) and the exact step over h_free."""
    def stack(step, parts):
        # once per distinct (vehicle, step): the seeds of a speed share them
        which: dict[tuple[int, float], int] = {}
        arrays, at = [], np.empty(len(scenarios), dtype=np.int64)
        for b, (s, hb) in enumerate(zip(scenarios, step, strict=True)):
            matrices = s.vehicle.matrices
            key = (id(matrices), float(hb))
            if key not in which:
                which[key] = len(arrays)
                arrays.append(_propagator(matrices, float(hb)))
            at[b] = which[key]
        return [np.ascontiguousarray(np.array([a[i] for a in arrays])[at]) for i in parts]

    start = stationary_starts(scenarios, [0.0] * len(scenarios))
    return (*stack(h, range(5)), np.ascontiguousarray(start), *stack(h_free, range(2)))


def _propagator(matrices, h: float) -> tuple[np.ndarray, ...]:
    """(transition, hold, A, B0, B1) of the vehicle alone on the road over h [s], cached."""
    system = ride_eigen(matrices)[0]
    key = (id(system), h)
    hit = _PROPAGATORS.get(key)
    if hit is None or hit[2] is not system.a:
        prop = ride_propagator(system, h)
        hit = (prop.transition, prop.hold, system.a, system.b_disp, system.b_rate)
        if len(_PROPAGATORS) >= _PROPAGATOR_CACHE:
            _PROPAGATORS.clear()
        _PROPAGATORS[key] = hit
    return hit


class Coarse(NamedTuple):
    """The smooth run at its steps (kernel.Out.hist_state).

    Parameters
    ----------
    t : (U, H) step times [s], one row per distinct smooth run
    state : (U, H, 3 size) states, derivatives, left limits of the derivatives
    n_on : (B,) the exit's row
    row : (B,) each scenario's smooth run in ``t`` and ``state``
    """

    t: np.ndarray
    state: np.ndarray
    n_on: np.ndarray
    row: np.ndarray


class Fine(NamedTuple):
    """The fine grid (:func:`fine_grid`) and the kernel's free step.

    Parameters
    ----------
    h : (B,) step to the last exit [s]
    to_exit, n_total : (B,) steps to the last exit, in all
    h_free : (B,) step after the last exit [s] (<= h)
    dt_free : (B,) the kernel's free step [s]: the deck's outputs after the exit
    ride_after : (B,) bool, whether the vehicle rides on after the last exit (its peaks
        over the run); False (``output.vehicle_window=crossing``): the deck alone, the
        vehicle's final state is its state at the exit
    """

    h: np.ndarray
    to_exit: np.ndarray
    n_total: np.ndarray
    h_free: np.ndarray
    dt_free: np.ndarray
    ride_after: np.ndarray


class Ride(NamedTuple):
    """The vehicle alone on the road per scenario (vbi.engine.ride).

    Parameters
    ----------
    transition, hold : (B, 2D, 2D), (B, 4, 2D, A) the exact step over h
    a, b_disp, b_rate : (B, 2D, 2D), (B, 2D, A), (B, 2D, A) its system
    start : (B, 2D) the stationary state at the entry [m, m/s]
    transition_free, hold_free : the exact step over the free phase's step h_free
    """

    transition: np.ndarray
    hold: np.ndarray
    a: np.ndarray
    b_disp: np.ndarray
    b_rate: np.ndarray
    start: np.ndarray
    transition_free: np.ndarray
    hold_free: np.ndarray


class Roads(NamedTuple):
    """Road rows and tables (vbi.engine.ride.road_tables).

    Parameters
    ----------
    rows : (B, ROAD_FIELDS)
    values, slopes : the tables end to end [m], [1]
    """

    rows: np.ndarray
    values: np.ndarray
    slopes: np.ndarray


class Modes(NamedTuple):
    """The decks' eigen data and output gains (moving_force.held_force_structures).

    Parameters
    ----------
    index, n_keep, lam, gmat : structure per scenario, kept eigenvalues, eigenvalues
        [1/s], modal force weights
    disp, rate, acc, force_acc, stroke, stroke_rate, state : output gains
    q_exit : (B, K) the smooth run's exit state of the deck in that eigenbasis
    """

    index: np.ndarray
    n_keep: np.ndarray
    lam: np.ndarray
    gmat: np.ndarray
    disp: np.ndarray
    rate: np.ndarray
    acc: np.ndarray
    force_acc: np.ndarray
    stroke: np.ndarray
    stroke_rate: np.ndarray
    state: np.ndarray
    q_exit: np.ndarray


class Outputs(NamedTuple):
    """What :func:`superpose` fills.

    Parameters
    ----------
    peaks : (B, channels) in the kernel's channel order
    rms : (B, bodies) rms bounce acceleration over the crossing [m/s^2]
    final : (B, size) the final state
    peaks_crossing : (B, channels) the peaks at the last exit (kernel.Out.peaks_crossing)
    """

    peaks: np.ndarray
    rms: np.ndarray
    final: np.ndarray
    peaks_crossing: np.ndarray


class Scratch(NamedTuple):
    """Scratch arrays of :func:`superpose` (allocated outside it: it runs without numba's
    reference counting, which cost most of a fine step when arrays came out of tuples).

    Parameters
    ----------
    qr, qc, q, el, carry_r, carry_c : (K,) complex: the deck driven by the ride, by the
        feedback ride, their sum; e^{lambda h}; each deck's w0 G F of the step's start
    hold0, hold1 : (K, n) complex: the linear hold's weights times the modal force
        weights, w0 G and w1 G, per scenario (a step multiplies them by the real forces:
        its one complex product per coordinate is e^{lambda h} q)
    xr, xc, tmp, xdot, vehicle : (2D,) the ride, the feedback ride, scratch, the rate (of
        xr, or of both rides' sum on the crossing), the whole vehicle state
    vehicle_acc : (D,) its accelerations
    r0, v0, r1, v1, e0, ev0, e1, ev1 : (A,) road and deck motion under the axles [m, m/s]
    cell0, wrap : (A,) the axles' road table cells at a phase's start, periods passed since
    force_r, force_c, eta_r, eta_rd : (n,) modal forces, deck modes and rates
    shape, slope : (A, n) mode shapes and slopes under the axles
    on : (A,) bool, the axle on the span
    sm, smd : (size,) the smooth state and its rate at a fine time
    peak, prev_s, prev_t, count : the trackers (kernel.Trackers)
    rms : (2, bodies) the rms integrals and the previous squares
    """

    qr: np.ndarray
    qc: np.ndarray
    q: np.ndarray
    el: np.ndarray
    carry_r: np.ndarray
    carry_c: np.ndarray
    hold0: np.ndarray
    hold1: np.ndarray
    xr: np.ndarray
    xc: np.ndarray
    tmp: np.ndarray
    xdot: np.ndarray
    vehicle: np.ndarray
    vehicle_acc: np.ndarray
    r0: np.ndarray
    v0: np.ndarray
    r1: np.ndarray
    v1: np.ndarray
    e0: np.ndarray
    ev0: np.ndarray
    e1: np.ndarray
    ev1: np.ndarray
    cell0: np.ndarray
    wrap: np.ndarray
    force_r: np.ndarray
    force_c: np.ndarray
    eta_r: np.ndarray
    eta_rd: np.ndarray
    shape: np.ndarray
    slope: np.ndarray
    on: np.ndarray
    sm: np.ndarray
    smd: np.ndarray
    peak: np.ndarray
    prev_s: np.ndarray
    prev_t: np.ndarray
    count: np.ndarray
    rms: np.ndarray


def scratch(lay, kmax: int) -> Scratch:
    """The :class:`Scratch` of a batch.

    Parameters
    ----------
    lay : the batch's kernel.Layout
    kmax : eigen-coordinates per deck
    """
    n, d2, na, nch = lay.n, 2 * lay.d, lay.a, lay.n_channels

    def zeros(k, count, dtype=float):
        return tuple(np.zeros(k, dtype=dtype) for _ in range(count))

    return Scratch(*zeros(kmax, 6, complex), *zeros((kmax, n), 2, complex), *zeros(d2, 5),
                   np.zeros(lay.d), *zeros(na, 10),
                   *zeros(n, 4), *zeros((na, n), 2), np.zeros(na, dtype=np.bool_),
                   *zeros(lay.size, 2), np.zeros(nch), *zeros((nch, 2), 2),
                   np.zeros(nch, dtype=np.int64), np.zeros((2, lay.nbody)))


@njit(cache=True, inline="always")
def _ride_step(transition, hold, x, tmp, u0, du0, u1, du1):
    """x <- one exact ride step (vbi.engine.ride) with inputs u [m], du [m/s] under each axle
    at the step's ends; ``tmp`` (2D,) is overwritten."""
    d2 = x.shape[0]
    na = u0.shape[0]
    for i in range(d2):
        acc = 0.0
        for j in range(d2):
            acc += transition[i, j] * x[j]
        for a in range(na):
            acc += hold[0, i, a] * u0[a] + hold[1, i, a] * du0[a] + hold[2, i, a] * u1[a] \
                + hold[3, i, a] * du1[a]
        tmp[i] = acc
    for i in range(d2):
        x[i] = tmp[i]


@njit(cache=True, inline="always")
def _deck_forces(kc, cc, contact, x, u, du, on, shape, force):
    """Modal forces [N] (n,) on the deck of the vehicle state x riding inputs u [m], du [m/s]
    under each axle (the contact forces, upward, on the axles on the span; contact
    stiffness kc, damping cc and points (A, D))."""
    d = contact.shape[1]
    n = force.shape[0]
    for j in range(n):
        force[j] = 0.0
    for a in range(on.shape[0]):
        if on[a] and kc[a] != 0.0:
            p = 0.0
            pd = 0.0
            for i in range(d):
                p += contact[a, i] * x[i]
                pd += contact[a, i] * x[d + i]
            fa = kc[a] * (p - u[a]) + cc[a] * (pd - du[a])
            for j in range(n):
                force[j] += shape[a, j] * fa


@njit(cache=True, inline="always")
def _deck_step(q, el, hold0, hold1, carry, force, nk, step):
    """The deck's eigen-coordinates q one exact step on, the force held linearly:
    q <- e^{lambda h} q + w0 G F(t) + w1 G F(t + h), with ``force`` = F(t + h) and
    ``carry`` = w0 G F(t) from the previous step (then set to w0 G F(t + h))."""
    n = force.shape[0]
    for k in range(nk):
        # real modal forces: complex weights times reals, no complex products
        p_re = 0.0
        p_im = 0.0
        c_re = 0.0
        c_im = 0.0
        for j in range(n):
            f = force[j]
            p_re += hold1[k, j].real * f
            p_im += hold1[k, j].imag * f
            c_re += hold0[k, j].real * f
            c_im += hold0[k, j].imag * f
        if step > 0:
            q[k] = el[k] * q[k] + carry[k] + complex(p_re, p_im)
        carry[k] = complex(c_re, c_im)


@njit(cache=True, inline="always")
def _rate(a_ride, b_disp, b_rate, x, u, du, out):
    """out = dx/dt of the vehicle alone riding inputs u [m], du [m/s] (vbi.engine.ride)."""
    d2 = x.shape[0]
    for i in range(d2):
        acc = 0.0
        for j in range(d2):
            acc += a_ride[i, j] * x[j]
        for a in range(u.shape[0]):
            acc += b_disp[i, a] * u[a] + b_rate[i, a] * du[a]
        out[i] = acc


@njit(cache=True, inline="always")
def _track_even(c, s, peak, prev_s):
    """The running |peak| of channel c with sample s, evenly spaced after the two in
    ``prev_s[c]`` (NaN until there are two): the kernel's three-point parabola
    (kernel._track), its vertex taken when the middle sample is a local max of |s| (it then
    lies between the outer two), without branches: the fine grid's accelerations carry the
    road's noise, whose frequent local maxima make _track's branches unpredictable."""
    y0 = prev_s[c, 0]
    y1 = prev_s[c, 1]
    e = s - y0
    den = s - 2.0 * y1 + y0
    a1 = abs(y1)
    ok = (a1 >= abs(y0)) & (a1 >= abs(s)) & (den != 0.0)
    vertex = abs(y1 - 0.125 * e * e / (den if ok else 1.0))
    peak[c] = max(peak[c], max(vertex if ok else 0.0, abs(s)))
    prev_s[c, 0] = y1
    prev_s[c, 1] = s


@njit(cache=True, inline="always")
def _cell_at(row, x):
    """Position x [m] in cells of a scenario's periodic road table, in [0, n) (``row`` as
    vbi.engine.ride.hermite_flat reads it from index 1: x0, dx, period, first, n)."""
    s = x - row[1]
    s -= row[3] * math.floor(s / row[3])
    return min(s / row[2], row[5] * (1.0 - 1e-16))


@njit(cache=True, inline="always")
def _road_in_cell(row, values, slopes, p):
    """(r [m], r' [1]) at cell position p in [0, n) of the table: vbi.road.hermite_in
    without its divisions and floors (a fine step moves p by a fixed amount)."""
    j = int(p)
    return hermite_cell(row[2], int(row[4]), int(row[5]), values, slopes, j, p - j)


@njit(cache=True, inline="always")
def _road_cells(row, values, slopes, w, k, rate, v):
    """The road under each axle (w.r1 [m], w.v1 [m/s]) k fine steps of ``rate`` cells from
    its cells w.cell0; w.wrap counts the table's periods passed."""
    n = row[5]
    for a in range(w.cell0.shape[0]):
        p = w.cell0[a] + k * rate - w.wrap[a]
        while p >= n:
            w.wrap[a] += n
            p -= n
        w.r1[a], dr = _road_in_cell(row, values, slopes, p)
        w.v1[a] = dr * v


@njit(cache=True, inline="always")
def _anchor_cells(row, w, x_first, offsets):
    """w.cell0: the cells of the axles at the first axle's position x_first [m]."""
    for a in range(w.cell0.shape[0]):
        w.cell0[a] = _cell_at(row, x_first - offsets[a])
        w.wrap[a] = 0.0


@njit(cache=True, inline="always")
def _track_bodies(lay, body_dofs, w, t, even):
    """Each body's bounce and pitch peaks (displacement with its rate, acceleration) at t,
    the acceleration by :func:`_track_even` when ``even`` (an even grid) or kernel._track."""
    d = w.vehicle_acc.shape[0]
    for kb in range(lay.nbody):
        for side in range(2):
            dof = body_dofs[kb, side]
            if dof >= 0:
                ch = lay.c_body + 4 * kb + 2 * side
                _track_smooth(ch, w.vehicle[dof], w.vehicle[d + dof], t, w.peak, w.prev_s,
                              w.prev_t, w.count)
                if even:
                    _track_even(ch + 1, w.vehicle_acc[dof], w.peak, w.prev_s)
                else:
                    _track(ch + 1, w.vehicle_acc[dof], t, w.peak, w.prev_s, w.prev_t, w.count)


@njit(cache=True, inline="always")
def _road_inputs(b, t, rate, kx, step, deck, car, roads, w):
    """The road under each axle at t, ``step`` fine steps of ``rate`` road table cells on
    (w.r1, w.v1), which axles are on the span and their mode shapes and slopes."""
    v = car.speed[b]
    beta = deck.beta[b]
    span = math.pi / beta
    _road_cells(roads.rows[b], roads.values, roads.slopes, w, step, rate, v)
    for a in range(w.on.shape[0]):
        xa = v * t - car.offset[b, a]
        w.on[a] = step <= kx and 0.0 <= xa <= span
        if w.on[a]:  # sin(j theta), cos(j theta) by the Chebyshev recurrence (kernel)
            s1 = math.sin(beta * xa)
            c1 = math.cos(beta * xa)
            s_prev, c_prev, s_j, c_j = 0.0, 1.0, s1, c1
            for j in range(w.shape.shape[1]):
                w.shape[a, j] = s_j
                w.slope[a, j] = (j + 1) * beta * c_j
                s_prev, s_j = s_j, 2.0 * c1 * s_j - s_prev
                c_prev, c_j = c_j, 2.0 * c1 * c_j - c_prev


@njit(cache=True, inline="always")
def _road_part(b, u, step, convective, car, ride, modes, w):
    """One fine step of the road part: the ride (w.xr) and the deck it drives (w.qr), then
    the first feedback term: the ride of that deck's motion under the axles (w.xc) and the
    deck it drives (w.qc)."""
    nk = modes.n_keep[u]
    n = w.force_r.shape[0]
    v = car.speed[b]
    tr, hd = ride.transition[b], ride.hold[b]
    kc, cc, contact = car.kc[b], car.cc[b], car.contact[b]
    if step > 0:
        _ride_step(tr, hd, w.xr, w.tmp, w.r0, w.v0, w.r1, w.v1)
    _deck_forces(kc, cc, contact, w.xr, w.r1, w.v1, w.on, w.shape, w.force_r)
    _deck_step(w.qr, w.el, w.hold0, w.hold1, w.carry_r, w.force_r, nk, step)
    gs = modes.state[u]
    for j in range(n):
        w.eta_r[j] = _re_dot(gs, j, w.qr, nk)
        w.eta_rd[j] = _re_dot(gs, n + j, w.qr, nk)
    for a in range(w.on.shape[0]):
        w.e1[a] = 0.0
        w.ev1[a] = 0.0
        if w.on[a]:
            for j in range(n):
                w.e1[a] += w.shape[a, j] * w.eta_r[j]
                w.ev1[a] += w.shape[a, j] * w.eta_rd[j]
                if convective:
                    w.ev1[a] += v * w.slope[a, j] * w.eta_r[j]
    if step > 0:
        _ride_step(tr, hd, w.xc, w.tmp, w.e0, w.ev0, w.e1, w.ev1)
    _deck_forces(kc, cc, contact, w.xc, w.e1, w.ev1, w.on, w.shape, w.force_c)
    _deck_step(w.qc, w.el, w.hold0, w.hold1, w.carry_c, w.force_c, nk, step)
    for a in range(w.on.shape[0]):
        w.r0[a] = w.r1[a]
        w.v0[a] = w.v1[a]
        w.e0[a] = w.e1[a]
        w.ev0[a] = w.ev1[a]


@njit(cache=True, inline="always")
def _smooth_at(b, t, i, coarse, w):
    """The smooth state and its rate at t (w.sm, w.smd) by cubic Hermite between the
    kernel's steps i and i + 1 (the left limit of the derivative at i + 1); returns the
    interval, searched on from i."""
    ht = coarse.t[coarse.row[b]]
    hs = coarse.state[coarse.row[b]]
    size = w.sm.shape[0]
    last = coarse.n_on[b]
    while i + 1 < last and ht[i + 1] <= t:
        i += 1
    t0 = ht[i]
    dt = ht[i + 1] - t0
    uu = (t - t0) / dt
    for k in range(size):
        m1 = hs[i + 1, 2 * size + k]
        if math.isnan(m1):
            m1 = hs[i + 1, size + k]
        value, rate = hermite_unit(hs[i, k], dt * hs[i, size + k], hs[i + 1, k], dt * m1, uu)
        w.sm[k], w.smd[k] = value, rate / dt
    return i


@njit(cache=True, inline="always")
def _deck_outputs(b, u, t, lay, deck, modes, w, forced):
    """Deck point and TMD stroke peaks at t: the road part (w.q, with the forces' direct
    term when ``forced``) plus the smooth part (w.sm, w.smd). The smooth part of each
    output is summed first, on its own, and added once: it does not depend on the road,
    so the seeds of a speed share it (vbi.engine.lanes)."""
    nk = modes.n_keep[u]
    n = lay.n
    phi, phi_t = deck.phi_pts[b], deck.phi_t[b]
    gd, gr, ga, gf = modes.disp[u], modes.rate[u], modes.acc[u], modes.force_acc[u]
    for pt in range(lay.p):
        smooth_disp, smooth_rate, smooth_acc = _smooth_at_point(phi, pt, w.sm, w.smd, n)
        disp = _re_dot(gd, pt, w.q, nk) + smooth_disp
        rate = _re_dot(gr, pt, w.q, nk) + smooth_rate
        acc = _re_dot(ga, pt, w.q, nk)
        if forced:
            for j in range(n):
                acc += gf[pt, j] * (w.force_r[j] + w.force_c[j])
        acc += smooth_acc
        _track_smooth(lay.c_disp + pt, disp, rate, t, w.peak, w.prev_s, w.prev_t, w.count)
        _track(lay.c_acc + pt, acc, t, w.peak, w.prev_s, w.prev_t, w.count)
    for i in range(lay.m):
        smooth_stroke, smooth_rate = _smooth_stroke(phi_t, i, w.sm, lay, n)
        stroke = _re_dot(modes.stroke[u], i, w.q, nk) + smooth_stroke
        rate = _re_dot(modes.stroke_rate[u], i, w.q, nk) + smooth_rate
        _track_smooth(lay.c_tmd + i, stroke, rate, t, w.peak, w.prev_s, w.prev_t, w.count)


@njit(cache=True, inline="always")
def _smooth_at_point(phi, pt, sm, smd, n):
    """The smooth part (displacement, rate, acceleration) of output point pt: its mode
    shapes ``phi`` (P, n) times the smooth modes, rates and accelerations (sm, smd), one
    sum each (the seeds of a speed share it, vbi.engine.lanes)."""
    disp = 0.0
    rate = 0.0
    acc = 0.0
    for j in range(n):
        disp += phi[pt, j] * sm[j]
        rate += phi[pt, j] * sm[n + j]
        acc += phi[pt, j] * smd[n + j]
    return disp, rate, acc


@njit(cache=True, inline="always")
def _smooth_stroke(phi_t, i, sm, lay, n):
    """The smooth part (stroke, rate) of TMD i: its own coordinates less the deck's under
    it (mode shapes ``phi_t`` (M, n))."""
    stroke = sm[lay.z + i]
    rate = sm[lay.zd + i]
    for j in range(n):
        stroke -= phi_t[i, j] * sm[j]
        rate -= phi_t[i, j] * sm[n + j]
    return stroke, rate


@njit(cache=True, inline="always")
def _shape_gain(gain, shape, a, k, n):
    """(real, imaginary) of eigen-coordinate k's gain (``gain``, modes.state: rows 0..n-1
    the modes) summed over the mode shapes under axle a (``shape`` (A, n))."""
    g_re = 0.0
    g_im = 0.0
    for j in range(n):
        g_re += shape[a, j] * gain[j, k].real
        g_im += shape[a, j] * gain[j, k].imag
    return g_re, g_im


@njit(cache=True, inline="always")
def _shape_sum(shape, a, values, n):
    """The mode shapes under axle a times ``values`` (n,) (e.g. the smooth modes)."""
    out = 0.0
    for j in range(n):
        out += shape[a, j] * values[j]
    return out


@njit(cache=True, inline="always")
def _deck_under(gain, shape, a, sm, q, n, nk):
    """The deck's displacement [m] under axle a: the mode shapes there times the modes'
    gains, summed into one gain per eigen-coordinate first (:func:`_shape_gain`), then
    applied to q, plus the shapes times the smooth modes ``sm`` (one sum per output, not
    one per mode: vbi.engine.lanes shares the gains)."""
    out = 0.0
    for k in range(nk):
        g_re, g_im = _shape_gain(gain, shape, a, k, n)
        out += g_re * q[k].real - g_im * q[k].imag
    return out + _shape_sum(shape, a, sm, n)


@njit(cache=True, inline="always")
def _vehicle_outputs(b, u, t, lay, car, ride, modes, w):
    """Body peaks and (on the crossing) suspension stroke peaks at t: both rides plus the
    smooth part; the strokes ending on the contact see road + deck under their axle. The
    accelerations are the ride's rate of the two rides' sum under the sum of their inputs
    (the rate is linear: one rate, not one a ride)."""
    d = lay.d
    n = lay.n
    am, bd, br = ride.a[b], ride.b_disp[b], ride.b_rate[b]
    for i in range(d, 2 * d):
        acc = 0.0
        for j in range(2 * d):
            acc += am[i, j] * (w.xr[j] + w.xc[j])
        for a in range(lay.a):
            acc += bd[i, a] * (w.r1[a] + w.e1[a]) + br[i, a] * (w.v1[a] + w.ev1[a])
        w.xdot[i] = acc
    for i in range(d):
        w.vehicle[i] = w.xr[i] + w.xc[i] + w.sm[lay.q + i]
        w.vehicle[d + i] = w.xr[d + i] + w.xc[d + i] + w.sm[lay.qd + i]
        w.vehicle_acc[i] = w.xdot[d + i] + w.smd[lay.qd + i]
    _track_bodies(lay, car.body_dofs, w, t, False)
    nk = modes.n_keep[u]
    for s in range(lay.s):
        y = 0.0
        lo = 0.0
        for i in range(d):
            y += car.upper[b, s, i] * w.vehicle[i]
            lo += car.lower[b, s, i] * w.vehicle[i]
        if car.lower_is_contact[s]:
            a = car.susp_axle[s]
            lo = w.r1[a]
            if w.on[a]:
                lo += _deck_under(modes.state[u], w.shape, a, w.sm, w.q, n, nk)
        _track(lay.c_stroke + s, y - lo, t, w.peak, w.prev_s, w.prev_t, w.count)


@njit(cache=True, _nrt=False)
def _crossing(b, lay, deck, car, convective, coarse, fine, ride, roads, modes, w):
    """The fine grid from the entry to the last exit; at the exit the smooth run's state
    joins the road part. Fills the trackers and the rms integrals."""
    u = modes.index[b]
    nk = modes.n_keep[u]
    hb = fine.h[b]
    kx = fine.to_exit[b]
    last = coarse.n_on[b]
    i_coarse = 0
    _anchor_cells(roads.rows[b], w, 0.0, car.offset[b])
    rate = car.speed[b] * hb / roads.rows[b, 2]
    for step in range(kx + 1):
        t = step * hb
        _road_inputs(b, t, rate, kx, step, deck, car, roads, w)
        _road_part(b, u, step, convective, car, ride, modes, w)
        if step < kx:
            i_coarse = _smooth_at(b, t, i_coarse, coarse, w)
        else:  # the exit: the smooth run's state joins the road part, which carries on
            for k in range(nk):
                w.qc[k] += modes.q_exit[b, k]
            for i in range(2 * lay.d):
                w.xr[i] += coarse.state[coarse.row[b], last, lay.q + i]
            w.sm[:] = 0.0
            w.smd[:] = 0.0
        for k in range(nk):
            w.q[k] = w.qr[k] + w.qc[k]
        _deck_outputs(b, u, t, lay, deck, modes, w, True)
        _vehicle_outputs(b, u, t, lay, car, ride, modes, w)
        for kb in range(lay.nbody):
            sq = w.vehicle_acc[car.body_dofs[kb, 0]] ** 2
            if step > 0:
                w.rms[0, kb] += 0.5 * (w.rms[1, kb] + sq) * hb
            w.rms[1, kb] = sq


@njit(cache=True, _nrt=False)
def _free_phase(b, lay, deck, car, fine, ride, roads, modes, w):
    """After the last exit: the vehicle (both rides now one) rides the road on the fine
    grid; the deck is free, its outputs at the kernel's free step, as a smooth run's."""
    u = modes.index[b]
    hb = fine.h_free[b]
    t_exit = fine.to_exit[b] * fine.h[b]
    v = car.speed[b]
    d = lay.d
    row = roads.rows[b]
    tr, hd = ride.transition_free[b], ride.hold_free[b]
    am, bd, br, off = ride.a[b], ride.b_disp[b], ride.b_rate[b], car.offset[b]
    for i in range(2 * d):
        w.xr[i] += w.xc[i]
    stride = max(1, int(fine.dt_free[b] / hb))
    since = 0
    _anchor_cells(row, w, v * t_exit, off)
    rate = v * hb / row[2]
    for step in range(fine.to_exit[b] + 1, fine.n_total[b] + 1):
        t = t_exit + (step - fine.to_exit[b]) * hb
        _road_cells(row, roads.values, roads.slopes, w, step - fine.to_exit[b], rate, v)
        _ride_step(tr, hd, w.xr, w.tmp, w.r0, w.v0, w.r1, w.v1)
        for a in range(w.on.shape[0]):
            w.r0[a] = w.r1[a]
            w.v0[a] = w.v1[a]
        _rate(am, bd, br, w.xr, w.r1, w.v1, w.xdot)
        for i in range(d):
            w.vehicle[i] = w.xr[i]
            w.vehicle[d + i] = w.xr[d + i]
            w.vehicle_acc[i] = w.xdot[d + i]
        # the exit's three samples are unevenly spaced (h, then h_free <= h)
        _track_bodies(lay, car.body_dofs, w, t, step > fine.to_exit[b] + 1)
        since += 1
        if since == stride or step == fine.n_total[b]:
            _free_deck_sample(b, u, t, since * hb, lay, deck, modes, w)
            since = 0


@njit(cache=True, inline="always")
def _free_deck_sample(b, u, t, elapsed, lay, deck, modes, w):
    """The free deck ``elapsed`` [s] on from its last sample (w.q times exp(lambda
    elapsed)), and its outputs at t: a sample of the deck after the last exit."""
    for k in range(modes.n_keep[u]):
        w.q[k] *= np.exp(modes.lam[u, k] * elapsed)
    _deck_outputs(b, u, t, lay, deck, modes, w, False)


@njit(cache=True, _nrt=False)
def _free_deck(b, lay, deck, fine, modes, w):
    """After the last exit, the deck alone: :func:`_free_phase`'s deck samples (same times,
    same arithmetic) without the vehicle's ride, whose peaks the crossing's window leaves
    out; the vehicle's state stays the joined exit state."""
    u = modes.index[b]
    hb = fine.h_free[b]
    kx = fine.to_exit[b]
    t_exit = kx * fine.h[b]
    for i in range(2 * lay.d):
        w.xr[i] += w.xc[i]
    stride = max(1, int(fine.dt_free[b] / hb))
    since = 0
    for step in range(kx + 1, fine.n_total[b] + 1):
        since += 1
        if since == stride or step == fine.n_total[b]:
            _free_deck_sample(b, u, t_exit + (step - kx) * hb, since * hb, lay, deck, modes, w)
            since = 0


@njit(cache=True, _nrt=False)
def superpose(lay, deck, car, convective, coarse, fine, ride, roads, modes, out, w):
    """Steps 2-4 of the module docstring for every scenario of a batch (numba).

    The road part is the vehicle alone on the road (w.xr) with the deck it drives (w.qr),
    plus the first feedback term: the vehicle alone riding w.qr's deck motion under its
    axles (w.xc) with the deck that drives (w.qc); what is left out is w.qc's motion under
    the axles, second order in the deck's compliance.

    Parameters
    ----------
    lay, deck, car : the batch's kernel.Layout, kernel.Deck, kernel.Car
    convective : the contact's convective term (v phi'(x) eta in the deck's rate)
    coarse, fine, ride, roads, modes : :class:`Coarse`, :class:`Fine`, :class:`Ride`,
        :class:`Roads`, :class:`Modes`
    out : :class:`Outputs`, filled in place
    w : :class:`Scratch`
    """
    # _crossing and _free_phase are compiled on their own (a call per scenario): the same
    # speed as inlined, a third less compile time
    for b in range(fine.h.shape[0]):
        u = modes.index[b]
        nk = modes.n_keep[u]
        for k in range(nk):
            el, w0, w1 = linear_hold(modes.lam[u, k], fine.h[b])
            w.el[k] = el
            for j in range(lay.n):
                w.hold0[k, j] = w0 * modes.gmat[u, k, j]
                w.hold1[k, j] = w1 * modes.gmat[u, k, j]
            w.qr[k] = 0.0j
            w.qc[k] = 0.0j
        for i in range(2 * lay.d):
            w.xr[i] = ride.start[b, i]
            w.xc[i] = 0.0
        w.e0[:] = 0.0
        w.ev0[:] = 0.0
        w.sm[:] = 0.0
        w.peak[:] = 0.0
        w.prev_s[:, :] = np.nan  # _track_even's "no samples yet"
        w.count[:] = 0
        w.rms[:, :] = 0.0
        _crossing(b, lay, deck, car, convective, coarse, fine, ride, roads, modes, w)
        _copy_row(w.peak, out.peaks_crossing, b)
        if fine.ride_after[b]:
            _free_phase(b, lay, deck, car, fine, ride, roads, modes, w)
        else:  # the crossing's window: the deck alone after the exit
            _free_deck(b, lay, deck, fine, modes, w)
        _copy_row(w.peak, out.peaks, b)
        for kb in range(lay.nbody):
            out.rms[b, kb] = math.sqrt(w.rms[0, kb] / (fine.to_exit[b] * fine.h[b]))
        for i in range(2 * lay.n + 2 * lay.m):
            at = i if i < 2 * lay.n else i + 2 * lay.d
            out.final[b, at] = _re_dot(modes.state[u], i, w.q, nk)
        for i in range(2 * lay.d):
            out.final[b, lay.q + i] = w.xr[i]
        for i in range(lay.s):
            out.final[b, lay.ua + i] = 0.0
