"""The seeds of one speed as lanes: rough.superpose for Monte Carlo batches, bit-identical,
faster.

A Monte Carlo batch's seeds of one speed share everything but the road: the fine grid, the
ride propagators, the hold weights, the mode shapes under the axles at each fine time and
the smooth run. :func:`superpose` steps them together, the lane (seed) index innermost:
the shared coefficients are scalars and each helper is a loop over the lanes that LLVM
vectorises (AVX2, without ``fastmath``). Each lane's arithmetic is rough.superpose's in its
order, complex coordinates held as real and imaginary arrays with numba's own product
(ac - bd) + i(ad + bc), so the outputs are **bit-identical** to it (``tests/test_lanes.py``):
a seed's peaks do not depend on which path or which chunk ran it.

:func:`vbi.engine.rough.run_rough` takes this path when every group of scenarios that can
share lanes (:func:`plan`) has at least :data:`MIN_LANES` members, or
:data:`MIN_LANES_GENERIC` when the batch would otherwise run the generic scalar path; with
one or a few seeds a speed a lane is slower than a scenario of the scalar path
(docs/roughness.md, Cost).
After the last exit the lanes' decks run alone, still as lanes (:func:`_free_deck`,
``rough._free_deck``'s samples), and under the run's window (``output.vehicle_window=run``) the
lanes' vehicles ride the road on (:func:`_free_ride`, rough._free_phase's ride).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from vbi.engine import rough
from vbi.engine.kernel import _cubic_peak
from vbi.engine.moving_force import linear_hold

#: the fewest scenarios a lane group may hold for a batch to take this path instead of the
#: unrolled scalar one (vbi.engine.unrolled): 16 lanes read 3.4x-3.7x a smooth scenario,
#: 64 lanes 2.6x-2.9x, the unrolled path 3.7x-4.3x, one lane 24.6x
#: (benchmarks/bench_lanes.py); since the vectorised trackers (2026-12-24) 16 lanes 2.98x,
#: 64 lanes 1.80x, the unrolled path 4.32x (fewer lanes not measured against it yet); since
#: the lanes' free deck and road windows 16 lanes 2.89x, 64 lanes 1.57x, unrolled 4.22x
MIN_LANES = 16
#: the same instead of the generic scalar path (a batch too small for the unrolled one, or
#: a layout too large for it): groups of 8 seeds read 5.5x a smooth scenario against the
#: generic path's 8.6x in the same run, of 6 seeds 7.4x against 9.3x, of 4 seeds 8.9x
#: against 9.7x (bench_lanes.py --seeds 8 --lanes 8, --seeds 12 --lanes 6, --seeds 4
#: --lanes 4; 2026-12-24)
MIN_LANES_GENERIC = 8


def fewest_lanes(against_unrolled: bool) -> int:
    """The fewest scenarios a lane group may hold for a batch to take the lanes:
    :data:`MIN_LANES` when the batch would otherwise run the unrolled scalar path,
    :data:`MIN_LANES_GENERIC` when it would run the generic one.

    Parameters
    ----------
    against_unrolled : whether the scalar path would be the unrolled one
    """
    return MIN_LANES if against_unrolled else MIN_LANES_GENERIC


#: the most lanes stepped together (a larger group is split into near-equal parts)
MAX_LANES = 64
#: the road cells of each axle's window of the lanes' tables (:func:`_fill_window`)
WINDOW = 16


class Lanes(NamedTuple):
    """Scratch of :func:`superpose` for G lanes: rough.Scratch's fields with the lane index
    last, complex ones split into real and imaginary parts, then what the lanes share.

    Parameters
    ----------
    xr, xc, tmp, xdot, vehicle : (2D, G) the ride, the feedback ride, scratch, the rate (of
        both rides' sum on the crossing, of xr after it; the bodies' acceleration rows
        only), the whole vehicle state [m, m/s] (its displacements and the bodies' rates)
    vehicle_acc : (D, G) its accelerations (the bodies' rows)
    r0, v0, r1, v1, e0, ev0, e1, ev1 : (A, G) road and deck motion under the axles [m, m/s]
    cell0, wrap : (A, G) the axles' road table cells at the entry, periods passed since
    force_r, force_c, eta_r, eta_rd : (n, G) modal forces, deck modes and rates
    qr_re, qr_im, qc_re, qc_im, q_re, q_im : (K, G) the decks driven by the ride, by the
        feedback ride, their sum
    cr_re, cr_im, cc_re, cc_im : (K, G) the two decks' carries, w0 G F of the step's start
    acc0, acc1, acc2, acc3 : (G,) per-lane sums
    peak, prev_s, prev_t, count : (channels, [2,] G) the trackers (kernel.Trackers); the
        sample times and counts, which the lanes share, in lane 0 only
    prev_d : (channels, 2, G) :func:`_track_lanes`' last two difference quotients
    hit : (G,) bool, the lanes whose smooth channel's rate changed sign (scratch)
    rms : (2, bodies, G) the rms integrals and the previous squares
    lane_b, first : (G,) the lanes' scenarios, their road tables' starts
    win_v, win_m, win_base : (A, WINDOW, G) each axle's window of the lanes' road cells,
        values [m] and slopes times the spacing [m], (A,) its first cell
    order, starts : the batch's lane groups (:func:`plan`)
    el_re, el_im : (K,) e^{lambda h}, shared
    h0_re, h0_im, h1_re, h1_im : (K, n) the linear hold's weights times the modal force
        weights, w0 G and w1 G, shared
    shape, slope : (A, n) mode shapes and slopes under the axles, shared
    on : (A,) bool, the axle on the span
    sm, smd : (size,) the smooth state and its rate at a fine time, shared
    ef_re, ef_im : (K,) e^{lambda elapsed} from one free deck sample to the next, shared (on
        the crossing: :func:`_stroke_contact`'s gains)
    """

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
    qr_re: np.ndarray
    qr_im: np.ndarray
    qc_re: np.ndarray
    qc_im: np.ndarray
    q_re: np.ndarray
    q_im: np.ndarray
    cr_re: np.ndarray
    cr_im: np.ndarray
    cc_re: np.ndarray
    cc_im: np.ndarray
    acc0: np.ndarray
    acc1: np.ndarray
    acc2: np.ndarray
    acc3: np.ndarray
    peak: np.ndarray
    prev_s: np.ndarray
    prev_t: np.ndarray
    count: np.ndarray
    prev_d: np.ndarray
    hit: np.ndarray
    rms: np.ndarray
    lane_b: np.ndarray
    first: np.ndarray
    win_v: np.ndarray
    win_m: np.ndarray
    win_base: np.ndarray
    order: np.ndarray
    starts: np.ndarray
    # shared by the lanes
    el_re: np.ndarray
    el_im: np.ndarray
    h0_re: np.ndarray
    h0_im: np.ndarray
    h1_re: np.ndarray
    h1_im: np.ndarray
    shape: np.ndarray
    slope: np.ndarray
    on: np.ndarray
    sm: np.ndarray
    smd: np.ndarray
    ef_re: np.ndarray
    ef_im: np.ndarray


def lanes(lay, kmax: int, order: np.ndarray, starts: np.ndarray) -> Lanes:
    """The :class:`Lanes` of a batch's lane groups.

    Parameters
    ----------
    lay : the batch's kernel.Layout
    kmax : eigen-coordinates per deck
    order, starts : :func:`plan`'s groups
    """
    g = int(np.diff(starts).max())
    n, d2, na, nch = lay.n, 2 * lay.d, lay.a, lay.n_channels

    def z(*shape, dtype=float):
        return np.zeros((*shape, g), dtype=dtype)

    return Lanes(z(d2), z(d2), z(d2), z(d2), z(d2), z(lay.d),
                 *(z(na) for _ in range(10)), *(z(n) for _ in range(4)),
                 *(z(kmax) for _ in range(10)), z(), z(), z(), z(),
                 z(nch), z(nch, 2), z(nch, 2), z(nch, dtype=np.int64), z(nch, 2), z(dtype=np.bool_),
                 z(2, lay.nbody),
                 np.zeros(g, dtype=np.int64), np.zeros(g, dtype=np.int64),
                 z(na, WINDOW), z(na, WINDOW), np.zeros(na, dtype=np.int64),
                 np.ascontiguousarray(order, dtype=np.int64),
                 np.ascontiguousarray(starts, dtype=np.int64),
                 np.zeros(kmax), np.zeros(kmax), *(np.zeros((kmax, n)) for _ in range(4)),
                 np.zeros((na, n)), np.zeros((na, n)), np.zeros(na, dtype=np.bool_),
                 np.zeros(lay.size), np.zeros(lay.size), np.zeros(kmax), np.zeros(kmax))


@njit(cache=True, inline="always")
def _track_even_l(c, g, s, peak, prev_s):
    """rough._track_even for lane g."""
    y0 = prev_s[c, 0, g]
    y1 = prev_s[c, 1, g]
    e = s - y0
    den = s - 2.0 * y1 + y0
    a1 = abs(y1)
    ok = (a1 >= abs(y0)) & (a1 >= abs(s)) & (den != 0.0)
    vertex = abs(y1 - 0.125 * e * e / (den if ok else 1.0))
    peak[c, g] = max(peak[c, g], max(vertex if ok else 0.0, abs(s)))
    prev_s[c, 0, g] = y1
    prev_s[c, 1, g] = s


@njit(cache=True, inline="always")
def _track_lanes(c, ng, s, t, peak, prev_s, prev_t, prev_d, count, hit):
    """kernel._track for every lane, s (G,) the samples at t, bit-identical: the peaks of
    |s|, the shift and a bound on the parabola's vertex across the lanes without branches
    (vectorised), the vertex itself (:func:`_vertex_l`) only on the lanes the bound lets
    reach their peak, marked in ``hit`` (G,).

    kernel._track keeps the vertex of the parabola through the last three samples when the
    middle one is the largest |s|, the vertex lies between the outer ones and exceeds the
    peak. Its value is |y1 - b^2 / (4 curv)|, and with the vertex within h = max(h1, h2) of
    the middle sample, b^2 / (4 |curv|) = |b| |sv| / 2 <= |b| h / 2, where b, the rate at
    the middle sample, is the mean of the two difference quotients d1, d2 weighted by
    h2 / (h1 + h2) and h1 / (h1 + h2). So the vertex is at most |y1| + |b| h / 2, with b
    computed from those weights here (its rounding against kernel._track's b bounded by
    adding 1e-12 (|d1| + |d2|), the vertex's rounding by the factor 1 + 1e-9). Where that
    bound does not reach the peak kernel._track keeps nothing, and the three divisions and
    the vertex are skipped (a broadband signal's |s| has a local maximum about every third
    sample, one near its running peak far more rarely). The first difference quotient is
    the previous sample's second, the same operands: it is carried in ``prev_d[c, 0]``
    (channels, 2, G) and the one before it kept in ``prev_d[c, 1]`` for the vertex. The
    lanes share their times and sample counts: those are kept in lane 0 only
    (``prev_t[c, :, 0]``, ``count[c, 0]``).
    The functions that inline it compile with numba's numpy error model: before a lane's
    second sample it divides by a zero step and discards the result, which Python's model
    would raise on."""
    t1 = prev_t[c, 1, 0]
    h1 = t1 - prev_t[c, 0, 0]
    h2 = t - t1
    seen = count[c, 0] >= 2
    reach = 0.5 * max(h1, h2)
    w1 = h2 / (h1 + h2)
    w2 = h1 / (h1 + h2)
    rare = False
    for g in range(ng):
        sg = s[g]
        y0 = prev_s[c, 0, g]
        y1 = prev_s[c, 1, g]
        d1 = prev_d[c, 0, g]
        d2 = (sg - y1) / h2
        a1 = abs(y1)
        p = peak[c, g]
        rate = abs(d1 * w1 + d2 * w2) + 1e-12 * (abs(d1) + abs(d2))
        near = (seen & (a1 >= abs(y0)) & (a1 >= abs(sg))
                & ((a1 + reach * rate) * (1.0 + 1e-9) >= p))
        hit[g] = near
        rare |= near
        a = abs(sg)
        peak[c, g] = a if a > p else p
        prev_s[c, 0, g] = y1
        prev_s[c, 1, g] = sg
        prev_d[c, 1, g] = d1
        prev_d[c, 0, g] = d2
    if rare:
        for g in range(ng):
            if hit[g]:
                _vertex_l(c, g, h1, h2, peak, prev_s, prev_d)
    prev_t[c, 0, 0] = t1
    prev_t[c, 1, 0] = t
    count[c, 0] += 1


@njit(cache=True, inline="always")
def _vertex_l(c, g, h1, h2, peak, prev_s, prev_d):
    """kernel._track's vertex for lane g after :func:`_track_lanes`' shift (the middle
    sample now prev_s[c, 0, g], its quotients prev_d[c, 1, g] and prev_d[c, 0, g]): the
    peak becomes the vertex where kernel._track keeps it. The peak is already max(|s|, the
    old peak), and a vertex above that is above the old peak and above |s|, so this is
    kernel._track's choice, in its arithmetic."""
    y1 = prev_s[c, 0, g]
    d1 = prev_d[c, 1, g]
    d2 = prev_d[c, 0, g]
    curv = (d2 - d1) / (h1 + h2)
    b = d1 + curv * h1
    sv = -b / (2.0 * curv)
    val = abs(y1 + b * sv + curv * sv * sv)
    if (curv != 0.0) & (-h1 <= sv) & (sv <= h2) & (val > peak[c, g]):
        peak[c, g] = val


@njit(cache=True, inline="always")
def _track_smooth_lanes(c, ng, s, ds, t, peak, prev_s, prev_t, count, hit):
    """kernel._track_smooth for every lane, s, ds (G,) the samples and their rates at t: the
    peaks of |s| and the shift across the lanes (vectorised), the cubic's interior extrema
    (:func:`_interior_l`) only on the lanes whose rate changed sign, marked in ``hit`` (G,)
    in the vectorised pass (not every lane's rates reloaded whenever one lane turned), in
    kernel._track_smooth's arithmetic: bit-identical. The sample time and count are
    lane 0's (:func:`_track_lanes`); ``prev_t[c, 0]`` holds each lane's previous rate."""
    rare = False
    seen = count[c, 0] >= 1
    for g in range(ng):
        a = abs(s[g])
        p = peak[c, g]
        peak[c, g] = a if a > p else p
        turned = seen & (prev_t[c, 0, g] * ds[g] <= 0.0)
        hit[g] = turned
        rare |= turned
    if rare:
        for g in range(ng):
            if hit[g]:
                _interior_l(c, g, s[g], ds[g], t, peak, prev_s, prev_t)
    for g in range(ng):
        prev_s[c, 1, g] = s[g]
        prev_t[c, 0, g] = ds[g]
    prev_t[c, 1, 0] = t
    count[c, 0] += 1


@njit(cache=True, inline="always")
def _interior_l(c, g, s, ds, t, peak, prev_s, prev_t):
    """The interior extrema of kernel._track_smooth's cubic for lane g (before the shift),
    whose rates :func:`_track_smooth_lanes` found of opposite signs or zero."""
    h = t - prev_t[c, 1, 0]
    if h > 0.0:
        peak[c, g] = _cubic_peak(prev_s[c, 1, g], prev_t[c, 0, g], s, ds, h, peak[c, g])


@njit(cache=True, inline="always")
def _track_even_lanes(c, ng, s, peak, prev_s):
    """:func:`_track_even_l` for every lane, s (G,) the samples."""
    for g in range(ng):
        _track_even_l(c, g, s[g], peak, prev_s)


@njit(cache=True, inline="always")
def _ride_step_l(tr, hd, x, tmp, u0, du0, u1, du1, ng):
    """rough._ride_step on every lane, two rows in each pass over the lanes (a state has
    2D rows; each row's sum in rough's order)."""
    d2 = x.shape[0]
    na = u0.shape[0]
    for i in range(0, d2, 2):
        r = i + 1
        c, e = tr[i, 0], tr[r, 0]
        for g in range(ng):
            xg = x[0, g]
            tmp[i, g] = 0.0 + c * xg
            tmp[r, g] = 0.0 + e * xg
        for j in range(1, d2 - 1 if na else d2):
            c, e = tr[i, j], tr[r, j]
            for g in range(ng):
                xg = x[j, g]
                tmp[i, g] += c * xg
                tmp[r, g] += e * xg
        if na:  # the last column and the first axle's hold in one pass
            c, e = tr[i, d2 - 1], tr[r, d2 - 1]
            c0, c1, c2, c3 = hd[0, i, 0], hd[1, i, 0], hd[2, i, 0], hd[3, i, 0]
            e0, e1, e2, e3 = hd[0, r, 0], hd[1, r, 0], hd[2, r, 0], hd[3, r, 0]
            for g in range(ng):
                xg = x[d2 - 1, g]
                p0, p1, p2, p3 = u0[0, g], du0[0, g], u1[0, g], du1[0, g]
                v = tmp[i, g] + c * xg
                tmp[i, g] = v + (c0 * p0 + c1 * p1 + c2 * p2 + c3 * p3)
                v = tmp[r, g] + e * xg
                tmp[r, g] = v + (e0 * p0 + e1 * p1 + e2 * p2 + e3 * p3)
        for a in range(1, na):
            c0, c1, c2, c3 = hd[0, i, a], hd[1, i, a], hd[2, i, a], hd[3, i, a]
            e0, e1, e2, e3 = hd[0, r, a], hd[1, r, a], hd[2, r, a], hd[3, r, a]
            for g in range(ng):
                p0, p1, p2, p3 = u0[a, g], du0[a, g], u1[a, g], du1[a, g]
                tmp[i, g] += c0 * p0 + c1 * p1 + c2 * p2 + c3 * p3
                tmp[r, g] += e0 * p0 + e1 * p1 + e2 * p2 + e3 * p3
    for i in range(0, d2, 2):
        for g in range(ng):
            x[i, g] = tmp[i, g]
            x[i + 1, g] = tmp[i + 1, g]


@njit(cache=True, inline="always")
def _deck_forces_l(kc, cc, contact, x, u, du, force, w, ng):
    """rough._deck_forces on every lane (the axles on the span and their mode shapes from
    w.on and w.shape; w.acc3, w.acc0, w.acc1 (G,) scratch)."""
    on, shape, fa, p, pd = w.on, w.shape, w.acc3, w.acc0, w.acc1
    d = contact.shape[1]
    n = force.shape[0]
    written = False
    for a in range(on.shape[0]):
        if on[a] and kc[a] != 0.0:
            k_a, c_a = kc[a], cc[a]
            ci = contact[a, 0]
            for g in range(ng):
                p[g] = 0.0 + ci * x[0, g]
                pd[g] = 0.0 + ci * x[d, g]
            for i in range(1, d):
                ci = contact[a, i]
                for g in range(ng):
                    p[g] += ci * x[i, g]
                    pd[g] += ci * x[d + i, g]
            for g in range(ng):
                fa[g] = k_a * (p[g] - u[a, g]) + c_a * (pd[g] - du[a, g])
            for j in range(n):
                sh = shape[a, j]
                if written:
                    for g in range(ng):
                        force[j, g] += sh * fa[g]
                else:
                    for g in range(ng):
                        force[j, g] = 0.0 + sh * fa[g]
            written = True
    if not written:
        for j in range(n):
            for g in range(ng):
                force[j, g] = 0.0


@njit(cache=True, inline="always")
def _deck_step_l(q_re, q_im, w, cr_re, cr_im, force, nk, step, ng):
    """rough._deck_step on every lane: numba's complex product written out. Per coordinate
    the force terms' sums start in the first mode's pass (as :func:`_re_dot2_l`'s) and the
    recurrence and the new carry are written in the last one: the same numbers."""
    n = force.shape[0]  # a deck has a mode at least
    p_re, p_im, c_re, c_im = w.acc0, w.acc1, w.acc2, w.acc3
    for k in range(nk):
        if n == 1:
            for g in range(ng):
                p_re[g] = 0.0
                p_im[g] = 0.0
                c_re[g] = 0.0
                c_im[g] = 0.0
        for j in range(n - 1):
            a1, b1, a0, b0 = w.h1_re[k, j], w.h1_im[k, j], w.h0_re[k, j], w.h0_im[k, j]
            if j == 0:
                for g in range(ng):
                    f = force[0, g]
                    p_re[g] = 0.0 + a1 * f
                    p_im[g] = 0.0 + b1 * f
                    c_re[g] = 0.0 + a0 * f
                    c_im[g] = 0.0 + b0 * f
            else:
                for g in range(ng):
                    f = force[j, g]
                    p_re[g] += a1 * f
                    p_im[g] += b1 * f
                    c_re[g] += a0 * f
                    c_im[g] += b0 * f
        j = n - 1
        a1, b1, a0, b0 = w.h1_re[k, j], w.h1_im[k, j], w.h0_re[k, j], w.h0_im[k, j]
        if step > 0:
            er, ei = w.el_re[k], w.el_im[k]
            for g in range(ng):
                f = force[j, g]
                pr = p_re[g] + a1 * f
                pi = p_im[g] + b1 * f
                qr = q_re[k, g]
                qi = q_im[k, g]
                q_re[k, g] = er * qr - ei * qi + cr_re[k, g] + pr
                q_im[k, g] = er * qi + ei * qr + cr_im[k, g] + pi
                cr_re[k, g] = c_re[g] + a0 * f
                cr_im[k, g] = c_im[g] + b0 * f
        else:
            for g in range(ng):
                f = force[j, g]
                cr_re[k, g] = c_re[g] + a0 * f
                cr_im[k, g] = c_im[g] + b0 * f


@njit(cache=True, inline="always")
def _re_dot2_l(ga, ra, gb, rb, q_re, q_im, nk, out_a, out_b, ng, plus=(0.0, 0.0),
               add=False):
    """moving_force._re of two gain rows for every lane, on the same coordinates in one
    pass over them (each sum in its order: the same numbers). The sums start from 0.0 +
    the first term, in the pass that computes it (0.0 + x is not x for x = -0.0, so this
    is the arithmetic of a zeroed sum, one pass fewer); so do the other lane sums. With
    ``add``, plus = (plus_a, plus_b) added to the sums in their last pass (a sum + plus,
    as rough's scalar code adds them)."""
    plus_a, plus_b = plus
    if nk == 0:
        for g in range(ng):
            out_a[g] = 0.0 + plus_a if add else 0.0
            out_b[g] = 0.0 + plus_b if add else 0.0
        return
    for k in range(nk):
        a, b = ga[ra, k].real, ga[ra, k].imag
        c, e = gb[rb, k].real, gb[rb, k].imag
        if k == 0 and nk == 1 and add:
            for g in range(ng):
                qr = q_re[0, g]
                qi = q_im[0, g]
                out_a[g] = (0.0 + (a * qr - b * qi)) + plus_a
                out_b[g] = (0.0 + (c * qr - e * qi)) + plus_b
        elif k == 0:
            for g in range(ng):
                qr = q_re[0, g]
                qi = q_im[0, g]
                out_a[g] = 0.0 + (a * qr - b * qi)
                out_b[g] = 0.0 + (c * qr - e * qi)
        elif k == nk - 1 and add:
            for g in range(ng):
                qr = q_re[k, g]
                qi = q_im[k, g]
                out_a[g] = (out_a[g] + (a * qr - b * qi)) + plus_a
                out_b[g] = (out_b[g] + (c * qr - e * qi)) + plus_b
        else:
            for g in range(ng):
                qr = q_re[k, g]
                qi = q_im[k, g]
                out_a[g] += a * qr - b * qi
                out_b[g] += c * qr - e * qi


@njit(cache=True, inline="always")
def _re_dot3_l(ga, gb, gc, r, q_re, q_im, nk, out_a, out_b, out_c, ng, plus):
    """:func:`_re_dot2_l` of row r of three gains on the same coordinates in one pass,
    plus = (plus_a, plus_b) added to the first two sums in their last pass."""
    plus_a, plus_b = plus
    if nk == 0:
        for g in range(ng):
            out_a[g] = 0.0 + plus_a
            out_b[g] = 0.0 + plus_b
            out_c[g] = 0.0
        return
    for k in range(nk):
        a, b = ga[r, k].real, ga[r, k].imag
        c, e = gb[r, k].real, gb[r, k].imag
        f, h = gc[r, k].real, gc[r, k].imag
        if k == 0 and nk == 1:
            for g in range(ng):
                qr = q_re[0, g]
                qi = q_im[0, g]
                out_a[g] = (0.0 + (a * qr - b * qi)) + plus_a
                out_b[g] = (0.0 + (c * qr - e * qi)) + plus_b
                out_c[g] = 0.0 + (f * qr - h * qi)
        elif k == 0:
            for g in range(ng):
                qr = q_re[0, g]
                qi = q_im[0, g]
                out_a[g] = 0.0 + (a * qr - b * qi)
                out_b[g] = 0.0 + (c * qr - e * qi)
                out_c[g] = 0.0 + (f * qr - h * qi)
        elif k == nk - 1:
            for g in range(ng):
                qr = q_re[k, g]
                qi = q_im[k, g]
                out_a[g] = (out_a[g] + (a * qr - b * qi)) + plus_a
                out_b[g] = (out_b[g] + (c * qr - e * qi)) + plus_b
                out_c[g] += f * qr - h * qi
        else:
            for g in range(ng):
                qr = q_re[k, g]
                qi = q_im[k, g]
                out_a[g] += a * qr - b * qi
                out_b[g] += c * qr - e * qi
                out_c[g] += f * qr - h * qi


@njit(cache=True, inline="always")
def _rate_l(am, bd, br, x, u, du, out, ng, i):
    """Row i of rough._rate on every lane (an acceleration: i >= d)."""
    d2 = x.shape[0]
    for g in range(ng):
        out[i, g] = 0.0
    for j in range(d2):
        c = am[i, j]
        for g in range(ng):
            out[i, g] += c * x[j, g]
    for a in range(u.shape[0]):
        c0, c1 = bd[i, a], br[i, a]
        for g in range(ng):
            out[i, g] += c0 * u[a, g] + c1 * du[a, g]


@njit(cache=True, inline="always")
def _rate_sum_l(am, bd, br, x, y, u, e, du, de, out, ng, i):
    """Acceleration row i of rough._vehicle_outputs' rate of the two rides' sum x + y
    under the inputs' sums u + e, du + de, on every lane."""
    d2 = x.shape[0]
    c = am[i, 0]
    for g in range(ng):
        out[i, g] = 0.0 + c * (x[0, g] + y[0, g])
    for j in range(1, d2):
        c = am[i, j]
        for g in range(ng):
            out[i, g] += c * (x[j, g] + y[j, g])
    for a in range(u.shape[0]):
        c0, c1 = bd[i, a], br[i, a]
        for g in range(ng):
            out[i, g] += c0 * (u[a, g] + e[a, g]) + c1 * (du[a, g] + de[a, g])


@njit(cache=True, inline="always")
def _anchor(b0, x_first, car, roads, w, ng):
    """rough._anchor_cells at the first axle's position x_first [m] for every lane, and
    each lane's table start (w.first); returns whether every lane sits at the same cell of
    tables of one spacing and length."""
    off = car.offset[b0]
    row0 = roads.rows[w.lane_b[0]]
    shared = True
    for g in range(ng):
        row = roads.rows[w.lane_b[g]]
        w.first[g] = int(row[4])
        shared &= row[2] == row0[2] and row[5] == row0[5]
        for a in range(w.on.shape[0]):
            w.cell0[a, g] = rough._cell_at(row, x_first - off[a])
            w.wrap[a, g] = 0.0
            shared &= w.cell0[a, g] == w.cell0[a, 0]
    for a in range(w.on.shape[0]):
        w.win_base[a] = -WINDOW  # empty: the first lookup fills it
    return shared


@njit(cache=True, inline="always")
def _fill_window(a, j, dx, n_cells, roads, w, ng):
    """Axle a's window (w.win_v, w.win_m, lane index last): :data:`WINDOW` cells of each
    lane's table from cell j on, wrapping, the values and the slopes times dx, as
    rough._road_in_cell reads them. One pass along each table; the lanes' cells side by
    side then load as vectors (before, each step gathered four points from 64 tables,
    which LLVM left scalar)."""
    w.win_base[a] = j
    for g in range(ng):
        f = w.first[g]
        cell = j
        for at in range(WINDOW):
            w.win_v[a, at, g] = roads.values[f + cell]
            w.win_m[a, at, g] = roads.slopes[f + cell] * dx
            cell = cell + 1 if cell + 1 < n_cells else 0


@njit(cache=True, inline="always")
def _road_at(a, step, rate, v, shared, roads, w, ng):
    """rough._road_cells for axle a on every lane (w.r1, w.v1): with ``shared`` one cell
    and one set of vbi.road.hermite_unit's weights for all lanes, the same sums per lane,
    the cells read from the axle's window (:func:`_fill_window`)."""
    if shared:
        row = roads.rows[w.lane_b[0]]
        dx, n_cells = row[2], row[5]
        p = w.cell0[a, 0] + step * rate - w.wrap[a, 0]
        while p >= n_cells:
            w.wrap[a, 0] += n_cells
            p -= n_cells
        j = int(p)
        t = p - j
        t2 = t * t
        t3 = t2 * t
        c0, c1, c2, c3 = 2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + t, -2 * t3 + 3 * t2, t3 - t2
        e0, e1, e2, e3 = 6 * t2 - 6 * t, 3 * t2 - 4 * t + 1, -6 * t2 + 6 * t, 3 * t2 - 2 * t
        at = j - w.win_base[a]
        if at < 0 or at + 1 >= WINDOW:  # the axle left its window (or wrapped): refill
            _fill_window(a, j, dx, int(n_cells), roads, w, ng)
            at = 0
        win_v, win_m = w.win_v[a], w.win_m[a]
        for g in range(ng):  # cells j and j1 = j + 1 (wrapped) of each lane's table
            p0, p1 = win_v[at, g], win_v[at + 1, g]
            m0, m1 = win_m[at, g], win_m[at + 1, g]
            w.r1[a, g] = c0 * p0 + c1 * m0 + c2 * p1 + c3 * m1
            w.v1[a, g] = (e0 * p0 + e1 * m0 + e2 * p1 + e3 * m1) / dx * v
        return
    for g in range(ng):
        row = roads.rows[w.lane_b[g]]
        p = w.cell0[a, g] + step * rate - w.wrap[a, g]
        while p >= row[5]:
            w.wrap[a, g] += row[5]
            p -= row[5]
        r, dr = rough._road_in_cell(row, roads.values, roads.slopes, p)
        w.r1[a, g] = r
        w.v1[a, g] = dr * v


@njit(cache=True, inline="always")
def _road_inputs(b0, t, step, rate, shared, kx, deck, car, roads, w, ng):
    """rough._road_inputs for every lane: the road under each axle at t, ``step`` fine
    steps of ``rate`` cells on, which axles are on the span, their mode shapes and slopes."""
    v = car.speed[b0]
    beta = deck.beta[b0]
    span = math.pi / beta
    for a in range(w.on.shape[0]):
        _road_at(a, step, rate, v, shared, roads, w, ng)
        xa = v * t - car.offset[b0, a]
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
def _road_part(b0, u, step, convective, car, ride, modes, w, ng):
    """rough._road_part for every lane: the ride (w.xr) and the deck it drives (w.qr), the
    ride of that deck's motion under the axles (w.xc) and the deck it drives (w.qc)."""
    nk = modes.n_keep[u]
    n = w.force_r.shape[0]
    v = car.speed[b0]
    tr, hd = ride.transition[b0], ride.hold[b0]
    kc, cc, contact = car.kc[b0], car.cc[b0], car.contact[b0]
    if step > 0:
        _ride_step_l(tr, hd, w.xr, w.tmp, w.r0, w.v0, w.r1, w.v1, ng)
    _deck_forces_l(kc, cc, contact, w.xr, w.r1, w.v1, w.force_r, w, ng)
    _deck_step_l(w.qr_re, w.qr_im, w, w.cr_re, w.cr_im, w.force_r, nk, step, ng)
    gs = modes.state[u]
    for j in range(n):
        _re_dot2_l(gs, j, gs, n + j, w.qr_re, w.qr_im, nk, w.eta_r[j], w.eta_rd[j], ng)
    for a in range(w.on.shape[0]):
        for g in range(ng):
            w.e1[a, g] = 0.0
            w.ev1[a, g] = 0.0
        if w.on[a]:
            for j in range(n):
                sh = w.shape[a, j]
                vs = v * w.slope[a, j]
                for g in range(ng):
                    w.e1[a, g] += sh * w.eta_r[j, g]
                    w.ev1[a, g] += sh * w.eta_rd[j, g]
                    if convective:
                        w.ev1[a, g] += vs * w.eta_r[j, g]
    if step > 0:
        _ride_step_l(tr, hd, w.xc, w.tmp, w.e0, w.ev0, w.e1, w.ev1, ng)
    _deck_forces_l(kc, cc, contact, w.xc, w.e1, w.ev1, w.force_c, w, ng)
    _deck_step_l(w.qc_re, w.qc_im, w, w.cc_re, w.cc_im, w.force_c, nk, step, ng)
    for a in range(w.on.shape[0]):
        for g in range(ng):
            w.r0[a, g] = w.r1[a, g]
            w.v0[a, g] = w.v1[a, g]
            w.e0[a, g] = w.e1[a, g]
            w.ev0[a, g] = w.ev1[a, g]


@njit(cache=True, inline="always")
def _join_exit(b0, lay, coarse, modes, w, ng):
    """At the last exit each lane's smooth exit state joins its road part (rough._crossing)."""
    for k in range(modes.n_keep[modes.index[b0]]):
        for g in range(ng):
            qe = modes.q_exit[w.lane_b[g], k]
            w.qc_re[k, g] += qe.real
            w.qc_im[k, g] += qe.imag
    for i in range(2 * lay.d):
        for g in range(ng):
            w.xr[i, g] += coarse.state[coarse.row[w.lane_b[g]], coarse.n_on[b0], lay.q + i]
    for k in range(lay.size):
        w.sm[k] = 0.0
        w.smd[k] = 0.0


@njit(cache=True, inline="always")
def _deck_outputs(b0, u, t, lay, deck, modes, w, ng, forced=True):
    """rough._deck_outputs for every lane: deck point and TMD stroke peaks at t (the forces'
    direct term when ``forced``). Each output's smooth part is one sum the lanes share,
    added in the last pass of the lanes' sums."""
    nk = modes.n_keep[u]
    n = lay.n
    phi, phi_t = deck.phi_pts[b0], deck.phi_t[b0]
    gd, gr, ga, gf = modes.disp[u], modes.rate[u], modes.acc[u], modes.force_acc[u]
    disp, rate, acc = w.acc0, w.acc1, w.acc2
    for pt in range(lay.p):
        smooth_disp, smooth_rate, smooth_acc = rough._smooth_at_point(phi, pt, w.sm, w.smd, n)
        _re_dot3_l(gd, gr, ga, pt, w.q_re, w.q_im, nk, disp, rate, acc, ng,
                   (smooth_disp, smooth_rate))
        if forced:
            for j in range(n):
                cf = gf[pt, j]
                if j < n - 1:
                    for g in range(ng):
                        acc[g] += cf * (w.force_r[j, g] + w.force_c[j, g])
                else:
                    for g in range(ng):
                        acc[g] = (acc[g] + cf * (w.force_r[j, g] + w.force_c[j, g])) + smooth_acc
        else:
            for g in range(ng):
                acc[g] += smooth_acc
        _track_smooth_lanes(lay.c_disp + pt, ng, disp, rate, t, w.peak, w.prev_s, w.prev_t,
                            w.count, w.hit)
        _track_lanes(lay.c_acc + pt, ng, acc, t, w.peak, w.prev_s, w.prev_t, w.prev_d, w.count,
                     w.hit)
    for i in range(lay.m):
        smooth_stroke, smooth_rate = rough._smooth_stroke(phi_t, i, w.sm, lay, n)
        _re_dot2_l(modes.stroke[u], i, modes.stroke_rate[u], i, w.q_re, w.q_im, nk, disp, rate,
                   ng, (smooth_stroke, smooth_rate), True)
        _track_smooth_lanes(lay.c_tmd + i, ng, disp, rate, t, w.peak, w.prev_s, w.prev_t,
                            w.count, w.hit)


@njit(cache=True, inline="always")
def _track_bodies(lay, car, x, acc, at, t, even, w, ng):
    """rough._track_bodies for every lane: each body's bounce and pitch displacement (x,
    its rate x[d + dof]) and acceleration (acc[at + dof]), the acceleration by
    :func:`_track_even_lanes` when ``even`` (an even grid) or :func:`_track_lanes`."""
    d = lay.d
    for kb in range(lay.nbody):
        for side in range(2):
            dof = car.body_dofs[kb, side]
            if dof >= 0:
                ch = lay.c_body + 4 * kb + 2 * side
                _track_smooth_lanes(ch, ng, x[dof], x[d + dof], t, w.peak, w.prev_s, w.prev_t,
                                    w.count, w.hit)
                if even:
                    _track_even_lanes(ch + 1, ng, acc[at + dof], w.peak, w.prev_s)
                else:
                    _track_lanes(ch + 1, ng, acc[at + dof], t, w.peak, w.prev_s, w.prev_t,
                                 w.prev_d, w.count, w.hit)


@njit(cache=True, inline="always")
def _stroke_contact(a, nk, n, gain, y, w, ng):
    """y[g] -= road + deck under axle a for every lane (rough._vehicle_outputs' stroke that
    ends on the contact): the deck by rough._deck_under, its gains summed over the modes
    once for all lanes (into w.ef_re, w.ef_im: scratch until the free deck)."""
    if not w.on[a]:
        for g in range(ng):
            y[g] -= w.r1[a, g]
        return
    for k in range(nk):
        w.ef_re[k], w.ef_im[k] = rough._shape_gain(gain, w.shape, a, k, n)
    smooth = rough._shape_sum(w.shape, a, w.sm, n)
    deck = w.acc1
    if nk == 0:
        for g in range(ng):
            y[g] -= w.r1[a, g] + (0.0 + smooth)
        return
    for k in range(nk):
        c, e = w.ef_re[k], w.ef_im[k]
        if k == 0 and nk == 1:
            for g in range(ng):
                y[g] -= w.r1[a, g] + ((0.0 + (c * w.q_re[0, g] - e * w.q_im[0, g])) + smooth)
        elif k == 0:
            for g in range(ng):
                deck[g] = 0.0 + (c * w.q_re[0, g] - e * w.q_im[0, g])
        elif k == nk - 1:
            for g in range(ng):
                y[g] -= w.r1[a, g] + ((deck[g] + (c * w.q_re[k, g] - e * w.q_im[k, g]))
                                      + smooth)
        else:
            for g in range(ng):
                deck[g] += c * w.q_re[k, g] - e * w.q_im[k, g]


@njit(cache=True, inline="always")
def _vehicle_outputs(b0, u, t, lay, car, ride, modes, w, ng):
    """rough._vehicle_outputs for every lane: body peaks and suspension stroke peaks at t."""
    d = lay.d
    n = lay.n
    am, bd, br = ride.a[b0], ride.b_disp[b0], ride.b_rate[b0]
    for i in range(d):  # every displacement (the strokes'), the bodies' rates below
        a0 = w.sm[lay.q + i]
        for g in range(ng):
            w.vehicle[i, g] = w.xr[i, g] + w.xc[i, g] + a0
    for kb in range(lay.nbody):
        for side in range(2):
            i = car.body_dofs[kb, side]
            if i < 0:
                continue
            # only the bodies' accelerations are tracked (rough computes the wheels' too)
            _rate_sum_l(am, bd, br, w.xr, w.xc, w.r1, w.e1, w.v1, w.ev1, w.xdot, ng, d + i)
            a1, a2 = w.sm[lay.qd + i], w.smd[lay.qd + i]
            for g in range(ng):
                w.vehicle[d + i, g] = w.xr[d + i, g] + w.xc[d + i, g] + a1
                w.vehicle_acc[i, g] = w.xdot[d + i, g] + a2
    _track_bodies(lay, car, w.vehicle, w.vehicle_acc, 0, t, False, w, ng)
    nk = modes.n_keep[u]
    y, lo = w.acc0, w.acc1  # the suspensions' upper and lower ends, lane by lane
    for s in range(lay.s):
        contact = car.lower_is_contact[s]  # then the lower end is the road and deck
        cu = car.upper[b0, s, 0]
        for g in range(ng):
            y[g] = 0.0 + cu * w.vehicle[0, g]
        for i in range(1, d):
            cu = car.upper[b0, s, i]
            for g in range(ng):
                y[g] += cu * w.vehicle[i, g]
        if contact:
            _stroke_contact(car.susp_axle[s], nk, n, modes.state[u], y, w, ng)
        else:
            cl = car.lower[b0, s, 0]
            for g in range(ng):
                lo[g] = 0.0 + cl * w.vehicle[0, g]
            for i in range(1, d):
                cl = car.lower[b0, s, i]
                for g in range(ng):
                    lo[g] += cl * w.vehicle[i, g]
            for g in range(ng):
                y[g] -= lo[g]
        _track_lanes(lay.c_stroke + s, ng, y, t, w.peak, w.prev_s, w.prev_t, w.prev_d, w.count,
                     w.hit)


@njit(cache=True, _nrt=False, error_model="numpy")
def _crossing(b0, ng, lay, deck, car, convective, coarse, fine, ride, roads, modes, w):
    """rough._crossing for the ng lanes of w (scenarios w.lane_b, sharing b0's speed)."""
    u = modes.index[b0]
    nk = modes.n_keep[u]
    hb = fine.h[b0]
    kx = fine.to_exit[b0]
    shared = _anchor(b0, 0.0, car, roads, w, ng)
    rate = car.speed[b0] * hb / roads.rows[w.lane_b[0], 2]
    i_coarse = 0
    for step in range(kx + 1):
        t = step * hb
        _road_inputs(b0, t, step, rate, shared, kx, deck, car, roads, w, ng)
        _road_part(b0, u, step, convective, car, ride, modes, w, ng)
        if step < kx:
            i_coarse = rough._smooth_at(b0, t, i_coarse, coarse, w)
        else:  # the exit: the smooth run's state joins the road part
            _join_exit(b0, lay, coarse, modes, w, ng)
        for k in range(nk):
            for g in range(ng):
                w.q_re[k, g] = w.qr_re[k, g] + w.qc_re[k, g]
                w.q_im[k, g] = w.qr_im[k, g] + w.qc_im[k, g]
        _deck_outputs(b0, u, t, lay, deck, modes, w, ng)
        _vehicle_outputs(b0, u, t, lay, car, ride, modes, w, ng)
        for kb in range(lay.nbody):
            dof = car.body_dofs[kb, 0]
            for g in range(ng):
                sq = w.vehicle_acc[dof, g] ** 2
                if step > 0:
                    w.rms[0, kb, g] += 0.5 * (w.rms[1, kb, g] + sq) * hb
                w.rms[1, kb, g] = sq


@njit(cache=True, inline="always")
def _start(lo, ng, lay, fine, ride, modes, lw):
    """Group lanes lw.order[lo:lo + ng] at their entry, as rough.superpose starts a
    scenario: the hold weights (shared), the rides' stationary starts, the trackers."""
    for g in range(ng):
        lw.lane_b[g] = lw.order[lo + g]
    b0 = lw.lane_b[0]
    u = modes.index[b0]
    for k in range(modes.n_keep[u]):
        el, w0, w1 = linear_hold(modes.lam[u, k], fine.h[b0])
        lw.el_re[k] = el.real
        lw.el_im[k] = el.imag
        for j in range(lay.n):
            h0 = w0 * modes.gmat[u, k, j]
            h1 = w1 * modes.gmat[u, k, j]
            lw.h0_re[k, j] = h0.real
            lw.h0_im[k, j] = h0.imag
            lw.h1_re[k, j] = h1.real
            lw.h1_im[k, j] = h1.imag
        for g in range(ng):
            lw.qr_re[k, g] = 0.0
            lw.qr_im[k, g] = 0.0
            lw.qc_re[k, g] = 0.0
            lw.qc_im[k, g] = 0.0
    for g in range(ng):
        for i in range(2 * lay.d):
            lw.xr[i, g] = ride.start[lw.lane_b[g], i]
            lw.xc[i, g] = 0.0
        for a in range(lay.a):
            lw.e0[a, g] = 0.0
            lw.ev0[a, g] = 0.0
        for c in range(lay.n_channels):
            lw.peak[c, g] = 0.0
            lw.prev_s[c, 0, g] = np.nan  # _track_even's "no samples yet", as superpose
            lw.prev_s[c, 1, g] = np.nan
            lw.count[c, g] = 0
        for kb in range(lay.nbody):
            lw.rms[0, kb, g] = 0.0
            lw.rms[1, kb, g] = 0.0
    for k in range(lay.size):
        lw.sm[k] = 0.0


@njit(cache=True, _nrt=False, error_model="numpy")
def _free_deck(b0, ng, lay, deck, fine, modes, w):
    """rough._free_deck for the ng lanes of w: after the last exit the deck alone, sampled
    at the same times with the same arithmetic (numba's complex product written out). The
    lanes share each sample's factors e^{lambda elapsed} and the deck's gains; the smooth
    part (w.sm, w.smd) is zero from the exit on (:func:`_join_exit`). Before, each lane ran
    rough._free_deck alone, five complex exponentials a sample (about an eighth of the
    lanes' cost, docs/roughness.md)."""
    u = modes.index[b0]
    nk = modes.n_keep[u]
    hb = fine.h_free[b0]
    kx = fine.to_exit[b0]
    n_total = fine.n_total[b0]
    t_exit = kx * fine.h[b0]
    stride = max(1, int(fine.dt_free[b0] / hb))
    since = 0
    for step in range(kx + 1, n_total + 1):
        since += 1
        if since == stride or step == n_total:
            elapsed = since * hb
            for k in range(nk):
                e = np.exp(modes.lam[u, k] * elapsed)
                w.ef_re[k] = e.real
                w.ef_im[k] = e.imag
            for k in range(nk):
                er, ei = w.ef_re[k], w.ef_im[k]
                for g in range(ng):
                    qr = w.q_re[k, g]
                    qi = w.q_im[k, g]
                    w.q_re[k, g] = qr * er - qi * ei
                    w.q_im[k, g] = qr * ei + qi * er
            _deck_outputs(b0, u, t_exit + (step - kx) * hb, lay, deck, modes, w, ng, False)
            since = 0


@njit(cache=True, inline="always")
def _finish(g, lay, fine, modes, out, w, lw):
    """Lane g after its free deck (:func:`_free_deck`), as rough.superpose ends a scenario:
    its peaks, rms and final state (the vehicle's the joined exit state, as
    rough._free_deck leaves it)."""
    b = lw.lane_b[g]
    u = modes.index[b]
    nk = modes.n_keep[u]
    for c in range(lay.n_channels):
        out.peaks[b, c] = lw.peak[c, g]
    for kb in range(lay.nbody):
        out.rms[b, kb] = math.sqrt(lw.rms[0, kb, g] / (fine.to_exit[b] * fine.h[b]))
    for k in range(nk):
        w.q[k] = complex(lw.q_re[k, g], lw.q_im[k, g])
    for i in range(2 * lay.n + 2 * lay.m):
        at = i if i < 2 * lay.n else i + 2 * lay.d
        out.final[b, at] = rough._re_dot(modes.state[u], i, w.q, nk)
    for i in range(2 * lay.d):
        out.final[b, lay.q + i] = lw.xr[i, g] + lw.xc[i, g]
    for i in range(lay.s):
        out.final[b, lay.ua + i] = 0.0


@njit(cache=True, _nrt=False, error_model="numpy")
def _free_ride(b0, ng, lay, car, fine, ride, roads, w):
    """rough._free_phase's vehicle for the ng lanes of w: after the last exit it rides the
    road on the fine grid (both rides now one), its body peaks tracked (the run's window;
    the lanes' decks run alone in :func:`_free_deck`)."""
    d = lay.d
    hb = fine.h_free[b0]
    kx = fine.to_exit[b0]
    t_exit = kx * fine.h[b0]
    v = car.speed[b0]
    tr, hd = ride.transition_free[b0], ride.hold_free[b0]
    am, bd, br = ride.a[b0], ride.b_disp[b0], ride.b_rate[b0]
    for i in range(2 * d):
        for g in range(ng):
            w.xr[i, g] += w.xc[i, g]
    shared = _anchor(b0, v * t_exit, car, roads, w, ng)
    rate = v * hb / roads.rows[w.lane_b[0], 2]
    for step in range(kx + 1, fine.n_total[b0] + 1):
        t = t_exit + (step - kx) * hb
        for a in range(w.on.shape[0]):
            _road_at(a, step - kx, rate, v, shared, roads, w, ng)
        _ride_step_l(tr, hd, w.xr, w.tmp, w.r0, w.v0, w.r1, w.v1, ng)
        for a in range(w.on.shape[0]):
            for g in range(ng):
                w.r0[a, g] = w.r1[a, g]
                w.v0[a, g] = w.v1[a, g]
        for kb in range(lay.nbody):  # the bodies' accelerations, the tracked ones
            for side in range(2):
                dof = car.body_dofs[kb, side]
                if dof >= 0:
                    _rate_l(am, bd, br, w.xr, w.r1, w.v1, w.xdot, ng, d + dof)
        # the exit's three samples are unevenly spaced
        _track_bodies(lay, car, w.xr, w.xdot, d, t, step > kx + 1, w, ng)


@njit(cache=True, inline="always")
def _ride_after(g, lay, car, out, lw):
    """Lane g's body peaks and vehicle state after :func:`_free_ride` into its outputs."""
    b = lw.lane_b[g]
    for kb in range(lay.nbody):
        for side in range(2):
            if car.body_dofs[kb, side] >= 0:
                ch = lay.c_body + 4 * kb + 2 * side
                out.peaks[b, ch] = lw.peak[ch, g]
                out.peaks[b, ch + 1] = lw.peak[ch + 1, g]
    for i in range(2 * lay.d):
        out.final[b, lay.q + i] = lw.xr[i, g]


@njit(cache=True, _nrt=False, error_model="numpy")
def superpose(lay, deck, car, convective, coarse, fine, ride, roads, modes, out, w, lw):
    """rough.superpose with the scenarios of each lane group (lw.order, lw.starts:
    :func:`plan`) as lanes (numba).

    Parameters
    ----------
    lay, deck, car, convective, coarse, fine, ride, roads, modes, out : rough.superpose's
    w : the batch's rough.Scratch (each lane's deck alone after the exit)
    lw : :class:`Lanes` of the batch's groups
    """
    for grp in range(lw.starts.shape[0] - 1):
        lo = lw.starts[grp]
        ng = lw.starts[grp + 1] - lo
        _start(lo, ng, lay, fine, ride, modes, lw)
        b0 = lw.lane_b[0]
        _crossing(b0, ng, lay, deck, car, convective, coarse, fine, ride, roads, modes, lw)
        for g in range(ng):  # the peaks at the exit
            for c in range(lay.n_channels):
                out.peaks_crossing[lw.lane_b[g], c] = lw.peak[c, g]
        _free_deck(b0, ng, lay, deck, fine, modes, lw)  # the deck alone after it
        for g in range(ng):
            _finish(g, lay, fine, modes, out, w, lw)
        if fine.ride_after[b0]:  # the run's window: the vehicle rides on, its peaks too
            _free_ride(b0, ng, lay, car, fine, ride, roads, lw)
            for g in range(ng):
                _ride_after(g, lay, car, out, lw)


def plan(args, most: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The batch's scenarios in groups that can share lanes: the same speed, fine grid,
    smooth run, structure, vehicle, and road table spacing and length (the seeds of one
    speed), each split into near-equal parts of at most ``most``.

    Parameters
    ----------
    args : rough.superpose's arguments (rough.superpose_inputs)
    most : the most lanes in a group (None: :data:`MAX_LANES`)

    Returns
    -------
    (the scenarios group after group, (groups + 1,) the groups' starts in it)
    """
    most = MAX_LANES if most is None else most
    deck, car, coarse, fine, ride, roads, modes = args[1], args[2], *args[4:9]
    nb = fine.h.shape[0]
    if nb == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(1, dtype=np.int64)
    # everything the lanes read from their group's first scenario, a row per scenario
    # (the integers exact as floats); the rows' bytes compared, groups by first member
    fields = [car.speed, fine.h, fine.to_exit, fine.n_total, fine.h_free, fine.dt_free,
              coarse.row, coarse.n_on, modes.index, roads.rows[:, 2], roads.rows[:, 5],
              deck.beta, deck.phi_pts, deck.phi_t,
              *(getattr(ride, name) for name in ("transition", "hold", "a", "b_disp", "b_rate",
                                                 "transition_free", "hold_free")),
              *(getattr(car, name) for name in ("offset", "kc", "cc", "contact", "upper",
                                                "lower"))]
    key = np.ascontiguousarray(np.concatenate(
        [np.asarray(f, dtype=float).reshape(nb, -1) for f in fields], axis=1))
    rows = key.view(np.dtype((np.void, key.dtype.itemsize * key.shape[1]))).ravel()
    _, first, which = np.unique(rows, return_index=True, return_inverse=True)
    rank = np.empty_like(first)
    rank[np.argsort(first)] = np.arange(first.size)  # groups in order of their first member
    group = rank[which.ravel()]
    by_group = np.argsort(group, kind="stable")  # members in batch order
    order, starts = [], [0]
    for members in np.split(by_group, np.cumsum(np.bincount(group))[:-1]):
        members = members.tolist()
        parts = -(-len(members) // most)
        size = -(-len(members) // parts)
        for lo in range(0, len(members), size):
            part = members[lo:lo + size]
            order.extend(part)
            starts.append(starts[-1] + len(part))
    return np.array(order, dtype=np.int64), np.array(starts, dtype=np.int64)


def run(args, fewest: int | None = None) -> bool:
    """Run :func:`superpose` on rough.superpose's arguments when every lane group has at
    least ``fewest`` scenarios (and the batch has one vehicle window); returns whether it
    ran (else the caller runs rough.superpose).

    Parameters
    ----------
    args : rough.superpose's arguments (rough.superpose_inputs)
    fewest : the fewest scenarios a group may hold (None: :data:`MIN_LANES`)
    """
    fewest = MIN_LANES if fewest is None else fewest
    fine = args[5]
    if fine.h.shape[0] == 0 or fine.ride_after.any() != fine.ride_after.all():
        return False
    groups, starts = plan(args)
    if np.diff(starts).min() < fewest:
        return False
    lay, modes = args[0], args[8]
    superpose(*args, lanes(lay, modes.lam.shape[1], groups, starts))
    return True
