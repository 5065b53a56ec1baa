"""Exact response of a simply supported deck (and its TMDs) to trains of moving constant forces.

The deck (n sine modes, modal damping ratios zeta_j) with m TMDs hanging from it is linear
and time invariant, s' = A s + b(t), with s = [eta(n), eta'(n), z(m), z'(m)]. The forcing is
known: an axle of load P at offset o (behind the first axle) is on the span for
o/v <= t <= (o + L)/v and forces mode j with -P sin(j pi (v t - o) / L), a sum of two complex
exponentials exp(+-i Omega_j t), Omega_j = j pi v / L. In the eigenbasis of A (q = V^-1 s,
q_k' = lambda_k q_k + sum_j G_kj F_j(t), diagonalised once per distinct structure, as
:mod:`vbi.engine.free` does off the span) the integral of one step is closed form:

    q_k(t + d) = exp(lambda_k d) q_k(t) + (i/2) sum_j G_kj [Z_j E(lambda_k, i Omega_j, d)
                                                           - conj(Z_j) E(lambda_k, -i Omega_j, d)]

with Z_j(t) = sum_{axles on} P exp(i j theta), theta = pi (v t - o) / L, and
E(lambda, mu, d) = (exp(mu d) - exp(lambda d)) / (mu - lambda) = d exp(lambda d) phi_1((mu - lambda) d),
phi_1(z) = (exp(z) - 1) / z by its series for small |z|: the undamped resonant case
lambda = i Omega (E = d exp(lambda d)) needs no special branch. A step that contains an axle's
entry or exit is split there; the state is exact at every sample, whatever the step, so the
step only resolves the outputs (see :func:`output_step`).

Outputs: deck displacement (all modes) at span points, deck acceleration at the same points
summed over every mode (the definition of every engine path, so a store never mixes two), or
over the modes up to ``max_frequency`` when asked (``"en1990"``: EN 1990 A2.4.4.2.1(4)P),
TMD strokes, and with histories the deck displacement under the first axle.
Peaks are refined between samples: cubic Hermite with the known rate for displacements and
strokes, a three-point parabola for accelerations (the kernel's trackers).

Conventions: time 0 = the axle at offset 0 enters at x = 0; z positive upward; loads [N]
push down; peaks are absolute values. Modal mass mu L / 2, omega_j = (j pi / L)^2 sqrt(EI / mu).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vbi.engine.free import (
    COND_LIMIT,
    _condition,
    _decompose,
    _unique_rows,
    conjugate_halves,
    structure_matrix,
)
from vbi.engine.kernel import _track, _track_smooth
from vbi.errors import ConfigError

# EN 1990:2002/A1:2005, A2.4.4.2.1(4)P: deck accelerations are checked for frequencies up
# to the greater of 30 Hz, 1.5 f_1 and f_3.
BAND_FLOOR_HZ = 30.0
SAMPLES_PER_PERIOD = 20.0
# below this |z| = |mu - lambda| d, phi_1(z) is summed as a series (no cancellation)
SERIES_LIMIT = 0.1


def default_band(frequency_1: np.ndarray) -> np.ndarray:
    """EN 1990 A2.4.4.2.1(4)P band [Hz] of a simply supported deck: max(30, 1.5 f_1, f_3 = 9 f_1)."""
    return np.maximum(BAND_FLOOR_HZ, 9.0 * np.asarray(frequency_1, dtype=float))


def natural_frequencies(length, flexural_rigidity, mass_per_length, n: int) -> np.ndarray:
    """omega_j = (j pi / L)^2 sqrt(EI / mu) [rad/s], shape (B, n)."""
    j = np.arange(1, n + 1)
    length = np.asarray(length, dtype=float)[:, None]
    return (j * np.pi / length) ** 2 * np.sqrt(
        np.asarray(flexural_rigidity, dtype=float)[:, None]
        / np.asarray(mass_per_length, dtype=float)[:, None])


def output_step(band_hz: np.ndarray, n_band: np.ndarray, speed: np.ndarray, length: np.ndarray,
                samples_per_period: float = SAMPLES_PER_PERIOD) -> np.ndarray:
    """Largest output step [s]: ``samples_per_period`` samples per period of the band edge or
    of the fastest in-band forcing, n_band v / (2 L), whichever is faster. The dynamics are
    exact at any step; this only sets how finely the peaks are sampled."""
    rate = np.maximum(band_hz, n_band * speed / (2.0 * length))
    return 1.0 / (samples_per_period * rate)


# ---------------------------------------------------------------------------- validation


def _array(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise ConfigError(name, arr.shape, f"must have shape {shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ConfigError(f"{name}{list(idx)}", float(arr[idx]), "must be finite")
    return arr


def _require(name: str, arr: np.ndarray, ok: np.ndarray, reason: str) -> None:
    if not ok.all():
        idx = tuple(int(i) for i in np.argwhere(~ok)[0])
        raise ConfigError(f"{name}{list(idx)}", float(arr[idx]), reason)


def _validate(length, flexural_rigidity, mass_per_length, damping_ratio, speed, axle_offset,
              axle_load, tmd_span_fraction, tmd_mass, tmd_stiffness, tmd_damping, points,
              free_vibration, dt):
    length = np.asarray(length, dtype=float)
    if length.ndim != 1 or length.size == 0:
        raise ConfigError("length", length.shape, "must be a non-empty 1-D array (B,)")
    nb = length.shape[0]
    zeta = np.asarray(damping_ratio, dtype=float)
    if zeta.ndim != 2 or zeta.shape[0] != nb or zeta.shape[1] == 0:
        raise ConfigError("damping_ratio", zeta.shape, f"must have shape ({nb}, n), n >= 1")
    offs = np.asarray(axle_offset, dtype=float)
    if offs.ndim != 2 or offs.shape[0] != nb or offs.shape[1] == 0:
        raise ConfigError("axle_offset", offs.shape, f"must have shape ({nb}, A), A >= 1")
    tfrac = np.asarray(tmd_span_fraction, dtype=float)
    if tfrac.ndim != 2 or tfrac.shape[0] != nb:
        raise ConfigError("tmd_span_fraction", tfrac.shape, f"must have shape ({nb}, m)")
    n, na, m = zeta.shape[1], offs.shape[1], tfrac.shape[1]
    out = {
        "length": _array("length", length, (nb,)),
        "flexural_rigidity": _array("flexural_rigidity", flexural_rigidity, (nb,)),
        "mass_per_length": _array("mass_per_length", mass_per_length, (nb,)),
        "damping_ratio": _array("damping_ratio", zeta, (nb, n)),
        "speed": _array("speed", speed, (nb,)),
        "axle_offset": _array("axle_offset", offs, (nb, na)),
        "axle_load": _array("axle_load", axle_load, (nb, na)),
        "tmd_span_fraction": _array("tmd_span_fraction", tfrac, (nb, m)),
        "tmd_mass": _array("tmd_mass", tmd_mass, (nb, m)),
        "tmd_stiffness": _array("tmd_stiffness", tmd_stiffness, (nb, m)),
        "tmd_damping": _array("tmd_damping", tmd_damping, (nb, m)),
        "free_vibration": _array("free_vibration", free_vibration, (nb,)),
    }
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 1 or pts.size == 0:
        raise ConfigError("points", pts.shape, "must be a non-empty 1-D array of span fractions")
    out["points"] = _array("points", pts, pts.shape)
    for key in ("length", "flexural_rigidity", "mass_per_length", "speed", "tmd_mass",
                "tmd_stiffness"):
        _require(key, out[key], out[key] > 0.0, "must be > 0")
    z = out["damping_ratio"]
    _require("damping_ratio", z, (z >= 0.0) & (z < 1.0), "must be in [0, 1) (underdamped modes)")
    for key in ("tmd_damping", "free_vibration"):
        _require(key, out[key], out[key] >= 0.0, "must be >= 0")
    for key in ("tmd_span_fraction", "points"):
        _require(key, out[key], (out[key] >= 0.0) & (out[key] <= 1.0), "must be in [0, 1]")
    load = out["axle_load"]
    _require("axle_load", load, load >= 0.0, "must be >= 0 [N] (a load pushes down; 0 pads)")
    loaded = load > 0.0
    if not loaded.any(axis=1).all():
        b = int(np.argmin(loaded.any(axis=1)))
        raise ConfigError(f"axle_load[{b}]", load[b].tolist(), "needs at least one load > 0")
    offs = out["axle_offset"]
    _require("axle_offset", offs, ~loaded | (offs >= 0.0), "must be >= 0 [m] behind the first axle")
    for b in range(nb):
        o = offs[b, loaded[b]]
        if np.any(np.diff(o) < 0.0):
            a = int(np.flatnonzero(loaded[b])[np.argmax(np.diff(o) < 0.0) + 1])
            raise ConfigError(f"axle_offset[{b}, {a}]", float(offs[b, a]),
                              "axles must be in order: offsets non-decreasing")
    if dt is not None:
        dt = np.broadcast_to(np.asarray(dt, dtype=float), (nb,))
        _require("dt", dt, ~np.isnan(dt) & (dt > 0.0), "must be a number > 0 [s] (inf: no bound)")
    return out, n, m


# ------------------------------------------------------------------------ eigen structure


def _deck_modes(v: dict[str, np.ndarray], n: int) -> dict[str, np.ndarray]:
    nb = v["length"].shape[0]
    omega = natural_frequencies(v["length"], v["flexural_rigidity"], v["mass_per_length"], n)
    modal_mass = 0.5 * v["mass_per_length"] * v["length"]
    j = np.arange(1, n + 1)
    phi_t = np.sin(np.pi * v["tmd_span_fraction"][:, :, None] * j)  # (B, m, n)
    return {
        "speed": v["speed"], "omega": omega,
        "inv_n": np.broadcast_to((1.0 / modal_mass)[:, None], (nb, n)).copy(),
        "km": modal_mass[:, None] * omega**2,
        "cm": 2.0 * v["damping_ratio"] * modal_mass[:, None] * omega,
        "phi_t": phi_t, "mt": v["tmd_mass"], "kt": v["tmd_stiffness"], "ct": v["tmd_damping"],
    }


def _decompose_decks(a: dict[str, np.ndarray], n: int) -> tuple[np.ndarray, ...]:
    """(lambda, V, V^-1) of decks without TMDs, mode by mode in closed form: each mode is a
    2x2 block, so V^-1 B is diagonal and a step costs O(n), not O(n^2)."""
    nu = a["km"].shape[0]
    omega = np.sqrt(a["km"] * a["inv_n"])
    zeta = 0.5 * a["cm"] * a["inv_n"] / omega
    l1 = omega * (-zeta + 1j * np.sqrt(1.0 - zeta**2))
    l2 = np.conj(l1)
    lam = np.concatenate([l1, l2], axis=1)
    vec = np.zeros((nu, 2 * n, 2 * n), dtype=complex)
    vinv = np.zeros_like(vec)
    j = np.arange(n)
    det = l2 - l1
    vec[:, j, j] = 1.0
    vec[:, n + j, j] = l1
    vec[:, j, n + j] = 1.0
    vec[:, n + j, n + j] = l2
    vinv[:, j, j] = l2 / det
    vinv[:, j, n + j] = -1.0 / det
    vinv[:, n + j, j] = -l1 / det
    vinv[:, n + j, n + j] = 1.0 / det
    return lam, vec, vinv


def _structures(a: dict[str, np.ndarray], n: int, m: int, points: np.ndarray,
                band: np.ndarray):
    """Eigen data and output gains per distinct structure (a sweep's speeds share one)."""
    nb = a["speed"].shape[0]
    keys = np.concatenate([a[k].reshape(nb, -1) for k in ("inv_n", "cm", "km", "phi_t", "mt",
                                                          "kt", "ct")] + [band[:, None]], axis=1)
    first, index = _unique_rows(keys)
    u = {k: val[first] for k, val in a.items()}
    if m == 0:
        lam, vec, vinv = _decompose_decks(u, n)
        exact = np.ones(len(first), dtype=bool)
    else:
        lam, vec, vinv = _decompose(structure_matrix(u, n, m))
        with np.errstate(all="ignore"):
            cond = _condition(vec, vinv, u, n, m)
        exact = np.isfinite(cond) & (cond < COND_LIMIT) & np.all(np.isfinite(lam), axis=1)
    lam, vec, vinv, keep, weight, n_keep = conjugate_halves(lam, vec, vinv)
    nk = int(n_keep.max())
    lam = np.where(keep, lam, 0.0)[:, :nk]
    vw = (vec * weight[:, None, :])[:, :, :nk]
    vinv = np.where(exact[:, None, None], vinv * keep[:, :, None], 0.0)[:, :nk, :]
    gmat = vinv[:, :, n:2 * n] * u["inv_n"][:, None, :]  # (U, K, n): q' = lam q + G F
    nz = np.abs(gmat) > 0.0
    ncol = nz.sum(axis=2).astype(np.int64)
    cols = np.argsort(~nz, axis=2, kind="stable").astype(np.int64)
    omega = np.sqrt(u["km"] * u["inv_n"])
    in_band = omega / (2.0 * np.pi) <= band[first][:, None] * (1.0 + 1e-12)
    in_band[:, 0] = True
    j = np.arange(1, n + 1)
    phi_p = np.sin(np.pi * points[:, None] * j)  # (P, n)
    deck, rate = vw[:, :n, :], vw[:, n:2 * n, :]
    gains = {
        "disp": np.einsum("pj,ujk->upk", phi_p, deck),
        "rate": np.einsum("pj,ujk->upk", phi_p, rate),
        "acc": np.einsum("pj,uj,ujk->upk", phi_p, in_band, rate) * lam[:, None, :],
        "force_acc": phi_p[None, :, :] * (u["inv_n"] * in_band)[:, None, :],
        "stroke": vw[:, 2 * n:2 * n + m, :] - np.einsum("uij,ujk->uik", u["phi_t"], deck),
        "stroke_rate": vw[:, 2 * n + m:, :] - np.einsum("uij,ujk->uik", u["phi_t"], rate),
        "tmd": vw[:, 2 * n:2 * n + m, :],
        "state": vw,
    }
    gains = {k: np.ascontiguousarray(val, dtype=complex if k != "force_acc" else float)
             for k, val in gains.items()}
    return (index, exact, n_keep, np.ascontiguousarray(lam), np.ascontiguousarray(gmat),
            np.ascontiguousarray(cols), ncol, gains, in_band.sum(axis=1)[index])


# ---------------------------------------------------------------------------------- kernel


@njit(cache=True, inline="always")
def _eint(lam, mu, el, em, d):
    """E = int_0^d exp(lam (d - u)) exp(mu u) du, given el = exp(lam d), em = exp(mu d)."""
    z = (mu - lam) * d
    if abs(z) < SERIES_LIMIT:
        # phi_1(z) = sum z^k / (k+1)!, Horner to k = 10 (|z| < 0.1: error < 1e-19)
        s = 1.0 + 0.0j
        for k in range(11, 0, -1):
            s = 1.0 + z * s / (k + 1)
        return d * el * s
    return (em - el) / (mu - lam)


@njit(cache=True, inline="always")
def _set_z(z, n, lo, hi, v, t, offset, load, length):
    """Z_j = sum over axles lo..hi-1 of P exp(i j theta), theta = pi (v t - o) / L."""
    for j in range(n):
        z[j] = 0.0j
    for a in range(lo, hi):
        theta = math.pi * (v * t - offset[a]) / length
        e1 = complex(math.cos(theta), math.sin(theta))
        p = load[a] * e1
        for j in range(n):
            z[j] += p
            p *= e1


@njit(cache=True, inline="always")
def _advance(q, z, nk, n, lam_u, gmat_u, cols_u, ncol_u, omega_f, d, on, el, rot):
    """Exact step of length d with the on-set fixed: q <- e^{lam d} q + forcing; z rotated."""
    for k in range(nk):
        el[k] = np.exp(lam_u[k] * d)
    for j in range(n):
        rot[j] = complex(math.cos(omega_f[j] * d), math.sin(omega_f[j] * d))
    if on:
        for k in range(nk):
            acc = 0.0j
            for c in range(ncol_u[k]):
                j = cols_u[k, c]
                wp = 1j * omega_f[j]
                ep = _eint(lam_u[k], wp, el[k], rot[j], d)
                em = _eint(lam_u[k], -wp, el[k], rot[j].conjugate(), d)
                acc += gmat_u[k, j] * (z[j] * ep - z[j].conjugate() * em)
            q[k] = el[k] * q[k] + 0.5j * acc
        for j in range(n):
            z[j] *= rot[j]
    else:
        for k in range(nk):
            q[k] *= el[k]


@njit(cache=True, inline="always")
def _re(g, r, q, nk):
    """Re(sum_k g[r, k] q_k): an output channel (row r of a gain matrix, no array view)."""
    acc = 0.0
    for k in range(nk):
        acc += g[r, k].real * q[k].real - g[r, k].imag * q[k].imag
    return acc


@njit(cache=True)
def force_train_kernel(index, n_keep, lam, gmat, cols, ncol, g_disp, g_rate, g_acc, g_force,
                       g_stroke, g_stroke_rate, g_tmd, g_state, length, speed, offset, load,
                       n_axle, h, n_steps, peaks, final, record, row0, hist_t, hist_disp,
                       hist_acc, hist_tmd, hist_contact):
    """Propagate every scenario exactly over its output grid, tracking the peaks.

    Axles 0..n_axle[b]-1 of ``offset``/``load`` are the loaded ones, in order. ``peaks``
    (B, 2P + m): per point |disp| then |acc|, then the TMD strokes. With ``record`` the
    histories also keep the deck displacement under the first axle (0 off the span).
    """
    nb = speed.shape[0]
    n = gmat.shape[2]
    npt = g_disp.shape[1]
    m = g_stroke.shape[1]
    ns = g_state.shape[1]
    kmax = lam.shape[1]
    nch = 2 * npt + m
    q = np.empty(kmax, dtype=np.complex128)
    el = np.empty(kmax, dtype=np.complex128)
    el_h = np.empty(kmax, dtype=np.complex128)
    gp = np.empty((kmax, n), dtype=np.complex128)
    gm = np.empty((kmax, n), dtype=np.complex128)
    z = np.empty(n, dtype=np.complex128)
    rot = np.empty(n, dtype=np.complex128)
    rot_h = np.empty(n, dtype=np.complex128)
    omega_f = np.empty(n)
    peak = np.zeros(nch)
    prev_s = np.zeros((nch, 2))
    prev_t = np.zeros((nch, 2))
    count = np.zeros(nch, dtype=np.int64)
    for b in range(nb):
        u = index[b]
        nk = n_keep[u]
        v = speed[b]
        span = length[b]
        hb = h[b]
        na = n_axle[b]
        off = offset[b]
        ld = load[b]
        for j in range(n):
            omega_f[j] = (j + 1) * math.pi * v / span
            rot_h[j] = complex(math.cos(omega_f[j] * hb), math.sin(omega_f[j] * hb))
        for k in range(nk):
            el_h[k] = np.exp(lam[u, k] * hb)
            for c in range(ncol[u, k]):
                j = cols[u, k, c]
                wp = 1j * omega_f[j]
                gp[k, j] = 0.5j * gmat[u, k, j] * _eint(lam[u, k], wp, el_h[k], rot_h[j], hb)
                gm[k, j] = 0.5j * gmat[u, k, j] * _eint(lam[u, k], -wp, el_h[k],
                                                          rot_h[j].conjugate(), hb)
        for k in range(nk):
            q[k] = 0.0j
        for j in range(n):
            z[j] = 0.0j
        gd = g_disp[u]
        gr = g_rate[u]
        ga = g_acc[u]
        gf = g_force[u]
        gs = g_stroke[u]
        gsr = g_stroke_rate[u]
        gt = g_tmd[u]
        nc = ncol[u]
        cu = cols[u]
        peak[:] = 0.0
        count[:] = 0
        prev_s[:] = 0.0
        prev_t[:] = 0.0
        lo = 0  # axles lo..hi-1 are on the span
        hi = 0
        t_in = off[0] / v  # next entry and next exit
        t_out = np.inf
        t1 = 0.0
        for s in range(n_steps[b] + 1):
            if s > 0:
                t0 = (s - 1) * hb
                t1 = s * hb
                tc = t0
                while min(t_in, t_out) < t1:
                    tev = min(t_in, t_out)
                    if tev > tc:
                        _advance(q, z, nk, n, lam[u], gmat[u], cols[u], ncol[u], omega_f,
                                 tev - tc, hi > lo, el, rot)
                        tc = tev
                    if t_in <= t_out:
                        hi += 1
                    else:
                        lo += 1
                    _set_z(z, n, lo, hi, v, tc, off, ld, span)
                    t_in = off[hi] / v if hi < na else np.inf
                    t_out = (off[lo] + span) / v if lo < hi else np.inf
                    if tc > t0:
                        # the acceleration has a corner here (the modal force's slope
                        # jumps): sample it and start a new parabola segment, as the
                        # kernel's trackers do at its events
                        for p in range(npt):
                            acc_p = _re(ga, p, q, nk)
                            if hi > lo:
                                for j in range(n):
                                    acc_p -= gf[p, j] * z[j].imag
                            _track(2 * p + 1, acc_p, tc, peak, prev_s, prev_t, count)
                            count[2 * p + 1] = 0
                            _track(2 * p + 1, acc_p, tc, peak, prev_s, prev_t, count)
                if tc == t0:
                    if hi > lo:
                        for k in range(nk):
                            acc = 0.0j
                            for c in range(nc[k]):
                                j = cu[k, c]
                                acc += gp[k, j] * z[j] - gm[k, j] * z[j].conjugate()
                            q[k] = el_h[k] * q[k] + acc
                        for j in range(n):
                            z[j] *= rot_h[j]
                    else:
                        for k in range(nk):
                            q[k] *= el_h[k]
                else:
                    _advance(q, z, nk, n, lam[u], gmat[u], cols[u], ncol[u], omega_f,
                             t1 - tc, hi > lo, el, rot)
            for p in range(npt):
                disp = _re(gd, p, q, nk)
                acc_p = _re(ga, p, q, nk)
                if hi > lo:
                    for j in range(n):
                        acc_p -= gf[p, j] * z[j].imag
                _track_smooth(2 * p, disp, _re(gr, p, q, nk), t1, peak, prev_s, prev_t, count)
                _track(2 * p + 1, acc_p, t1, peak, prev_s, prev_t, count)
                if record:
                    hist_disp[row0[b] + s, p] = disp
                    hist_acc[row0[b] + s, p] = acc_p
            for i in range(m):
                _track_smooth(2 * npt + i, _re(gs, i, q, nk),
                              _re(gsr, i, q, nk), t1, peak, prev_s, prev_t, count)
                if record:
                    hist_tmd[row0[b] + s, i] = _re(gt, i, q, nk)
            if record:
                hist_t[row0[b] + s] = t1
                x1 = v * t1 - off[0]
                contact = 0.0
                if 0.0 <= x1 <= span:
                    for j in range(n):
                        contact += math.sin((j + 1) * math.pi * x1 / span) * _re(
                            g_state[u], j, q, nk)
                hist_contact[row0[b] + s] = contact
        for c in range(nch):
            peaks[b, c] = peak[c]
        for i in range(ns):
            final[b, i] = _re(g_state[u], i, q, nk)


# ------------------------------------------------------------------------------- interface


def run_force_trains(*, length, flexural_rigidity, mass_per_length, damping_ratio, speed,
                     axle_offset, axle_load, tmd_span_fraction, tmd_mass, tmd_stiffness,
                     tmd_damping, points, free_vibration, dt=None, histories: bool = False,
                     max_frequency: float | str | None = None,
                     samples_per_period: float | np.ndarray = SAMPLES_PER_PERIOD) -> dict:
    """Exact response of B decks to trains of moving constant forces.

    Parameters
    ----------
    length, flexural_rigidity, mass_per_length : (B,) span [m], EI [N m^2], mu [kg/m].
    damping_ratio : (B, n) modal damping ratios zeta_j, in [0, 1).
    speed : (B,) [m/s].
    axle_offset, axle_load : (B, A) offsets [m] behind the first axle (non-decreasing) and
        downward loads [N]; rows padded with load 0 (padding is ignored).
    tmd_span_fraction, tmd_mass, tmd_stiffness, tmd_damping : (B, m) TMDs hanging from the
        deck: position x/L, [kg], [N/m], [N s/m]; m may be 0.
    points : (P,) span fractions where the deck outputs are taken.
    free_vibration : (B,) [s] run on after the last axle leaves.
    dt : None, a float or (B,) largest output step [s] (inf: no bound); None =
        :func:`output_step`.
    histories : also return per-scenario time histories.
    max_frequency : [Hz] upper end of the band of the deck acceleration (modes with
        f_j <= max_frequency are summed) and of the sampling; None = every mode (what the
        RK4 kernel sums, the engine's one definition of ``deck_acc_max``); ``"en1990"`` =
        max(30 Hz, 1.5 f_1, f_3) (EN 1990 A2.4.4.2.1(4)P). Displacements use every mode.
    samples_per_period : float or (B,) samples per period of the band edge (or of the
        fastest in-band forcing).

    Returns
    -------
    dict with "deck_disp_max" (B, P) [m], "deck_acc_max" (B, P) [m/s^2],
    "tmd_stroke_max" (B, m) [m], "final_state" (B, 2n + 2m) = [eta, eta', z, z'],
    "ok" (B,) bool (False: nearly defective structure matrix, outputs NaN), "dt" (B,) [s];
    with ``histories``: "time", "deck_disp" (T, P), "deck_acc" (T, P), "tmd_disp" (T, m),
    lists with one array per scenario.
    """
    v, n, m = _validate(length, flexural_rigidity, mass_per_length, damping_ratio, speed,
                        axle_offset, axle_load, tmd_span_fraction, tmd_mass, tmd_stiffness,
                        tmd_damping, points, free_vibration, dt)
    nb = v["length"].shape[0]
    spp = _samples_per_period(samples_per_period, nb)
    a = _deck_modes(v, n)
    band = _band(max_frequency, a["omega"] / (2.0 * np.pi))
    index, exact, n_keep, lam, gmat, cols, ncol, g, n_band = _structures(
        a, n, m, v["points"], band)
    # loaded axles first, in order (padding with load 0 dropped)
    loaded = v["axle_load"] > 0.0
    order = np.argsort(~loaded, axis=1, kind="stable")
    offs = np.ascontiguousarray(np.take_along_axis(v["axle_offset"], order, axis=1))
    loads = np.ascontiguousarray(np.take_along_axis(v["axle_load"], order, axis=1))
    n_axle = loaded.sum(axis=1).astype(np.int64)
    last = offs[np.arange(nb), n_axle - 1]
    t_end = (last + v["length"]) / v["speed"] + v["free_vibration"]
    # a band edge below f_1 still samples mode 1, which the accelerations always include
    f_top = a["omega"][np.arange(nb), n_band - 1] / (2.0 * np.pi)
    step = output_step(np.maximum(band, f_top), n_band, v["speed"], v["length"], spp)
    if dt is not None:
        step = np.minimum(step, np.broadcast_to(np.asarray(dt, dtype=float), (nb,)))
    n_steps = np.maximum(np.ceil(t_end / step - 1e-9), 1).astype(np.int64)
    h = t_end / n_steps
    rows = n_steps + 1 if histories else np.zeros(nb, dtype=np.int64)
    row0 = np.concatenate([[0], np.cumsum(rows)[:-1]]).astype(np.int64)
    total = int(rows.sum())
    npt = v["points"].shape[0]
    hist_t = np.zeros(total)
    hist_disp = np.zeros((total, npt))
    hist_acc = np.zeros((total, npt))
    hist_tmd = np.zeros((total, m))
    hist_contact = np.zeros(total)
    peaks = np.zeros((nb, 2 * npt + m))
    final = np.zeros((nb, 2 * n + 2 * m))
    force_train_kernel(index, n_keep, lam, gmat, cols, ncol, g["disp"], g["rate"], g["acc"],
                       g["force_acc"], g["stroke"], g["stroke_rate"], g["tmd"], g["state"],
                       v["length"], v["speed"], offs, loads, n_axle, h, n_steps, peaks, final,
                       bool(histories), row0, hist_t, hist_disp, hist_acc, hist_tmd,
                       hist_contact)
    ok = exact[index]
    peaks[~ok] = np.nan
    final[~ok] = np.nan
    out = {
        "deck_disp_max": peaks[:, 0:2 * npt:2], "deck_acc_max": peaks[:, 1:2 * npt:2],
        "tmd_stroke_max": peaks[:, 2 * npt:], "final_state": final, "ok": ok, "dt": h,
    }
    if histories:
        cut = [slice(r, r + k) for r, k in zip(row0, rows, strict=True)]
        out["time"] = [hist_t[c] for c in cut]
        out["deck_disp"] = [hist_disp[c] for c in cut]
        out["deck_acc"] = [hist_acc[c] for c in cut]
        out["tmd_disp"] = [hist_tmd[c] for c in cut]
        out["contact_disp"] = [hist_contact[c] for c in cut]
    return out


def _samples_per_period(value, nb: int) -> np.ndarray:
    """``samples_per_period`` as (B,) numbers > 0; ConfigError otherwise."""
    if isinstance(value, bool):
        raise ConfigError("samples_per_period", value, "must be a number > 0")
    try:
        spp = np.broadcast_to(np.asarray(value, dtype=float), (nb,))
    except (TypeError, ValueError):
        raise ConfigError("samples_per_period", value, "must be a number > 0 or (B,) of them"
                          ) from None
    _require("samples_per_period", spp, np.isfinite(spp) & (spp > 0.0), "must be a number > 0")
    return spp


def _band(max_frequency, frequencies: np.ndarray) -> np.ndarray:
    """Band edge [Hz] (B,) of the deck accelerations from ``max_frequency`` (see
    :func:`run_force_trains`), given the natural frequencies (B, n) [Hz]."""
    if max_frequency is None:
        return frequencies[:, -1].copy()
    if isinstance(max_frequency, str):
        if max_frequency != "en1990":
            raise ConfigError("max_frequency", max_frequency,
                              "must be null, 'en1990' or a number > 0 [Hz]")
        return default_band(frequencies[:, 0])
    if isinstance(max_frequency, bool) or not float(max_frequency) > 0:
        raise ConfigError("max_frequency", max_frequency,
                          "must be null, 'en1990' or a number > 0 [Hz]")
    return np.full(frequencies.shape[0], float(max_frequency))


# ------------------------------------------------------- a known force that varies in time


def held_force_structures(deck, points: np.ndarray) -> tuple:
    """Eigen data and output gains of each distinct deck (+ TMDs) of a batch for a known
    modal force F_j(t) that varies in time (q' = lambda q + G F, the moving-force path's
    eigenbasis), with every mode in the deck accelerations, and the inverse of the state map.

    Parameters
    ----------
    deck : kernel.Deck-like arrays (B, ...): inv_n [1/kg], cm [N s/m], km [N/m], phi_t [1],
        mt [kg], kt [N/m], ct [N s/m]
    points : (P,) span fractions of the deck output points

    Returns
    -------
    (index, exact, n_keep, lam, gmat, gains, state_inverse): as :func:`run_force_trains`'s
    structures (gains "disp", "acc", "force_acc", "stroke", "state"), and ``state_inverse``
    (U, 2K, N) real: [Re q; Im q] = state_inverse @ s for a state s = Re(state q).
    """
    nb, n = deck.inv_n.shape
    m = deck.mt.shape[1]
    a = {"speed": np.zeros(nb), "omega": np.sqrt(deck.km * deck.inv_n), "inv_n": deck.inv_n,
         "km": deck.km, "cm": deck.cm, "phi_t": deck.phi_t, "mt": deck.mt, "kt": deck.kt,
         "ct": deck.ct}
    band = a["omega"].max(axis=1) / (2.0 * np.pi)  # every mode in the accelerations
    index, exact, n_keep, lam, gmat, _, _, gains, _ = _structures(
        a, n, m, np.asarray(points, dtype=float), band)
    vw = gains["state"]  # (U, N, K): s = Re(vw q)
    real = np.concatenate([vw.real, -vw.imag], axis=2)  # s = [Re vw, -Im vw] [Re q; Im q]
    state_inverse = np.linalg.pinv(real)  # minimum norm: Im q = 0 for a real eigenvalue
    return index, exact, n_keep, lam, gmat, gains, np.ascontiguousarray(state_inverse)


@njit(cache=True, inline="always")
def linear_hold(lam, d):
    """(exp(lam d), w0, w1): the exact step of q' = lam q + f(t) over d [s] for a force held
    linearly between its end values, q(d) = exp(lam d) q(0) + w0 f(0) + w1 f(d).

    Parameters
    ----------
    lam : complex eigenvalue [1/s]
    d : step [s]
    """
    z = lam * d
    el = np.exp(z)
    if abs(z) < SERIES_LIMIT:
        # phi_1 = sum z^k / (k+1)!, phi_2 = sum z^k / (k+2)! (|z| < 0.1: error < 1e-19)
        p1 = 1.0 + 0.0j
        p2 = 1.0 + 0.0j
        for k in range(11, 0, -1):
            p1 = 1.0 + z * p1 / (k + 1)
            p2 = 1.0 + z * p2 / (k + 2)
        p2 = p2 / 2.0
    else:
        p1 = (el - 1.0) / z
        p2 = (el - 1.0 - z) / (z * z)
    return el, d * (p1 - p2), d * p2
