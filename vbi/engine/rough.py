"""A rough road at smooth-road cost: a passive vehicle's run as smooth run + road response.

A passive vehicle (every vehicle with a body, controller ``passive``) on the deck is linear,
so the coupled run on a road r is exactly the smooth-road run plus the coupled system's
response to the road. That response is split in two exact, cheap parts and one neglected
term (docs/roughness.md measures it against the DOP853 reference path):

1. the smooth-road coupled run, as today (the RK4 kernel at its coarse step; it records
   its states and their derivatives at its steps, ``kernel.Out.hist_state``);
2. the vehicle alone on the rigid road (:mod:`vbi.engine.ride`, the exact propagator with
   a cubic Hermite road hold, one step per road table cell), from its stationary state at
   the entry (``stationary_state``) through the crossing and the free phase;
3. the deck (+ TMDs) driven by that ride's contact force under each axle on the span: the
   moving-force path's eigenbasis with the force held linearly over a fine step
   (:func:`vbi.engine.moving_force.linear_hold`), exact for that hold;
4. the outputs on the fine grid: the smooth part by cubic Hermite interpolation of the
   kernel's states between its steps (values and derivatives; accelerations as the
   derivative of the interpolated rates) plus the road part. After the last exit the
   smooth run's exit state joins the road part, which then carries the whole state (the
   deck free, the vehicle riding the road), so the free phase needs no kernel steps.

The deck's feedback on the road-driven vehicle (the deck motion of part 3 under the axles,
which the vehicle of part 2 does not see) is taken to first order on the same grid: the
vehicle alone riding that motion (the same exact propagator, the motion as its input) and
the deck driven by that ride. What is left out is second order in the deck's compliance
(the first order alone was 4e-3 of the body peaks on the paper's bridge: docs/roughness.md). Peaks are tracked on the fine grid by the
kernel's trackers (cubic Hermite with the rate for displacements and TMD strokes, a
three-point parabola for accelerations and suspension strokes; the grid has at least 8
samples per shortest road wavelength, vbi.road). Active controllers are not linear: they keep the kernel with the road in the
RK4 step (``vbi.engine.batch.run_kernel``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numba import njit

from vbi.engine import kernel
from vbi.engine.assemble import assemble
from vbi.engine.free import free_propagators
from vbi.engine.kernel import _track, _track_smooth
from vbi.engine.moving_force import held_force_structures, linear_hold
from vbi.engine.ride import (
    hermite_flat,
    ride_propagator,
    ride_system,
    road_tables,
    stationary_state,
)
from vbi.engine.scenario import Scenario
from vbi.road import Smooth

#: ride propagators by (vehicle matrices, step): a speed x seed sweep shares them
_PROPAGATORS: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
_PROPAGATOR_CACHE = 4096


def superposable(scenario: Scenario) -> bool:
    """True when the scenario's rough-road run can be superposed (:func:`run_rough`): a
    rough road, a vehicle with a body and the passive controller (a linear system).

    Parameters
    ----------
    scenario : the scenario
    """
    return (scenario.road.kind != "smooth" and scenario.vehicle.has_body
            and not scenario.controller.active)


def run_rough(scenarios: Sequence[Scenario], points: Sequence[float] = (0.5,)):
    """Peaks of passive vehicles on rough roads by superposition (module docstring).

    Returns the :class:`vbi.engine.batch.BatchResult` of :func:`vbi.engine.batch.run_kernel`
    (same names and shapes, no histories), or None when a deck of the batch has no
    well-conditioned eigenbasis (the caller then runs the kernel with the road).

    Parameters
    ----------
    scenarios : the batch, sharing one structure, every one :func:`superposable`
    points : span fractions x / L of the deck output points
    """
    from vbi.engine.batch import kernel_result  # batch dispatches here

    smooth = [replace(s, road=Smooth()) for s in scenarios]
    asm = assemble(smooth, points)
    lay, st = asm.layout, asm.steps
    structures = held_force_structures(asm.deck, asm.points)
    index, exact, n_keep, lam, gmat, gains, state_inverse = structures
    if not exact.all():
        return None
    nb = len(scenarios)
    n_rows = int(st.n_on.max()) + 1
    out = kernel.Out(
        peaks=np.zeros((nb, lay.n_channels)), body_acc_rms=np.zeros((nb, lay.nbody)),
        final_state=np.zeros((nb, lay.size)), record=True,
        hist_t=np.full((nb, n_rows), np.nan), hist=np.full((nb, n_rows, kernel.N_HIST), np.nan),
        hist_tmd=np.full((nb, n_rows, lay.m), np.nan),
        hist_vehicle=np.full((nb, n_rows, lay.n_hist_vehicle), np.nan),
        hist_state=np.full((nb, n_rows, 3 * lay.size), np.nan))
    # the smooth run's crossing only: the free phase is the fine grid's (step 4)
    no_free = np.zeros_like(st.n_free)
    fp = free_propagators(asm.arrays, lay.n, lay.m, st.dt_free, st.n_sub)
    free = kernel.Free(fp.index, fp.exact, fp.n_keep, fp.mu, fp.vinv, fp.vw, fp.gain, fp.vehicle)
    kernel.integrate_batch(lay, asm.deck, asm.car, asm.control, asm.convective, asm.mid,
                           st.kernel()._replace(n_free=no_free), free, out)
    roads, values, slopes = road_tables([s.road for s in scenarios])
    grid = fine_grid(st, roads[:, 2], asm.car.speed)
    ride_arrays = _ride_arrays(scenarios, grid[0])
    # the smooth exit state in the deck's eigenbasis, joined to the road part at the exit
    n_on = st.n_on.astype(np.int64)
    exit_state = out.hist_state[np.arange(nb), n_on, :lay.size]
    deck_part = np.concatenate([exit_state[:, :lay.q], exit_state[:, lay.z:lay.ua]], axis=1)
    k = lam.shape[1]
    re_im = np.einsum("bij,bj->bi", state_inverse[index], deck_part)
    q_exit = np.ascontiguousarray(re_im[:, :k] + 1j * re_im[:, k:])
    superpose(lay, asm.deck, asm.car, asm.convective, out.hist_t, out.hist_state, n_on, *grid,
              st.dt_free, *ride_arrays,
              roads, values, slopes, index, n_keep, lam, gmat, gains["disp"], gains["rate"],
              gains["acc"], gains["force_acc"], gains["stroke"], gains["stroke_rate"],
              gains["state"], q_exit,
              out.peaks, out.body_acc_rms, out.final_state, _work(lay, lam.shape[1]))
    return kernel_result(scenarios, asm, out, points, False)


def fine_grid(steps, dx: np.ndarray, speed: np.ndarray) -> tuple[np.ndarray, ...]:
    """The fine grid of each scenario: one step per road table cell (dx / v), never longer
    than the smooth run's steps, a whole number of steps to the last exit, the same step in
    the free phase (which then lasts up to one step longer than asked).

    Parameters
    ----------
    steps : the batch's vbi.engine.assemble.Steps
    dx : (B,) road table spacing [m]
    speed : (B,) [m/s]

    Returns
    -------
    (h [s], exit steps, total steps), each (B,)
    """
    h0 = np.minimum(dx / speed, steps.dt_on)
    crossing = steps.crossing_time
    to_exit = np.maximum(1, np.ceil(crossing / h0 - 1e-9)).astype(np.int64)
    h = crossing / to_exit
    free = steps.n_free * steps.dt_free
    n_free = np.ceil(free / h - 1e-9).astype(np.int64)
    return h, to_exit, to_exit + np.maximum(n_free, 0)


def _ride_arrays(scenarios: Sequence[Scenario], h: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per scenario: the ride's exact step over h (transition, hold), its system (A, B0, B1)
    and the stationary state at the entry (vbi.engine.ride)."""
    arrays = [_propagator(s.vehicle.matrices, float(hb)) for s, hb in zip(scenarios, h,
                                                                           strict=True)]
    start = np.array([stationary_state(s.vehicle.matrices, s.vehicle.offsets, s.road,
                                       s.vehicle.speed, 0.0) for s in scenarios])
    stacked = [np.ascontiguousarray(np.array([a[i] for a in arrays])) for i in range(5)]
    return (*stacked, np.ascontiguousarray(start))


def _propagator(matrices, h: float) -> tuple[np.ndarray, ...]:
    """(transition, hold, A, B0, B1) of the vehicle alone on the road over h [s], cached."""
    system = ride_system(matrices)
    key = (system.a.tobytes(), system.b_disp.tobytes(), system.b_rate.tobytes(), h)
    hit = _PROPAGATORS.get(key)
    if hit is None:
        prop = ride_propagator(system, h)
        hit = (prop.transition, prop.hold, system.a, system.b_disp, system.b_rate)
        if len(_PROPAGATORS) >= _PROPAGATOR_CACHE:
            _PROPAGATORS.clear()
        _PROPAGATORS[key] = hit
    return hit


@njit(cache=True, inline="always")
def _hermite(y0, m0, y1, m1, dt, u):
    """Cubic Hermite value and time derivative at u in [0, 1] of a step of dt [s]."""
    u2 = u * u
    u3 = u2 * u
    value = ((2.0 * u3 - 3.0 * u2 + 1.0) * y0 + (u3 - 2.0 * u2 + u) * dt * m0
             + (-2.0 * u3 + 3.0 * u2) * y1 + (u3 - u2) * dt * m1)
    rate = ((6.0 * u2 - 6.0 * u) * y0 + (3.0 * u2 - 4.0 * u + 1.0) * dt * m0
            + (-6.0 * u2 + 6.0 * u) * y1 + (3.0 * u2 - 2.0 * u) * dt * m1) / dt
    return value, rate


@njit(cache=True, inline="always")
def _re_dot(g, r, q, nk):
    """Re(sum_k g[r, k] q_k)."""
    acc = 0.0
    for k in range(nk):
        acc += g[r, k].real * q[k].real - g[r, k].imag * q[k].imag
    return acc


@njit(cache=True, inline="always")
def _ride_step(transition, hold, x, scratch, u0, du0, u1, du1):
    """x <- one exact ride step (vbi.engine.ride) with inputs u [m], du [m/s] under each axle
    at the step's ends; ``scratch`` (2D,) is overwritten."""
    d2 = x.shape[0]
    na = u0.shape[0]
    for i in range(d2):
        acc = 0.0
        for j in range(d2):
            acc += transition[i, j] * x[j]
        for a in range(na):
            acc += hold[0, i, a] * u0[a] + hold[1, i, a] * du0[a] + hold[2, i, a] * u1[a] \
                + hold[3, i, a] * du1[a]
        scratch[i] = acc
    for i in range(d2):
        x[i] = scratch[i]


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
def _deck_step(q, el, w0, w1, g0, g1, gmat_u, force, nk, step):
    """The deck's eigen-coordinates q one exact step on (force held linearly, g0 = G F at the
    step's start, g1 = G F at its end, filled here); then g0 <- g1."""
    n = force.shape[0]
    for k in range(nk):
        acc = 0.0j
        for j in range(n):
            acc += gmat_u[k, j] * force[j]
        g1[k] = acc
    if step > 0:
        for k in range(nk):
            q[k] = el[k] * q[k] + w0[k] * g0[k] + w1[k] * g1[k]
    for k in range(nk):
        g0[k] = g1[k]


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
def _track_bodies(lay, body_dofs, vehicle, vehicle_acc, t, peak, prev_s, prev_t, count):
    """Each body's bounce and pitch peaks (displacement with its rate, acceleration) at t."""
    d = vehicle_acc.shape[0]
    for kb in range(lay.nbody):
        for w in range(2):
            dof = body_dofs[kb, w]
            if dof >= 0:
                ch = lay.c_body + 4 * kb + 2 * w
                _track_smooth(ch, vehicle[dof], vehicle[d + dof], t, peak, prev_s, prev_t, count)
                _track(ch + 1, vehicle_acc[dof], t, peak, prev_s, prev_t, count)


def _work(lay, kmax: int) -> tuple:
    """The scratch arrays of :func:`superpose` (allocated here: it runs without numba's
    reference counting, which cost most of a fine step when arrays came out of tuples).

    Parameters
    ----------
    lay : the batch's kernel.Layout
    kmax : eigen-coordinates per deck
    """
    n, d, na, size, nch, nbody = lay.n, lay.d, lay.a, lay.size, lay.n_channels, lay.nbody
    d2 = 2 * d
    def zeros(k, count, dtype=float):
        return tuple(np.zeros(k, dtype=dtype) for _ in range(count))

    # in superpose's order: eigen-coordinates and weights, vehicle states, axle inputs,
    # modal forces, mode shapes, the smooth state, the outputs' trackers, the rms
    return (*zeros(kmax, 10, complex), *zeros(d2, 5), *zeros(na, 8), *zeros(n, 4),
            *zeros((na, n), 2), np.zeros(na, dtype=np.bool_), *zeros(size, 2), np.zeros(n),
            np.zeros(d2), np.zeros(d), np.zeros(nch), *zeros((nch, 2), 2),
            np.zeros(nch, dtype=np.int64), *zeros(nbody, 2))


@njit(cache=True, _nrt=False)
def superpose(lay, deck, car, convective, hist_t, hist_state, n_on, h, to_exit, n_total, dt_free,
              transition, hold, a_ride, b_disp, b_rate, start, roads, values, slopes, index,
              n_keep, lam, gmat, g_disp, g_rate, g_acc, g_force, g_stroke, g_stroke_rate,
              g_state, q_exit, peaks, rms, final, work):
    """Steps 2-4 of the module docstring for every scenario: fills ``peaks`` (B, channels,
    the kernel's order), ``rms`` (B, bodies) and ``final`` (B, state) (numba).

    The road part is the vehicle alone on the road (state xr) with the deck it drives
    (eigen-coordinates qr), plus the first feedback term: the vehicle alone riding qr's
    deck motion under its axles (xc) with the deck that drives (qc); what is left out is
    qc's motion under the axles, second order in the deck's compliance.

    Parameters
    ----------
    lay, deck, car : the batch's kernel.Layout, kernel.Deck, kernel.Car
    convective : the contact's convective term (v phi'(x) eta in the deck's rate)
    hist_t, hist_state, n_on : the smooth run's step times [s] (B, H), states, derivatives
        and left limits (B, H, 3 size), the exit's row (B,)
    h, to_exit, n_total : the fine grid (:func:`fine_grid`)
    dt_free : (B,) the kernel's free step [s]: the deck's outputs after the exit
    transition, hold, a_ride, b_disp, b_rate, start : the ride (B, ...) (vbi.engine.ride)
    roads, values, slopes : road rows and tables (vbi.engine.ride.road_tables)
    index, n_keep, lam, gmat : the decks' eigen data (held_force_structures)
    g_disp, g_rate, g_acc, g_force, g_stroke, g_stroke_rate, g_state : its output gains
    q_exit : (B, K) the smooth run's exit state of the deck in that eigenbasis
    peaks, rms, final : the outputs, filled in place
    work : the scratch arrays (:func:`_work`)
    """
    nb = h.shape[0]
    n, m, d, na, ns, npt = lay.n, lay.m, lay.d, lay.a, lay.s, lay.p
    size = lay.size
    d2 = 2 * d
    (qr, qc, q, el, w0, w1, gr0, gr1, gc0, gc1, xr, xc, scratch, xdot, xcdot, r0, v0,
     r1, v1, e0, ev0, e1, ev1, force_r, force_c, eta_r, eta_rd, shape, slope, on, sm,
     smd, eta, vehicle, vehicle_acc, peak, prev_s, prev_t, count, rms_acc, prev_sq) = work
    nch = lay.n_channels
    bdofs, lic, sax = car.body_dofs, car.lower_is_contact, car.susp_axle
    wheel = False
    for s in range(ns):
        if lic[s]:
            wheel = True
    for b in range(nb):
        u = index[b]
        nk = n_keep[u]
        v = car.speed[b]
        beta = deck.beta[b]
        span = math.pi / beta
        hb = h[b]
        row = roads[b]
        kx = to_exit[b]
        # this scenario's arrays, taken once (a view per use would cost a reference count)
        trans, hld, ar, bd, br = transition[b], hold[b], a_ride[b], b_disp[b], b_rate[b]
        gm, gs, gd, gr, ga, gfo = gmat[u], g_state[u], g_disp[u], g_rate[u], g_acc[u], g_force[u]
        gst, gsr, hs, ht = g_stroke[u], g_stroke_rate[u], hist_state[b], hist_t[b]
        off, kcb, ccb, con = car.offset[b], car.kc[b], car.cc[b], car.contact[b]
        upp, low, phip, phit = car.upper[b], car.lower[b], deck.phi_pts[b], deck.phi_t[b]
        for k in range(nk):
            el[k], w0[k], w1[k] = linear_hold(lam[u, k], hb)
            qr[k] = 0.0j
            qc[k] = 0.0j
        for i in range(d2):
            xr[i] = start[b, i]
            xc[i] = 0.0
        peak[:] = 0.0
        count[:] = 0
        rms_acc[:] = 0.0
        prev_sq[:] = 0.0
        e0[:] = 0.0
        ev0[:] = 0.0
        i_coarse = 0
        last = n_on[b]
        for step in range(kx + 1):  # the crossing, to the last exit
            t = step * hb
            # the vehicle alone on the road, one exact step on
            for a in range(na):
                r1[a], v1[a] = hermite_flat(row, 1, values, slopes, v * t - off[a])
                v1[a] *= v
                xa = v * t - off[a]
                on[a] = step <= kx and 0.0 <= xa <= span
                if on[a]:
                    for j in range(n):
                        shape[a, j] = math.sin((j + 1) * beta * xa)
                        slope[a, j] = (j + 1) * beta * math.cos((j + 1) * beta * xa)
            if step > 0:
                _ride_step(trans, hld, xr, scratch, r0, v0, r1, v1)
            # the deck it drives, and that deck's motion under the axles
            _deck_forces(kcb, ccb, con, xr, r1, v1, on, shape, force_r)
            _deck_step(qr, el, w0, w1, gr0, gr1, gm, force_r, nk, step)
            for j in range(n):
                eta_r[j] = _re_dot(gs, j, qr, nk)
                eta_rd[j] = _re_dot(gs, n + j, qr, nk)
            for a in range(na):
                e1[a] = 0.0
                ev1[a] = 0.0
                if on[a]:
                    for j in range(n):
                        e1[a] += shape[a, j] * eta_r[j]
                        ev1[a] += shape[a, j] * eta_rd[j]
                        if convective:
                            ev1[a] += v * slope[a, j] * eta_r[j]
            # the first feedback term: the vehicle riding that motion, the deck it drives
            if step > 0:
                _ride_step(trans, hld, xc, scratch, e0, ev0, e1, ev1)
            _deck_forces(kcb, ccb, con, xc, e1, ev1, on, shape, force_c)
            _deck_step(qc, el, w0, w1, gc0, gc1, gm, force_c, nk, step)
            for a in range(na):
                r0[a] = r1[a]
                v0[a] = v1[a]
                e0[a] = e1[a]
                ev0[a] = ev1[a]
            # the smooth part: Hermite between the kernel's steps; at the exit it joins
            # the road part (deck eigen-coordinates and ride state), which carries on alone
            smooth = step < kx
            if step == kx:
                for k in range(nk):
                    qc[k] += q_exit[b, k]
                for i in range(d2):
                    xr[i] += hs[last, lay.q + i]
            if smooth:
                while i_coarse + 1 < last and ht[i_coarse + 1] <= t:
                    i_coarse += 1
                t0 = ht[i_coarse]
                dt = ht[i_coarse + 1] - t0
                uu = (t - t0) / dt
                for i in range(size):
                    m1 = hs[i_coarse + 1, 2 * size + i]
                    if math.isnan(m1):
                        m1 = hs[i_coarse + 1, size + i]
                    sm[i], smd[i] = _hermite(hs[i_coarse, i], hs[i_coarse, size + i],
                                             hs[i_coarse + 1, i], m1, dt, uu)
            else:
                for i in range(size):
                    sm[i] = 0.0
                    smd[i] = 0.0
            for k in range(nk):
                q[k] = qr[k] + qc[k]
            # the outputs, the kernel's channels
            for pt in range(npt):
                disp = _re_dot(gd, pt, q, nk)
                rate = _re_dot(gr, pt, q, nk)
                acc = _re_dot(ga, pt, q, nk)
                for j in range(n):
                    acc += gfo[pt, j] * (force_r[j] + force_c[j])
                    disp += phip[pt, j] * sm[j]
                    rate += phip[pt, j] * sm[n + j]
                    acc += phip[pt, j] * smd[n + j]
                _track_smooth(lay.c_disp + pt, disp, rate, t, peak, prev_s, prev_t, count)
                _track(lay.c_acc + pt, acc, t, peak, prev_s, prev_t, count)
            for i in range(m):
                stroke = _re_dot(gst, i, q, nk) + sm[lay.z + i]
                rate = _re_dot(gsr, i, q, nk) + sm[lay.zd + i]
                for j in range(n):
                    stroke -= phit[i, j] * sm[j]
                    rate -= phit[i, j] * sm[n + j]
                _track_smooth(lay.c_tmd + i, stroke, rate, t, peak, prev_s, prev_t, count)
            _rate(ar, bd, br, xr, r1, v1, xdot)
            _rate(ar, bd, br, xc, e1, ev1, xcdot)
            for i in range(d):
                vehicle[i] = xr[i] + xc[i] + sm[lay.q + i]
                vehicle[d + i] = xr[d + i] + xc[d + i] + sm[lay.qd + i]
                vehicle_acc[i] = xdot[d + i] + xcdot[d + i] + smd[lay.qd + i]
            _track_bodies(lay, bdofs, vehicle, vehicle_acc, t, peak, prev_s, prev_t, count)
            for kb in range(lay.nbody):
                sq = vehicle_acc[bdofs[kb, 0]] ** 2
                if step > 0:
                    rms_acc[kb] += 0.5 * (prev_sq[kb] + sq) * hb
                prev_sq[kb] = sq
            if ns:
                if wheel:
                    for j in range(n):
                        eta[j] = sm[j] + _re_dot(gs, j, q, nk)
                for s in range(ns):
                    y = 0.0
                    lo = 0.0
                    for i in range(d):
                        y += upp[s, i] * vehicle[i]
                        lo += low[s, i] * vehicle[i]
                    if lic[s]:
                        a = sax[s]
                        lo = r1[a]
                        if on[a]:
                            for j in range(n):
                                lo += shape[a, j] * eta[j]
                    _track(lay.c_stroke + s, y - lo, t, peak, prev_s, prev_t, count)
        # the free phase: the vehicle (both parts now one) rides the road on the fine grid,
        # the deck is free: its outputs at the kernel's free step, as a smooth run samples
        for i in range(d2):
            xr[i] += xc[i]
        stride = max(1, int(dt_free[b] / hb))
        since = 0
        for step in range(kx + 1, n_total[b] + 1):
            t = step * hb
            for a in range(na):
                r1[a], v1[a] = hermite_flat(row, 1, values, slopes, v * t - off[a])
                v1[a] *= v
            _ride_step(trans, hld, xr, scratch, r0, v0, r1, v1)
            for a in range(na):
                r0[a] = r1[a]
                v0[a] = v1[a]
            _rate(ar, bd, br, xr, r1, v1, xdot)
            for i in range(d):
                vehicle[i] = xr[i]
                vehicle[d + i] = xr[d + i]
                vehicle_acc[i] = xdot[d + i]
            _track_bodies(lay, bdofs, vehicle, vehicle_acc, t, peak, prev_s, prev_t, count)
            since += 1
            if since == stride or step == n_total[b]:
                for k in range(nk):
                    q[k] *= np.exp(lam[u, k] * (since * hb))
                since = 0
                for pt in range(npt):
                    _track_smooth(lay.c_disp + pt, _re_dot(gd, pt, q, nk),
                                  _re_dot(gr, pt, q, nk), t, peak, prev_s, prev_t, count)
                    _track(lay.c_acc + pt, _re_dot(ga, pt, q, nk), t, peak, prev_s, prev_t,
                           count)
                for i in range(m):
                    _track_smooth(lay.c_tmd + i, _re_dot(gst, i, q, nk), _re_dot(gsr, i, q, nk),
                                  t, peak, prev_s, prev_t, count)
        for c in range(nch):
            peaks[b, c] = peak[c]
        for kb in range(lay.nbody):
            rms[b, kb] = math.sqrt(rms_acc[kb] / (kx * hb))
        for i in range(2 * n + 2 * m):
            at = i if i < 2 * n else i + d2
            final[b, at] = _re_dot(gs, i, q, nk)
        for i in range(d2):
            final[b, lay.q + i] = xr[i]
        for i in range(ns):
            final[b, lay.ua + i] = 0.0
