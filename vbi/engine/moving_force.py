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
from dataclasses import dataclass
from typing import NamedTuple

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
from vbi.engine.kernel import _BORROWING, Trackers, _track, _track_smooth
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


@dataclass(frozen=True)
class TrainDeck:
    """B simply supported decks for :func:`run_force_trains` (one row per scenario).

    Parameters
    ----------
    length : (B,) span L [m]
    flexural_rigidity : (B,) EI [N m^2]
    mass_per_length : (B,) mu [kg/m]
    damping_ratio : (B, n) modal damping ratios zeta_j, in [0, 1); n is the mode count
    """

    length: np.ndarray
    flexural_rigidity: np.ndarray
    mass_per_length: np.ndarray
    damping_ratio: np.ndarray


@dataclass(frozen=True)
class Trains:
    """B trains of moving constant forces (one row per scenario).

    Parameters
    ----------
    speed : (B,) [m/s]
    axle_offset : (B, A) offsets behind the first axle [m], non-decreasing among the loaded
        axles
    axle_load : (B, A) downward loads [N]; rows padded with load 0 (padding is ignored)
    """

    speed: np.ndarray
    axle_offset: np.ndarray
    axle_load: np.ndarray


@dataclass(frozen=True)
class HangingTmds:
    """m TMDs hanging from each of B decks (m may be 0: :meth:`none`).

    Parameters
    ----------
    span_fraction : (B, m) positions x / L [1]
    mass : (B, m) [kg]
    stiffness : (B, m) [N/m]
    damping : (B, m) [N s/m]
    """

    span_fraction: np.ndarray
    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray

    @classmethod
    def none(cls, nb: int) -> HangingTmds:
        """No TMD on any of ``nb`` decks.

        Parameters
        ----------
        nb : the number of scenarios B
        """
        empty = np.zeros((nb, 0))
        return cls(empty, empty, empty, empty)


#: the flat names of the grouped inputs (the names validation errors give)
COLUMNS = {"deck": ("length", "flexural_rigidity", "mass_per_length", "damping_ratio"),
           "trains": ("speed", "axle_offset", "axle_load"),
           "tmds": ("tmd_span_fraction", "tmd_mass", "tmd_stiffness", "tmd_damping")}


def grouped_arguments(columns: dict) -> dict:
    """:func:`run_force_trains` keywords from flat columns named as its errors name them
    (``length``, ..., ``axle_load``, ``tmd_span_fraction``, ...; the TMD columns may be
    left out); any other key (``points``, ``dt``, ...) passes through. For tables of
    scenarios built column by column (tests, benchmarks).

    Parameters
    ----------
    columns : flat name -> array, plus any other keyword of :func:`run_force_trains`
    """
    rest = {k: v for k, v in columns.items() if not any(k in c for c in COLUMNS.values())}
    out = {"deck": TrainDeck(*(columns[k] for k in COLUMNS["deck"])),
           "trains": Trains(*(columns[k] for k in COLUMNS["trains"]))}
    if "tmd_mass" in columns:
        out["tmds"] = HangingTmds(*(columns[k] for k in COLUMNS["tmds"]))
    return {**out, **rest}


def _validate(deck: TrainDeck, trains: Trains, tmds: HangingTmds, points, free_vibration,
              dt) -> tuple[dict[str, np.ndarray], int, int]:
    """Every input as a checked float array under its argument name; (arrays, n, m)."""
    given = {"length": deck.length, "flexural_rigidity": deck.flexural_rigidity,
             "mass_per_length": deck.mass_per_length, "damping_ratio": deck.damping_ratio,
             "speed": trains.speed, "axle_offset": trains.axle_offset,
             "axle_load": trains.axle_load, "tmd_span_fraction": tmds.span_fraction,
             "tmd_mass": tmds.mass, "tmd_stiffness": tmds.stiffness,
             "tmd_damping": tmds.damping, "free_vibration": free_vibration}
    shapes = _shapes(given)
    out = {key: _array(key, given[key], shape) for key, shape in shapes.items()}
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 1 or pts.size == 0:
        raise ConfigError("points", pts.shape, "must be a non-empty 1-D array of span fractions")
    out["points"] = _array("points", pts, pts.shape)
    _check_values(out)
    if dt is not None:
        dt = np.broadcast_to(np.asarray(dt, dtype=float), (shapes["length"][0],))
        _require("dt", dt, ~np.isnan(dt) & (dt > 0.0), "must be a number > 0 [s] (inf: no bound)")
    return out, shapes["damping_ratio"][1], shapes["tmd_mass"][1]


def _shapes(given: dict) -> dict[str, tuple[int, ...]]:
    """The shape each input must have: B from ``length``, n, A and m from the 2-D ones."""
    length = np.asarray(given["length"], dtype=float)
    if length.ndim != 1 or length.size == 0:
        raise ConfigError("length", length.shape, "must be a non-empty 1-D array (B,)")
    nb = length.shape[0]
    zeta = np.asarray(given["damping_ratio"], dtype=float)
    if zeta.ndim != 2 or zeta.shape[0] != nb or zeta.shape[1] == 0:
        raise ConfigError("damping_ratio", zeta.shape, f"must have shape ({nb}, n), n >= 1")
    offs = np.asarray(given["axle_offset"], dtype=float)
    if offs.ndim != 2 or offs.shape[0] != nb or offs.shape[1] == 0:
        raise ConfigError("axle_offset", offs.shape, f"must have shape ({nb}, A), A >= 1")
    tfrac = np.asarray(given["tmd_span_fraction"], dtype=float)
    if tfrac.ndim != 2 or tfrac.shape[0] != nb:
        raise ConfigError("tmd_span_fraction", tfrac.shape, f"must have shape ({nb}, m)")
    n, na, m = zeta.shape[1], offs.shape[1], tfrac.shape[1]
    per = {"length": (nb,), "flexural_rigidity": (nb,), "mass_per_length": (nb,),
           "damping_ratio": (nb, n), "speed": (nb,), "axle_offset": (nb, na),
           "axle_load": (nb, na)}
    per.update({key: (nb, m) for key in ("tmd_span_fraction", "tmd_mass", "tmd_stiffness",
                                         "tmd_damping")})
    per["free_vibration"] = (nb,)
    return per


def _check_values(out: dict[str, np.ndarray]) -> None:
    """The physical ranges of the checked arrays, and the axles' order."""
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
    for b in range(offs.shape[0]):
        o = offs[b, loaded[b]]
        if np.any(np.diff(o) < 0.0):
            a = int(np.flatnonzero(loaded[b])[np.argmax(np.diff(o) < 0.0) + 1])
            raise ConfigError(f"axle_offset[{b}, {a}]", float(offs[b, a]),
                              "axles must be in order: offsets non-decreasing")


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


class Modes(NamedTuple):
    """Eigen data of each distinct structure u (a sweep's speeds share one), K kept modes.

    Parameters
    ----------
    index : (B,) int, the structure of each scenario
    n_keep : (U,) int, kept eigenvalues (one of each conjugate pair)
    lam : (U, K) complex eigenvalues [1/s]
    gmat : (U, K, n) complex modal-force gains G: q' = lam q + G F
    cols, ncol : (U, K, n), (U, K) int, the non-zero columns of each row of G
    """

    index: np.ndarray
    n_keep: np.ndarray
    lam: np.ndarray
    gmat: np.ndarray
    cols: np.ndarray
    ncol: np.ndarray


class Gains(NamedTuple):
    """Output channels as rows of complex gains on q, per structure (U, rows, K).

    Parameters
    ----------
    disp, rate, acc : (U, P, K) deck displacement [m], velocity [m/s], acceleration
        [m/s^2] at the points (acc: the in-band modes, without the direct force term)
    force : (U, P, n) real direct-force term of the acceleration [1/kg]
    stroke, stroke_rate : (U, m, K) TMD strokes [m] and their rates [m/s]
    tmd : (U, m, K) TMD displacements [m]
    state : (U, 2n + 2m, K) the state [eta, eta', z, z']
    """

    disp: np.ndarray
    rate: np.ndarray
    acc: np.ndarray
    force: np.ndarray
    stroke: np.ndarray
    stroke_rate: np.ndarray
    tmd: np.ndarray
    state: np.ndarray


class Runs(NamedTuple):
    """Each scenario's train and output grid.

    Parameters
    ----------
    length, speed : (B,) span [m], speed [m/s]
    offset, load : (B, A) the loaded axles first, in order [m], [N]
    n_axle : (B,) int, loaded axles
    h : (B,) output step [s]
    n_steps : (B,) int, output steps
    """

    length: np.ndarray
    speed: np.ndarray
    offset: np.ndarray
    load: np.ndarray
    n_axle: np.ndarray
    h: np.ndarray
    n_steps: np.ndarray


class TrainOut(NamedTuple):
    """The kernel's outputs, filled in place.

    Parameters
    ----------
    peaks : (B, 2P + m) per point |disp| then |acc|, then the TMD strokes
    final : (B, 2n + 2m) final states
    record : keep histories
    row0 : (B,) int, each scenario's first history row
    time, disp, acc, tmd, contact : (T,), (T, P), (T, P), (T, m), (T,) histories [s], [m],
        [m/s^2], [m], [m] (the deck under the first axle, 0 off the span)
    """

    peaks: np.ndarray
    final: np.ndarray
    record: bool
    row0: np.ndarray
    time: np.ndarray
    disp: np.ndarray
    acc: np.ndarray
    tmd: np.ndarray
    contact: np.ndarray


class Scratch(NamedTuple):
    """Per-scenario work arrays of the kernel (K kept modes, n deck modes).

    Parameters
    ----------
    q, el, el_h : (K,) complex modal state, exp(lam d) of a partial step and of a full one
    gp, gm : (K, n) complex forcing gains of a full step
    z, rot, rot_h : (n,) complex Z_j and its rotations over a partial and a full step
    omega_f : (n,) forcing frequencies j pi v / L [rad/s]
    axles : (2,) int, the axles lo..hi-1 on the span
    events : (2,) the next entry and exit times [s]
    """

    q: np.ndarray
    el: np.ndarray
    el_h: np.ndarray
    gp: np.ndarray
    gm: np.ndarray
    z: np.ndarray
    rot: np.ndarray
    rot_h: np.ndarray
    omega_f: np.ndarray
    axles: np.ndarray
    events: np.ndarray


@njit(cache=True)
def force_train_kernel(modes, gains, runs, out):
    """Propagate every scenario exactly over its output grid, tracking the peaks.

    Parameters
    ----------
    modes : Modes
    gains : Gains
    runs : Runs
        axles 0..n_axle[b]-1 of ``offset``/``load`` are the loaded ones, in order
    out : TrainOut
        filled in place; with ``record`` the histories also keep the deck displacement
        under the first axle (0 off the span)
    """
    n = modes.gmat.shape[2]
    kmax = modes.lam.shape[1]
    nch = 2 * gains.disp.shape[1] + gains.stroke.shape[1]
    w = Scratch(np.empty(kmax, dtype=np.complex128), np.empty(kmax, dtype=np.complex128),
                np.empty(kmax, dtype=np.complex128), np.empty((kmax, n), dtype=np.complex128),
                np.empty((kmax, n), dtype=np.complex128), np.empty(n, dtype=np.complex128),
                np.empty(n, dtype=np.complex128), np.empty(n, dtype=np.complex128),
                np.empty(n), np.zeros(2, dtype=np.int64), np.zeros(2))
    tr = Trackers(np.zeros(nch), np.zeros((nch, 2)), np.zeros((nch, 2)),
                  np.zeros(nch, dtype=np.int64))
    for b in range(runs.speed.shape[0]):
        u = modes.index[b]
        unit = (gains.disp[u], gains.rate[u], gains.acc[u], gains.force[u], gains.stroke[u],
                gains.stroke_rate[u], gains.tmd[u], gains.state[u])
        _run_train(b, u, modes, unit, runs, out, w, tr)


@njit(**_BORROWING)
def _run_train(b, u, modes, unit, runs, out, w, tr):
    """One scenario's output steps: a full step where no axle enters or leaves (its
    propagator computed once), split at the events otherwise; then the final state."""
    n = modes.gmat.shape[2]
    nk = modes.n_keep[u]
    v = runs.speed[b]
    hb = runs.h[b]
    _full_step_gains(u, v, runs.length[b], hb, nk, modes, w)
    for k in range(nk):
        w.q[k] = 0.0j
    for j in range(n):
        w.z[j] = 0.0j
    nc = modes.ncol[u]
    cu = modes.cols[u]
    tr.peak[:] = 0.0
    tr.count[:] = 0
    tr.prev_s[:] = 0.0
    tr.prev_t[:] = 0.0
    w.axles[0] = 0  # axles lo..hi-1 are on the span
    w.axles[1] = 0
    w.events[0] = runs.offset[b, 0] / v  # next entry and next exit
    w.events[1] = np.inf
    t1 = 0.0
    for s in range(runs.n_steps[b] + 1):
        if s > 0:
            t0 = (s - 1) * hb
            t1 = s * hb
            tc = t0
            if min(w.events[0], w.events[1]) < t1:
                tc = _events(t0, t1, b, u, nk, modes, unit, runs, w, tr)
            on = w.axles[1] > w.axles[0]
            if tc == t0:
                _full_step(nk, n, nc, cu, on, w)
            else:
                _advance(w.q, w.z, nk, n, modes.lam[u], modes.gmat[u], modes.cols[u],
                         modes.ncol[u], w.omega_f, t1 - tc, on, w.el, w.rot)
        _sample(b, s, t1, nk, unit, runs, out, w, tr)
    for c in range(tr.peak.shape[0]):
        out.peaks[b, c] = tr.peak[c]
    g_state = unit[7]
    for i in range(g_state.shape[0]):
        out.final[b, i] = _re(g_state, i, w.q, nk)


@njit(**_BORROWING)
def _full_step_gains(u, v, span, hb, nk, modes, w):
    """Forcing frequencies, and the propagator of a full output step hb with the on-set
    fixed: el_h = exp(lam hb), Z's rotation rot_h and the forcing gains gp, gm."""
    lam, gmat, cols, ncol = modes.lam, modes.gmat, modes.cols, modes.ncol
    for j in range(gmat.shape[2]):
        w.omega_f[j] = (j + 1) * math.pi * v / span
        w.rot_h[j] = complex(math.cos(w.omega_f[j] * hb), math.sin(w.omega_f[j] * hb))
    for k in range(nk):
        w.el_h[k] = np.exp(lam[u, k] * hb)
        for c in range(ncol[u, k]):
            j = cols[u, k, c]
            wp = 1j * w.omega_f[j]
            w.gp[k, j] = 0.5j * gmat[u, k, j] * _eint(lam[u, k], wp, w.el_h[k], w.rot_h[j], hb)
            w.gm[k, j] = 0.5j * gmat[u, k, j] * _eint(lam[u, k], -wp, w.el_h[k],
                                                        w.rot_h[j].conjugate(), hb)


@njit(cache=True, inline="always")
def _full_step(nk, n, nc, cu, on, w):
    """A full output step with no event: q <- el_h q + forcing; Z rotated."""
    q, z = w.q, w.z
    if on:
        for k in range(nk):
            acc = 0.0j
            for c in range(nc[k]):
                j = cu[k, c]
                acc += w.gp[k, j] * z[j] - w.gm[k, j] * z[j].conjugate()
            q[k] = w.el_h[k] * q[k] + acc
        for j in range(n):
            z[j] *= w.rot_h[j]
    else:
        for k in range(nk):
            q[k] *= w.el_h[k]


@njit(**_BORROWING)
def _events(t0, t1, b, u, nk, modes, unit, runs, w, tr):
    """Advance through every axle entry and exit before t1 (exactly, to each event); the
    accelerations are sampled at each event and their parabolas restart there. Returns
    the time reached (the last event)."""
    n = modes.gmat.shape[2]
    v = runs.speed[b]
    span = runs.length[b]
    off = runs.offset[b]
    na = runs.n_axle[b]
    ga, gf = unit[2], unit[3]
    tc = t0
    while min(w.events[0], w.events[1]) < t1:
        tev = min(w.events[0], w.events[1])
        lo, hi = w.axles[0], w.axles[1]
        if tev > tc:
            _advance(w.q, w.z, nk, n, modes.lam[u], modes.gmat[u], modes.cols[u],
                     modes.ncol[u], w.omega_f, tev - tc, hi > lo, w.el, w.rot)
            tc = tev
        if w.events[0] <= w.events[1]:
            hi += 1
        else:
            lo += 1
        w.axles[0] = lo
        w.axles[1] = hi
        _set_z(w.z, n, lo, hi, v, tc, off, runs.load[b], span)
        w.events[0] = off[hi] / v if hi < na else np.inf
        w.events[1] = (off[lo] + span) / v if lo < hi else np.inf
        if tc > t0:
            # the acceleration has a corner here (the modal force's slope jumps): sample
            # it and start a new parabola segment, as the kernel's trackers do at its events
            for p in range(ga.shape[0]):
                acc_p = _re(ga, p, w.q, nk)
                if hi > lo:
                    for j in range(n):
                        acc_p -= gf[p, j] * w.z[j].imag
                _track(2 * p + 1, acc_p, tc, tr.peak, tr.prev_s, tr.prev_t, tr.count)
                tr.count[2 * p + 1] = 0
                _track(2 * p + 1, acc_p, tc, tr.peak, tr.prev_s, tr.prev_t, tr.count)
    return tc


@njit(cache=True, inline="always")
def _sample(b, s, t1, nk, unit, runs, out, w, tr):
    """The outputs at sample s (time t1): peaks tracked, histories recorded."""
    gd, gr, ga, gf, gs, gsr, gt, g_state = unit
    q, z = w.q, w.z
    n = z.shape[0]
    on = w.axles[1] > w.axles[0]
    row = out.row0[b] + s
    for p in range(gd.shape[0]):
        disp = _re(gd, p, q, nk)
        acc_p = _re(ga, p, q, nk)
        if on:
            for j in range(n):
                acc_p -= gf[p, j] * z[j].imag
        _track_smooth(2 * p, disp, _re(gr, p, q, nk), t1, tr.peak, tr.prev_s, tr.prev_t,
                      tr.count)
        _track(2 * p + 1, acc_p, t1, tr.peak, tr.prev_s, tr.prev_t, tr.count)
        if out.record:
            out.disp[row, p] = disp
            out.acc[row, p] = acc_p
    npt = gd.shape[0]
    for i in range(gs.shape[0]):
        _track_smooth(2 * npt + i, _re(gs, i, q, nk), _re(gsr, i, q, nk), t1, tr.peak,
                      tr.prev_s, tr.prev_t, tr.count)
        if out.record:
            out.tmd[row, i] = _re(gt, i, q, nk)
    if out.record:
        out.time[row] = t1
        span = runs.length[b]
        x1 = runs.speed[b] * t1 - runs.offset[b, 0]
        contact = 0.0
        if 0.0 <= x1 <= span:
            for j in range(n):
                contact += math.sin((j + 1) * math.pi * x1 / span) * _re(g_state, j, q, nk)
        out.contact[row] = contact


# ------------------------------------------------------------------------------- interface


def run_force_trains(deck: TrainDeck, trains: Trains, tmds: HangingTmds | None = None, *,
                     points, free_vibration, dt=None, histories: bool = False,
                     max_frequency: float | str | None = None,
                     samples_per_period: float | np.ndarray = SAMPLES_PER_PERIOD) -> dict:
    """Exact response of B decks to trains of moving constant forces.

    Parameters
    ----------
    deck : TrainDeck
        (B,) spans [m], EI [N m^2], mu [kg/m] and (B, n) modal damping ratios in [0, 1)
    trains : Trains
        (B,) speeds [m/s], (B, A) axle offsets [m] and loads [N] (padded with load 0)
    tmds : HangingTmds or None
        (B, m) TMDs hanging from the deck: x/L, [kg], [N/m], [N s/m]; None = no TMD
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
    if tmds is None:
        tmds = HangingTmds.none(np.asarray(deck.length).reshape(-1).shape[0])
    v, n, m = _validate(deck, trains, tmds, points, free_vibration, dt)
    nb = v["length"].shape[0]
    spp = _samples_per_period(samples_per_period, nb)
    a = _deck_modes(v, n)
    band = band_edge(band_setting(max_frequency), a["omega"] / (2.0 * np.pi))
    index, exact, n_keep, lam, gmat, cols, ncol, g, n_band = _structures(
        a, n, m, v["points"], band)
    runs = _runs(v, a, band, n_band, spp, dt)
    out = _outputs(runs.n_steps, v["points"].shape[0], n, m, histories)
    force_train_kernel(Modes(index, n_keep, lam, gmat, cols, ncol),
                       Gains(g["disp"], g["rate"], g["acc"], g["force_acc"], g["stroke"],
                             g["stroke_rate"], g["tmd"], g["state"]), runs, out)
    return _results(out, exact[index], runs, histories)


def _runs(v: dict[str, np.ndarray], a: dict[str, np.ndarray], band: np.ndarray,
          n_band: np.ndarray, spp: np.ndarray, dt) -> Runs:
    """The loaded axles first, in order (padding with load 0 dropped), and each
    scenario's output grid: the whole run in equal steps no longer than the output step."""
    nb = v["length"].shape[0]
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
    return Runs(v["length"], v["speed"], offs, loads, n_axle, t_end / n_steps, n_steps)


def _outputs(n_steps: np.ndarray, npt: int, n: int, m: int, histories: bool) -> TrainOut:
    """The kernel's output arrays (histories: one row per sample of every scenario)."""
    nb = n_steps.shape[0]
    rows = n_steps + 1 if histories else np.zeros(nb, dtype=np.int64)
    row0 = np.concatenate([[0], np.cumsum(rows)[:-1]]).astype(np.int64)
    total = int(rows.sum())
    return TrainOut(np.zeros((nb, 2 * npt + m)), np.zeros((nb, 2 * n + 2 * m)),
                    bool(histories), row0, np.zeros(total), np.zeros((total, npt)),
                    np.zeros((total, npt)), np.zeros((total, m)), np.zeros(total))


def _results(out: TrainOut, ok: np.ndarray, runs: Runs, histories: bool) -> dict:
    """run_force_trains' dict from the filled outputs (NaN where not ``ok``)."""
    peaks, final = out.peaks, out.final
    npt = out.disp.shape[1]
    peaks[~ok] = np.nan
    final[~ok] = np.nan
    result = {
        "deck_disp_max": peaks[:, 0:2 * npt:2], "deck_acc_max": peaks[:, 1:2 * npt:2],
        "tmd_stroke_max": peaks[:, 2 * npt:], "final_state": final, "ok": ok, "dt": runs.h,
    }
    if histories:
        cut = [slice(r, r + k + 1) for r, k in zip(out.row0, runs.n_steps, strict=True)]
        result["time"] = [out.time[c] for c in cut]
        result["deck_disp"] = [out.disp[c] for c in cut]
        result["deck_acc"] = [out.acc[c] for c in cut]
        result["tmd_disp"] = [out.tmd[c] for c in cut]
        result["contact_disp"] = [out.contact[c] for c in cut]
    return result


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


#: the named acceleration band (``output.acceleration_band`` / ``max_frequency``)
EN1990 = "en1990"


def band_setting(value: float | str | None, key: str = "max_frequency") -> float | str | None:
    """A validated band edge of the deck accelerations: None (every mode), ``"en1990"``
    (max(30 Hz, 1.5 f_1, f_3), EN 1990 A2.4.4.2.1(4)P) or a finite number > 0 [Hz].

    Parameters
    ----------
    value : the given setting
    key : the name the error gives (``output.acceleration_band`` from a config)

    Raises
    ------
    ConfigError
        Naming ``key`` and the value, for anything else.
    """
    if value is None or value == EN1990:
        return value
    reason = f"must be null (every mode), '{EN1990}' or a number > 0 [Hz]"
    if isinstance(value, str | bool):
        raise ConfigError(key, value, reason)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigError(key, value, reason) from None
    if not (math.isfinite(number) and number > 0.0):
        raise ConfigError(key, value, reason)
    return number


def band_label(setting: float | str | None) -> str | float:
    """The band as a store or Dataset records it (attrs take no null): ``"every mode"``,
    ``"en1990"`` or the edge [Hz].

    Parameters
    ----------
    setting : a validated :func:`band_setting`
    """
    return "every mode" if setting is None else setting


def band_edge(setting: float | str | None, frequencies: np.ndarray) -> np.ndarray:
    """Band edge [Hz] (B,) of the deck accelerations for a validated
    :func:`band_setting`, given the natural frequencies (B, n) [Hz].

    Parameters
    ----------
    setting : None (every mode: the highest frequency), ``"en1990"`` or a number [Hz]
    frequencies : (B, n) natural frequencies of each scenario's deck [Hz]
    """
    if setting is None:
        return frequencies[:, -1].copy()
    if setting == EN1990:
        return default_band(frequencies[:, 0])
    return np.full(frequencies.shape[0], float(setting))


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
