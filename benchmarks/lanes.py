"""The seeds of one speed as SIMD lanes: a prototype of rough.superpose for the crossing's
window (``output.vehicle_window=crossing``), measured by ``bench_lanes.py``.

A Monte Carlo batch's seeds of one speed share everything but the road: the fine grid, the
ride propagators, the hold weights, the mode shapes under the axles at each fine time and
the smooth run. Here they are stepped together, the lane (seed) index innermost, so that
the shared coefficients are scalars and each lane's arithmetic is rough.superpose's, in
the same order: the outputs are meant to be bit-identical to it (bench_lanes.py checks
``array_equal``). Complex coordinates are held as real and imaginary arrays with numba's
own complex product, (ac - bd) + i(ad + bc), so that LLVM can vectorise across lanes.

Not part of vbi: a measurement of whether this route can meet issue 10's 1.5x.
"""

from __future__ import annotations

import math
import os
from typing import NamedTuple

import numpy as np
from numba import njit

from vbi.engine import rough
from vbi.engine.kernel import _copy_row, _hermite_at
from vbi.engine.moving_force import linear_hold
from vbi.road import hermite_unit

#: VBI_LANES_PLAIN=1: every tracker a plain max of |s| (wrong peaks; a bound on what the
#: trackers cost), compiled without the cache (numba's cache ignores globals)
PLAIN = os.environ.get("VBI_LANES_PLAIN") == "1"
CACHE = not PLAIN


class Lanes(NamedTuple):
    """Scratch for G lanes (the lane index last)."""

    xr: np.ndarray
    xc: np.ndarray
    tmp: np.ndarray
    xdot: np.ndarray
    xcdot: np.ndarray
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
    eta: np.ndarray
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
    rms: np.ndarray
    lane_b: np.ndarray
    first: np.ndarray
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


def lanes(lay, kmax: int, g: int) -> Lanes:
    """The scratch of ``g`` lanes for a batch's layout."""
    n, d2, na, nch = lay.n, 2 * lay.d, lay.a, lay.n_channels

    def z(*shape, dtype=float):
        return np.zeros((*shape, g), dtype=dtype)

    return Lanes(z(d2), z(d2), z(d2), z(d2), z(d2), z(d2), z(lay.d),
                 *(z(na) for _ in range(10)), *(z(n) for _ in range(5)),
                 *(z(kmax) for _ in range(10)), z(), z(), z(), z(),
                 z(nch), z(nch, 2), z(nch, 2), z(nch, dtype=np.int64), z(2, lay.nbody),
                 np.zeros(g, dtype=np.int64), np.zeros(g, dtype=np.int64),
                 np.zeros(kmax), np.zeros(kmax), *(np.zeros((kmax, n)) for _ in range(4)),
                 np.zeros((na, n)), np.zeros((na, n)), np.zeros(na, dtype=np.bool_),
                 np.zeros(lay.size), np.zeros(lay.size))


@njit(cache=CACHE, inline="always")
def _track_l(c, g, s, t, peak, prev_s, prev_t, count):
    """kernel._track for lane g."""
    if PLAIN:
        peak[c, g] = max(peak[c, g], abs(s))
        return
    if count[c, g] >= 2:
        y0 = prev_s[c, 0, g]
        y1 = prev_s[c, 1, g]
        if abs(y1) >= abs(y0) and abs(y1) >= abs(s):
            h1 = prev_t[c, 1, g] - prev_t[c, 0, g]
            h2 = t - prev_t[c, 1, g]
            d1 = (y1 - y0) / h1
            d2 = (s - y1) / h2
            curv = (d2 - d1) / (h1 + h2)
            if curv != 0.0:
                b = d1 + curv * h1
                sv = -b / (2.0 * curv)
                if -h1 <= sv <= h2:
                    val = abs(y1 + b * sv + curv * sv * sv)
                    if val > peak[c, g]:
                        peak[c, g] = val
    a = abs(s)
    if a > peak[c, g]:
        peak[c, g] = a
    prev_s[c, 0, g] = prev_s[c, 1, g]
    prev_t[c, 0, g] = prev_t[c, 1, g]
    prev_s[c, 1, g] = s
    prev_t[c, 1, g] = t
    count[c, g] += 1


@njit(cache=CACHE, inline="always")
def _track_smooth_l(c, g, s, ds, t, peak, prev_s, prev_t, count):
    """kernel._track_smooth for lane g."""
    if PLAIN:
        peak[c, g] = max(peak[c, g], abs(s))
        return
    a = abs(s)
    if a > peak[c, g]:
        peak[c, g] = a
    if count[c, g] >= 1:
        p0 = prev_s[c, 1, g]
        m0 = prev_t[c, 0, g]
        h = t - prev_t[c, 1, g]
        if m0 * ds <= 0.0 and h > 0.0:
            qa = 6.0 * p0 + 3.0 * h * m0 - 6.0 * s + 3.0 * h * ds
            qb = -6.0 * p0 - 4.0 * h * m0 + 6.0 * s - 2.0 * h * ds
            qc = h * m0
            if qa == 0.0:
                if qb != 0.0:
                    u = -qc / qb
                    if 0.0 < u < 1.0:
                        val = abs(_hermite_at(p0, m0, s, ds, h, u))
                        if val > peak[c, g]:
                            peak[c, g] = val
            else:
                disc = qb * qb - 4.0 * qa * qc
                if disc >= 0.0:
                    sq = np.sqrt(disc)
                    for u in ((-qb + sq) / (2.0 * qa), (-qb - sq) / (2.0 * qa)):
                        if 0.0 < u < 1.0:
                            val = abs(_hermite_at(p0, m0, s, ds, h, u))
                            if val > peak[c, g]:
                                peak[c, g] = val
    prev_s[c, 1, g] = s
    prev_t[c, 1, g] = t
    prev_t[c, 0, g] = ds
    count[c, g] += 1


@njit(cache=CACHE, inline="always")
def _ride_step_l(tr, hd, x, tmp, u0, du0, u1, du1, ng):
    """rough._ride_step on every lane."""
    d2 = x.shape[0]
    for i in range(d2):
        for g in range(ng):
            tmp[i, g] = 0.0
        for j in range(d2):
            c = tr[i, j]
            for g in range(ng):
                tmp[i, g] += c * x[j, g]
        for a in range(u0.shape[0]):
            c0, c1, c2, c3 = hd[0, i, a], hd[1, i, a], hd[2, i, a], hd[3, i, a]
            for g in range(ng):
                tmp[i, g] += c0 * u0[a, g] + c1 * du0[a, g] + c2 * u1[a, g] + c3 * du1[a, g]
    for i in range(d2):
        for g in range(ng):
            x[i, g] = tmp[i, g]


@njit(cache=CACHE, inline="always")
def _deck_forces_l(kc, cc, contact, x, u, du, on, shape, force, fa, ng):
    """rough._deck_forces on every lane (``fa`` (G,) scratch)."""
    d = contact.shape[1]
    n = force.shape[0]
    for j in range(n):
        for g in range(ng):
            force[j, g] = 0.0
    for a in range(on.shape[0]):
        if on[a] and kc[a] != 0.0:
            k_a, c_a = kc[a], cc[a]
            for g in range(ng):
                p = 0.0
                pd = 0.0
                for i in range(d):
                    p += contact[a, i] * x[i, g]
                    pd += contact[a, i] * x[d + i, g]
                fa[g] = k_a * (p - u[a, g]) + c_a * (pd - du[a, g])
            for j in range(n):
                sh = shape[a, j]
                for g in range(ng):
                    force[j, g] += sh * fa[g]


@njit(cache=CACHE, inline="always")
def _deck_step_l(q_re, q_im, w, cr_re, cr_im, force, nk, step, ng):
    """rough._deck_step on every lane: numba's complex product written out."""
    n = force.shape[0]
    p_re, p_im, c_re, c_im = w.acc0, w.acc1, w.acc2, w.acc3
    for k in range(nk):
        for g in range(ng):
            p_re[g] = 0.0
            p_im[g] = 0.0
            c_re[g] = 0.0
            c_im[g] = 0.0
        for j in range(n):
            a1, b1, a0, b0 = w.h1_re[k, j], w.h1_im[k, j], w.h0_re[k, j], w.h0_im[k, j]
            for g in range(ng):
                f = force[j, g]
                p_re[g] += a1 * f
                p_im[g] += b1 * f
                c_re[g] += a0 * f
                c_im[g] += b0 * f
        if step > 0:
            er, ei = w.el_re[k], w.el_im[k]
            for g in range(ng):
                qr = q_re[k, g]
                qi = q_im[k, g]
                q_re[k, g] = er * qr - ei * qi + cr_re[k, g] + p_re[g]
                q_im[k, g] = er * qi + ei * qr + cr_im[k, g] + p_im[g]
        for g in range(ng):
            cr_re[k, g] = c_re[g]
            cr_im[k, g] = c_im[g]


@njit(cache=CACHE, inline="always")
def _re_dot_l(gain, r, q_re, q_im, nk, out, ng):
    """out[g] = moving_force._re(gain, r, q of lane g, nk)."""
    for g in range(ng):
        out[g] = 0.0
    for k in range(nk):
        a, b = gain[r, k].real, gain[r, k].imag
        for g in range(ng):
            out[g] += a * q_re[k, g] - b * q_im[k, g]


@njit(cache=CACHE, inline="always")
def _rate_l(am, bd, br, x, u, du, out, ng):
    """rough._rate on every lane."""
    d2 = x.shape[0]
    for i in range(d2):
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


@njit(cache=CACHE, _nrt=False)
def _lane_crossing(b0, ng, lay, deck, car, convective, coarse, fine, ride, roads, modes, w):
    """rough._crossing for the ng lanes of w (scenarios w.lane_b, sharing b0's speed)."""
    u = modes.index[b0]
    nk = modes.n_keep[u]
    n = lay.n
    d = lay.d
    hb = fine.h[b0]
    kx = fine.to_exit[b0]
    last = coarse.n_on[b0]
    v = car.speed[b0]
    beta = deck.beta[b0]
    span = math.pi / beta
    off = car.offset[b0]
    tr, hd = ride.transition[b0], ride.hold[b0]
    am, bd, br = ride.a[b0], ride.b_disp[b0], ride.b_rate[b0]
    kc, cc, contact = car.kc[b0], car.cc[b0], car.contact[b0]
    gs = modes.state[u]
    phi, phi_t = deck.phi_pts[b0], deck.phi_t[b0]
    gd, gr, ga, gf = modes.disp[u], modes.rate[u], modes.acc[u], modes.force_acc[u]
    na = w.on.shape[0]
    row0 = roads.rows[w.lane_b[0]]
    dx, n_cells = row0[2], row0[5]
    for a in range(na):  # rough._anchor_cells
        for g in range(ng):
            w.cell0[a, g] = rough._cell_at(roads.rows[w.lane_b[g]], 0.0 - off[a])
            w.wrap[a, g] = 0.0
    shared_cells = True
    for g in range(ng):
        rg = roads.rows[w.lane_b[g]]
        w.first[g] = int(rg[4])
        shared_cells &= rg[2] == dx and rg[5] == n_cells
        for a in range(na):
            shared_cells &= w.cell0[a, g] == w.cell0[a, 0]
    rate = v * hb / dx
    i_coarse = 0
    disp, rt, acc = w.acc0, w.acc1, w.acc2
    for step in range(kx + 1):
        t = step * hb
        # rough._road_inputs
        for a in range(na):
            if shared_cells:  # every lane at the same cell: one Hermite basis for all
                p = w.cell0[a, 0] + step * rate - w.wrap[a, 0]
                while p >= n_cells:
                    w.wrap[a, 0] += n_cells
                    p -= n_cells
                j = int(p)
                j1 = j + 1 if j + 1 < int(n_cells) else 0
                tt = p - j  # vbi.road.hermite_unit's weights, then its sums per lane
                t2 = tt * tt
                t3 = t2 * tt
                c0, c1, c2, c3 = 2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + tt, -2 * t3 + 3 * t2, t3 - t2
                e0, e1, e2, e3 = 6 * t2 - 6 * tt, 3 * t2 - 4 * tt + 1, -6 * t2 + 6 * tt, \
                    3 * t2 - 2 * tt
                for g in range(ng):
                    f = w.first[g]
                    p0, p1 = roads.values[f + j], roads.values[f + j1]
                    m0, m1 = roads.slopes[f + j] * dx, roads.slopes[f + j1] * dx
                    w.r1[a, g] = c0 * p0 + c1 * m0 + c2 * p1 + c3 * m1
                    w.v1[a, g] = (e0 * p0 + e1 * m0 + e2 * p1 + e3 * m1) / dx * v
            else:
                for g in range(ng):
                    p = w.cell0[a, g] + step * rate - w.wrap[a, g]
                    while p >= n_cells:
                        w.wrap[a, g] += n_cells
                        p -= n_cells
                    row = roads.rows[w.lane_b[g]]
                    j = int(p)
                    j1 = j + 1 if j + 1 < int(row[5]) else 0
                    first = int(row[4])
                    p0, p1 = roads.values[first + j], roads.values[first + j1]
                    m0, m1 = roads.slopes[first + j] * row[2], roads.slopes[first + j1] * row[2]
                    r, dr = hermite_unit(p0, m0, p1, m1, p - j)
                    w.r1[a, g] = r
                    w.v1[a, g] = dr / row[2] * v
            xa = v * t - off[a]
            w.on[a] = step <= kx and 0.0 <= xa <= span
            if w.on[a]:
                s1 = math.sin(beta * xa)
                c1 = math.cos(beta * xa)
                s_prev, c_prev, s_j, c_j = 0.0, 1.0, s1, c1
                for j in range(n):
                    w.shape[a, j] = s_j
                    w.slope[a, j] = (j + 1) * beta * c_j
                    s_prev, s_j = s_j, 2.0 * c1 * s_j - s_prev
                    c_prev, c_j = c_j, 2.0 * c1 * c_j - c_prev
        # rough._road_part
        if step > 0:
            _ride_step_l(tr, hd, w.xr, w.tmp, w.r0, w.v0, w.r1, w.v1, ng)
        _deck_forces_l(kc, cc, contact, w.xr, w.r1, w.v1, w.on, w.shape, w.force_r, w.acc3, ng)
        _deck_step_l(w.qr_re, w.qr_im, w, w.cr_re, w.cr_im, w.force_r, nk, step, ng)
        for j in range(n):
            _re_dot_l(gs, j, w.qr_re, w.qr_im, nk, w.eta_r[j], ng)
            _re_dot_l(gs, n + j, w.qr_re, w.qr_im, nk, w.eta_rd[j], ng)
        for a in range(na):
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
        _deck_forces_l(kc, cc, contact, w.xc, w.e1, w.ev1, w.on, w.shape, w.force_c, w.acc3, ng)
        _deck_step_l(w.qc_re, w.qc_im, w, w.cc_re, w.cc_im, w.force_c, nk, step, ng)
        for a in range(na):
            for g in range(ng):
                w.r0[a, g] = w.r1[a, g]
                w.v0[a, g] = w.v1[a, g]
                w.e0[a, g] = w.e1[a, g]
                w.ev0[a, g] = w.ev1[a, g]
        # the smooth part (shared), or the exit's join
        if step < kx:
            i_coarse = rough._smooth_at(b0, t, i_coarse, coarse, w)
        else:
            for k in range(nk):
                for g in range(ng):
                    qe = modes.q_exit[w.lane_b[g], k]
                    w.qc_re[k, g] += qe.real
                    w.qc_im[k, g] += qe.imag
            for i in range(2 * d):
                for g in range(ng):
                    w.xr[i, g] += coarse.state[coarse.row[w.lane_b[g]], last, lay.q + i]
            for k in range(lay.size):
                w.sm[k] = 0.0
                w.smd[k] = 0.0
        for k in range(nk):
            for g in range(ng):
                w.q_re[k, g] = w.qr_re[k, g] + w.qc_re[k, g]
                w.q_im[k, g] = w.qr_im[k, g] + w.qc_im[k, g]
        # rough._deck_outputs (forced)
        for pt in range(lay.p):
            _re_dot_l(gd, pt, w.q_re, w.q_im, nk, disp, ng)
            _re_dot_l(gr, pt, w.q_re, w.q_im, nk, rt, ng)
            _re_dot_l(ga, pt, w.q_re, w.q_im, nk, acc, ng)
            for j in range(n):
                cf, cp, s0, s1_, s2 = gf[pt, j], phi[pt, j], w.sm[j], w.sm[n + j], \
                    w.smd[n + j]
                for g in range(ng):
                    acc[g] += cf * (w.force_r[j, g] + w.force_c[j, g])
                    disp[g] += cp * s0
                    rt[g] += cp * s1_
                    acc[g] += cp * s2
            for g in range(ng):
                _track_smooth_l(lay.c_disp + pt, g, disp[g], rt[g], t, w.peak, w.prev_s,
                                w.prev_t, w.count)
                _track_l(lay.c_acc + pt, g, acc[g], t, w.peak, w.prev_s, w.prev_t, w.count)
        for i in range(lay.m):
            _re_dot_l(modes.stroke[u], i, w.q_re, w.q_im, nk, disp, ng)
            _re_dot_l(modes.stroke_rate[u], i, w.q_re, w.q_im, nk, rt, ng)
            sz, szd = w.sm[lay.z + i], w.sm[lay.zd + i]
            for g in range(ng):
                disp[g] += sz
                rt[g] += szd
            for j in range(n):
                cp, s0, s1_ = phi_t[i, j], w.sm[j], w.sm[n + j]
                for g in range(ng):
                    disp[g] -= cp * s0
                    rt[g] -= cp * s1_
            for g in range(ng):
                _track_smooth_l(lay.c_tmd + i, g, disp[g], rt[g], t, w.peak, w.prev_s,
                                w.prev_t, w.count)
        # rough._vehicle_outputs
        _rate_l(am, bd, br, w.xr, w.r1, w.v1, w.xdot, ng)
        _rate_l(am, bd, br, w.xc, w.e1, w.ev1, w.xcdot, ng)
        for i in range(d):
            a0, a1, a2 = w.sm[lay.q + i], w.sm[lay.qd + i], w.smd[lay.qd + i]
            for g in range(ng):
                w.vehicle[i, g] = w.xr[i, g] + w.xc[i, g] + a0
                w.vehicle[d + i, g] = w.xr[d + i, g] + w.xc[d + i, g] + a1
                w.vehicle_acc[i, g] = w.xdot[d + i, g] + w.xcdot[d + i, g] + a2
        for kb in range(lay.nbody):
            for side in range(2):
                dof = car.body_dofs[kb, side]
                if dof >= 0:
                    ch = lay.c_body + 4 * kb + 2 * side
                    for g in range(ng):
                        _track_smooth_l(ch, g, w.vehicle[dof, g], w.vehicle[d + dof, g], t,
                                        w.peak, w.prev_s, w.prev_t, w.count)
                        _track_l(ch + 1, g, w.vehicle_acc[dof, g], t, w.peak, w.prev_s,
                                 w.prev_t, w.count)
        for j in range(n):
            _re_dot_l(gs, j, w.q_re, w.q_im, nk, w.eta[j], ng)
            s0 = w.sm[j]
            for g in range(ng):
                w.eta[j, g] = s0 + w.eta[j, g]
        for s in range(lay.s):
            for g in range(ng):
                y = 0.0
                lo = 0.0
                for i in range(d):
                    y += car.upper[b0, s, i] * w.vehicle[i, g]
                    lo += car.lower[b0, s, i] * w.vehicle[i, g]
                if car.lower_is_contact[s]:
                    a = car.susp_axle[s]
                    lo = w.r1[a, g]
                    if w.on[a]:
                        for j in range(n):
                            lo += w.shape[a, j] * w.eta[j, g]
                _track_l(lay.c_stroke + s, g, y - lo, t, w.peak, w.prev_s, w.prev_t, w.count)
        for kb in range(lay.nbody):
            dof = car.body_dofs[kb, 0]
            for g in range(ng):
                sq = w.vehicle_acc[dof, g] ** 2
                if step > 0:
                    w.rms[0, kb, g] += 0.5 * (w.rms[1, kb, g] + sq) * hb
                w.rms[1, kb, g] = sq


@njit(cache=CACHE, _nrt=False)
def lane_superpose(groups, starts, lay, deck, car, convective, coarse, fine, ride, roads,
                   modes, out, w, lw, fused=False):
    """rough.superpose under the crossing's window (Fine.ride_after False), the scenarios
    of each group (``groups[starts[i]:starts[i + 1]]``, one speed, at most G of them) as
    lanes; ``w`` the scalar rough.Scratch for the deck alone after the exit; ``fused``:
    :func:`_fused_crossing` (plain trackers, the paper's layout) for the span."""
    for grp in range(starts.shape[0] - 1):
        lo, hi = starts[grp], starts[grp + 1]
        ng = hi - lo
        b0 = groups[lo]
        u = modes.index[b0]
        nk = modes.n_keep[u]
        for g in range(ng):
            lw.lane_b[g] = groups[lo + g]
        for k in range(nk):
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
        for i in range(2 * lay.d):
            for g in range(ng):
                lw.xr[i, g] = ride.start[lw.lane_b[g], i]
                lw.xc[i, g] = 0.0
        for a in range(lay.a):
            for g in range(ng):
                lw.e0[a, g] = 0.0
                lw.ev0[a, g] = 0.0
        for k in range(lay.size):
            lw.sm[k] = 0.0
        for c in range(lay.n_channels):
            for g in range(ng):
                lw.peak[c, g] = 0.0
                lw.prev_s[c, 0, g] = np.nan
                lw.prev_s[c, 1, g] = np.nan
                lw.count[c, g] = 0
        for kb in range(lay.nbody):
            for g in range(ng):
                lw.rms[0, kb, g] = 0.0
                lw.rms[1, kb, g] = 0.0
        if fused:
            _fused_crossing(b0, ng, lay, deck, car, convective, coarse, fine, ride, roads,
                            modes, lw)
        else:
            _lane_crossing(b0, ng, lay, deck, car, convective, coarse, fine, ride, roads,
                           modes, lw)
        for g in range(ng):  # each lane's deck alone after the exit, as superpose
            b = lw.lane_b[g]
            for c in range(lay.n_channels):
                w.peak[c] = lw.peak[c, g]
                w.prev_s[c, 0] = lw.prev_s[c, 0, g]
                w.prev_s[c, 1] = lw.prev_s[c, 1, g]
                w.prev_t[c, 0] = lw.prev_t[c, 0, g]
                w.prev_t[c, 1] = lw.prev_t[c, 1, g]
                w.count[c] = lw.count[c, g]
            for i in range(2 * lay.d):
                w.xr[i] = lw.xr[i, g]
                w.xc[i] = lw.xc[i, g]
            for k in range(nk):
                w.q[k] = complex(lw.q_re[k, g], lw.q_im[k, g])
            for k in range(lay.size):
                w.sm[k] = 0.0
                w.smd[k] = 0.0
            _copy_row(w.peak, out.peaks_crossing, b)
            rough._free_deck(b, lay, deck, fine, modes, w)
            _copy_row(w.peak, out.peaks, b)
            for kb in range(lay.nbody):
                out.rms[b, kb] = math.sqrt(lw.rms[0, kb, g] / (fine.to_exit[b] * fine.h[b]))
            for i in range(2 * lay.n + 2 * lay.m):
                at = i if i < 2 * lay.n else i + 2 * lay.d
                out.final[b, at] = rough._re_dot(modes.state[u], i, w.q, nk)
            for i in range(2 * lay.d):
                out.final[b, lay.q + i] = w.xr[i]
            for i in range(lay.s):
                out.final[b, lay.ua + i] = 0.0


def plan_groups(args, g_max: int) -> tuple[np.ndarray, np.ndarray]:
    """The batch's scenarios grouped by what the lanes share (speed, fine grid, smooth run,
    structure, vehicle), in groups of at most ``g_max``: (order, group starts)."""
    car, coarse, fine, ride, roads, modes = args[2], *args[4:9]
    keys: dict[tuple, list[int]] = {}
    for b in range(fine.h.shape[0]):
        key = (car.speed[b], fine.h[b], fine.to_exit[b], fine.n_total[b], coarse.row[b],
               modes.index[b], roads.rows[b, 2], roads.rows[b, 5], ride.transition[b].tobytes(),
               ride.hold[b].tobytes(), car.offset[b].tobytes(), car.kc[b].tobytes(),
               car.cc[b].tobytes(), car.upper[b].tobytes(), car.lower[b].tobytes())
        keys.setdefault(key, []).append(b)
    order, starts = [], [0]
    for members in keys.values():
        for lo in range(0, len(members), g_max):
            part = members[lo:lo + g_max]
            order.extend(part)
            starts.append(starts[-1] + len(part))
    return np.array(order, dtype=np.int64), np.array(starts, dtype=np.int64)


@njit(cache=CACHE, _nrt=False)
def _fused_crossing(b0, ng, lay, deck, car, convective, coarse, fine, ride, roads, modes, w):
    """:func:`_lane_crossing` with each lane's whole step in one loop over the lanes and
    every tracker a plain max (a bound: what a lane body generated per layout could cost),
    written out for the paper's layout only: 2 modes, 5 kept eigen-coordinates, a 1-DOF
    car on one axle, one output point, 3 TMDs; every lane at the same road cell."""
    u = modes.index[b0]
    hb = fine.h[b0]
    kx = fine.to_exit[b0]
    last = coarse.n_on[b0]
    v = car.speed[b0]
    beta = deck.beta[b0]
    span = math.pi / beta
    off = car.offset[b0, 0]
    tr, hd = ride.transition[b0], ride.hold[b0]
    am, bd, br = ride.a[b0], ride.b_disp[b0], ride.b_rate[b0]
    kc, cc, ct = car.kc[b0, 0], car.cc[b0, 0], car.contact[b0, 0, 0]
    up = car.upper[b0, 0, 0]
    gs = modes.state[u]
    phi, phi_t = deck.phi_pts[b0], deck.phi_t[b0]
    gd, gr, ga, gf = modes.disp[u], modes.rate[u], modes.acc[u], modes.force_acc[u]
    gst, gsr = modes.stroke[u], modes.stroke_rate[u]
    row0 = roads.rows[w.lane_b[0]]
    dx, n_cells = row0[2], row0[5]
    cell0 = rough._cell_at(row0, 0.0 - off)
    wrap = 0.0
    for g in range(ng):
        w.first[g] = int(roads.rows[w.lane_b[g], 4])
    rate = v * hb / dx
    i_coarse = 0
    cd, ca, cb, cs, ct0 = lay.c_disp, lay.c_acc, lay.c_body, lay.c_stroke, lay.c_tmd
    n = 2
    for step in range(kx + 1):
        t = step * hb
        p = cell0 + step * rate - wrap
        while p >= n_cells:
            wrap += n_cells
            p -= n_cells
        j = int(p)
        j1 = j + 1 if j + 1 < int(n_cells) else 0
        tt = p - j
        t2 = tt * tt
        t3 = t2 * tt
        c0, c1, c2, c3 = 2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + tt, -2 * t3 + 3 * t2, t3 - t2
        d0, d1, d2, d3 = 6 * t2 - 6 * tt, 3 * t2 - 4 * tt + 1, -6 * t2 + 6 * tt, 3 * t2 - 2 * tt
        xa = v * t - off
        on = step <= kx and 0.0 <= xa <= span
        sh0 = sh1 = vs0 = vs1 = 0.0
        if on:
            s1 = math.sin(beta * xa)
            cs1 = math.cos(beta * xa)
            sh0 = s1
            sh1 = 2.0 * cs1 * s1 - 0.0
            vs0 = v * ((0 + 1) * beta * cs1)
            vs1 = v * ((1 + 1) * beta * (2.0 * cs1 * cs1 - 1.0))
        loaded = on and kc != 0.0
        exit_ = step == kx
        if step < kx:
            i_coarse = rough._smooth_at(b0, t, i_coarse, coarse, w)
        else:
            for k in range(lay.size):
                w.sm[k] = 0.0
                w.smd[k] = 0.0
        sm, smd = w.sm, w.smd
        for g in range(ng):
            f = w.first[g]
            p0, p1 = roads.values[f + j], roads.values[f + j1]
            m0, m1 = roads.slopes[f + j] * dx, roads.slopes[f + j1] * dx
            r1 = c0 * p0 + c1 * m0 + c2 * p1 + c3 * m1
            v1 = (d0 * p0 + d1 * m0 + d2 * p1 + d3 * m1) / dx * v
            r0, v0 = w.r0[0, g], w.v0[0, g]
            xr0, xr1 = w.xr[0, g], w.xr[1, g]
            if step > 0:
                n0 = 0.0 + tr[0, 0] * xr0 + tr[0, 1] * xr1 + (
                    hd[0, 0, 0] * r0 + hd[1, 0, 0] * v0 + hd[2, 0, 0] * r1 + hd[3, 0, 0] * v1)
                n1 = 0.0 + tr[1, 0] * xr0 + tr[1, 1] * xr1 + (
                    hd[0, 1, 0] * r0 + hd[1, 1, 0] * v0 + hd[2, 1, 0] * r1 + hd[3, 1, 0] * v1)
                xr0, xr1 = n0, n1
            fr0 = fr1 = 0.0
            if loaded:
                fa = kc * (0.0 + ct * xr0 - r1) + cc * (0.0 + ct * xr1 - v1)
                fr0 = 0.0 + sh0 * fa
                fr1 = 0.0 + sh1 * fa
            er0 = er1 = erd0 = erd1 = 0.0
            for k in range(5):
                pr = 0.0 + w.h1_re[k, 0] * fr0 + w.h1_re[k, 1] * fr1
                pi = 0.0 + w.h1_im[k, 0] * fr0 + w.h1_im[k, 1] * fr1
                qre, qim = w.qr_re[k, g], w.qr_im[k, g]
                if step > 0:
                    er, ei = w.el_re[k], w.el_im[k]
                    qre, qim = (er * qre - ei * qim + w.cr_re[k, g] + pr,
                                er * qim + ei * qre + w.cr_im[k, g] + pi)
                    w.qr_re[k, g] = qre
                    w.qr_im[k, g] = qim
                w.cr_re[k, g] = 0.0 + w.h0_re[k, 0] * fr0 + w.h0_re[k, 1] * fr1
                w.cr_im[k, g] = 0.0 + w.h0_im[k, 0] * fr0 + w.h0_im[k, 1] * fr1
                er0 += gs[0, k].real * qre - gs[0, k].imag * qim
                er1 += gs[1, k].real * qre - gs[1, k].imag * qim
                erd0 += gs[n, k].real * qre - gs[n, k].imag * qim
                erd1 += gs[n + 1, k].real * qre - gs[n + 1, k].imag * qim
            e1 = ev1 = 0.0
            if on:
                e1 += sh0 * er0
                ev1 += sh0 * erd0
                if convective:
                    ev1 += vs0 * er0
                e1 += sh1 * er1
                ev1 += sh1 * erd1
                if convective:
                    ev1 += vs1 * er1
            e0, ev0 = w.e0[0, g], w.ev0[0, g]
            xc0, xc1 = w.xc[0, g], w.xc[1, g]
            if step > 0:
                n0 = 0.0 + tr[0, 0] * xc0 + tr[0, 1] * xc1 + (
                    hd[0, 0, 0] * e0 + hd[1, 0, 0] * ev0 + hd[2, 0, 0] * e1 + hd[3, 0, 0] * ev1)
                n1 = 0.0 + tr[1, 0] * xc0 + tr[1, 1] * xc1 + (
                    hd[0, 1, 0] * e0 + hd[1, 1, 0] * ev0 + hd[2, 1, 0] * e1 + hd[3, 1, 0] * ev1)
                xc0, xc1 = n0, n1
            fc0 = fc1 = 0.0
            if loaded:
                fa = kc * (0.0 + ct * xc0 - e1) + cc * (0.0 + ct * xc1 - ev1)
                fc0 = 0.0 + sh0 * fa
                fc1 = 0.0 + sh1 * fa
            disp = rt = acc = eta0 = eta1 = 0.0
            st0 = st1 = st2 = sr0 = sr1 = sr2 = 0.0
            for k in range(5):
                pr = 0.0 + w.h1_re[k, 0] * fc0 + w.h1_re[k, 1] * fc1
                pi = 0.0 + w.h1_im[k, 0] * fc0 + w.h1_im[k, 1] * fc1
                qre, qim = w.qc_re[k, g], w.qc_im[k, g]
                if step > 0:
                    er, ei = w.el_re[k], w.el_im[k]
                    qre, qim = (er * qre - ei * qim + w.cc_re[k, g] + pr,
                                er * qim + ei * qre + w.cc_im[k, g] + pi)
                w.cc_re[k, g] = 0.0 + w.h0_re[k, 0] * fc0 + w.h0_re[k, 1] * fc1
                w.cc_im[k, g] = 0.0 + w.h0_im[k, 0] * fc0 + w.h0_im[k, 1] * fc1
                if exit_:
                    qe = modes.q_exit[w.lane_b[g], k]
                    qre += qe.real
                    qim += qe.imag
                w.qc_re[k, g] = qre
                w.qc_im[k, g] = qim
                are = w.qr_re[k, g] + qre
                aim = w.qr_im[k, g] + qim
                w.q_re[k, g] = are
                w.q_im[k, g] = aim
                disp += gd[0, k].real * are - gd[0, k].imag * aim
                rt += gr[0, k].real * are - gr[0, k].imag * aim
                acc += ga[0, k].real * are - ga[0, k].imag * aim
                st0 += gst[0, k].real * are - gst[0, k].imag * aim
                st1 += gst[1, k].real * are - gst[1, k].imag * aim
                st2 += gst[2, k].real * are - gst[2, k].imag * aim
                sr0 += gsr[0, k].real * are - gsr[0, k].imag * aim
                sr1 += gsr[1, k].real * are - gsr[1, k].imag * aim
                sr2 += gsr[2, k].real * are - gsr[2, k].imag * aim
                eta0 += gs[0, k].real * are - gs[0, k].imag * aim
                eta1 += gs[1, k].real * are - gs[1, k].imag * aim
            if exit_:
                xr0 += coarse.state[coarse.row[w.lane_b[g]], last, lay.q]
                xr1 += coarse.state[coarse.row[w.lane_b[g]], last, lay.q + 1]
            acc += gf[0, 0] * (fr0 + fc0)
            disp += phi[0, 0] * sm[0]
            rt += phi[0, 0] * sm[n]
            acc += phi[0, 0] * smd[n]
            acc += gf[0, 1] * (fr1 + fc1)
            disp += phi[0, 1] * sm[1]
            rt += phi[0, 1] * sm[n + 1]
            acc += phi[0, 1] * smd[n + 1]
            w.peak[cd, g] = max(w.peak[cd, g], abs(disp))
            w.peak[ca, g] = max(w.peak[ca, g], abs(acc))
            st0 = st0 + sm[lay.z] - phi_t[0, 0] * sm[0] - phi_t[0, 1] * sm[1]
            st1 = st1 + sm[lay.z + 1] - phi_t[1, 0] * sm[0] - phi_t[1, 1] * sm[1]
            st2 = st2 + sm[lay.z + 2] - phi_t[2, 0] * sm[0] - phi_t[2, 1] * sm[1]
            w.peak[ct0, g] = max(w.peak[ct0, g], abs(st0))
            w.peak[ct0 + 1, g] = max(w.peak[ct0 + 1, g], abs(st1))
            w.peak[ct0 + 2, g] = max(w.peak[ct0 + 2, g], abs(st2))
            xdr = 0.0 + am[1, 0] * xr0 + am[1, 1] * xr1 + (bd[1, 0] * r1 + br[1, 0] * v1)
            xdc = 0.0 + am[1, 0] * xc0 + am[1, 1] * xc1 + (bd[1, 0] * e1 + br[1, 0] * ev1)
            veh0 = xr0 + xc0 + sm[lay.q]
            vacc = xdr + xdc + smd[lay.qd]
            w.peak[cb, g] = max(w.peak[cb, g], abs(veh0))
            w.peak[cb + 1, g] = max(w.peak[cb + 1, g], abs(vacc))
            eta0 = sm[0] + eta0
            eta1 = sm[1] + eta1
            y = 0.0 + up * veh0
            lo = r1
            if on:
                lo += sh0 * eta0
                lo += sh1 * eta1
            w.peak[cs, g] = max(w.peak[cs, g], abs(y - lo))
            sq = vacc ** 2
            if step > 0:
                w.rms[0, 0, g] += 0.5 * (w.rms[1, 0, g] + sq) * hb
            w.rms[1, 0, g] = sq
            w.xr[0, g], w.xr[1, g], w.xc[0, g], w.xc[1, g] = xr0, xr1, xc0, xc1
            w.r0[0, g], w.v0[0, g], w.e0[0, g], w.ev0[0, g] = r1, v1, e1, ev1
