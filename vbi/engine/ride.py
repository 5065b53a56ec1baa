"""The passive vehicle alone on the road: an exact discrete propagator and its stationary state.

Off the span (the approach before the entry, the ride after the exit) a passive vehicle
is linear and time invariant: with x = [q, q'] (its 2D dofs and rates, vbi.vehicle) and
the road r_a(t) = r(x_a(t)) under each axle, ẋ = A x + B0 r + B1 ṙ, where the contact
element of axle a (stiffness k_a, damping c_a, vehicle point l_a) adds
M^-1 l_a (k_a r_a + c_a ṙ_a) to the accelerations. Shifting z = x - B1 r removes the rate
input, ż = A z + (A B1 + B0) r, and over one step h the road under each axle is held as the
cubic Hermite polynomial of its end values and rates (r, ṙ = v r'): a third-order hold,
exact for a road that is cubic in time over the step (the table's own interpolant when a
step crosses one table cell), error O(h^4) otherwise. The step is then

    x1 = Phi x0 + W0 r0 + W1 ṙ0 + W2 r1 + W3 ṙ1,

with Phi = e^{A h} and the W_i from one augmented matrix exponential (Van Loan 1978), as
Nigam & Jennings (1969) propagate a piecewise-linear load exactly. A step costs a few
small matrix-vector products, whatever the road's wavelengths: the approach and the ride
after the exit are nearly free.

The stationary state (a vehicle that has ridden the road forever) is the sum over the
road's harmonic components of the frequency response, exact for the superposition the
road is generated from (:func:`stationary_state`).
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from scipy.linalg import expm

from vbi.road import ISO8608_BAND, TABLE_CACHE, hermite_in, iso_table_size
from vbi.vehicle import VehicleMatrices

#: Columns of a scenario's road row in the kernel: on (0/1), x0 [m], dx [m], period [m],
#: first index and length of its table in the batch's concatenated tables.
ROAD_FIELDS = 6


@dataclass(frozen=True)
class RideSystem:
    """First-order form of the passive vehicle alone on the road (2D states, A axles).

    Parameters
    ----------
    a : state matrix A (2D, 2D) [1/s, 1/s^2]
    b_disp : weight B0 (2D, A) of each axle's road height r_a [m]
    b_rate : weight B1 (2D, A) of each axle's road rate ṙ_a [m/s]
    """

    a: np.ndarray
    b_disp: np.ndarray
    b_rate: np.ndarray


@dataclass(frozen=True)
class RidePropagator:
    """One exact step of :class:`RideSystem` with a cubic Hermite hold of the road:
    x1 = transition x0 + hold[0] r0 + hold[1] ṙ0 + hold[2] r1 + hold[3] ṙ1.

    Parameters
    ----------
    step : time step h [s]
    transition : e^{A h} (2D, 2D)
    hold : (4, 2D, A) weights of r0 [m], ṙ0 [m/s], r1 [m], ṙ1 [m/s]
    """

    step: float
    transition: np.ndarray  # (2D, 2D)
    hold: np.ndarray  # (4, 2D, A)


def ride_system(matrices: VehicleMatrices) -> RideSystem:
    """The vehicle alone on the road (passive: internal plus contact elements).

    Parameters
    ----------
    matrices : the vehicle's linear form (vbi.vehicle.VehicleMatrices)
    """
    d = matrices.n_dofs
    kk, cc = matrices.rigid_road()
    inv_m = 1.0 / matrices.mass if d else np.zeros(0)
    a = np.zeros((2 * d, 2 * d))
    a[:d, d:] = np.eye(d)
    a[d:, :d] = -inv_m[:, None] * kk
    a[d:, d:] = -inv_m[:, None] * cc
    lm = inv_m[:, None] * matrices.contact.T  # (D, A): M^-1 l_a
    b_disp = np.zeros((2 * d, matrices.contact.shape[0]))
    b_rate = np.zeros_like(b_disp)
    b_disp[d:] = lm * matrices.contact_stiffness
    b_rate[d:] = lm * matrices.contact_damping
    return RideSystem(a, b_disp, b_rate)


def ride_propagator(system: RideSystem, step: float) -> RidePropagator:
    """The exact step of ``system`` over ``step`` [s] with a cubic Hermite road hold.

    Parameters
    ----------
    system : the vehicle alone on the road (:func:`ride_system`)
    step : time step h [s], > 0
    """
    a, b0, b1 = system.a, system.b_disp, system.b_rate
    n, na = b0.shape
    e = a @ b1 + b0  # input of z = x - B1 r
    # Van Loan: expm([[A h, E h, 0, 0, 0], [0, 0, I h, 0, 0], ...]) has the top row
    # [Phi, J0 E, J1 E, J2 E, J3 E], J_p = int_0^h e^{A (h - s)} s^p / p! ds
    size = n + 4 * na
    big = np.zeros((size, size))
    big[:n, :n] = a * step
    big[:n, n:n + na] = e * step
    for p in range(3):
        lo = n + p * na
        big[lo:lo + na, lo + na:lo + 2 * na] = np.eye(na) * step
    top = expm(big)[:n]
    phi = top[:, :n]
    # S_p = int_0^h e^{A (h - s)} (s / h)^p ds E = p! / h^p J_p E
    s_p = [top[:, n + p * na:n + (p + 1) * na] * (math.factorial(p) / step**p)
           for p in range(4)]
    g00 = s_p[0] - 3 * s_p[2] + 2 * s_p[3]  # Hermite basis 1 - 3t^2 + 2t^3
    g10 = s_p[1] - 2 * s_p[2] + s_p[3]  # t - 2t^2 + t^3 (times h r'0)
    g01 = 3 * s_p[2] - 2 * s_p[3]  # 3t^2 - 2t^3
    g11 = -s_p[2] + s_p[3]  # -t^2 + t^3 (times h r'1)
    # back from z to x = z + B1 r at both ends
    hold = np.stack([g00 - phi @ b1, step * g10, g01 + b1, step * g11])
    return RidePropagator(float(step), phi, hold)


def ride_step(prop: RidePropagator, state: np.ndarray, r0: np.ndarray, rate0: np.ndarray,
              r1: np.ndarray, rate1: np.ndarray) -> np.ndarray:
    """The state [q, q'] one step later.

    Parameters
    ----------
    prop : the propagator (:func:`ride_propagator`)
    state : [q, q'] at the start of the step (2D,)
    r0, rate0 : road height [m] and rate v r'(x_a) [m/s] under each axle at the start (A,)
    r1, rate1 : the same at the end of the step (A,)
    """
    h = prop.hold
    return prop.transition @ state + h[0] @ r0 + h[1] @ rate0 + h[2] @ r1 + h[3] @ rate1


def road_under_axles(road, speed: float, offsets: np.ndarray,
                     x_first: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """(r_a [m], ṙ_a = v r'(x_a) [m/s]) under each axle, the first one at ``x_first``.

    Parameters
    ----------
    road : a profile of vbi.road (``evaluate``)
    speed : vehicle speed v [m/s]
    offsets : axle offsets behind the first axle (A,) [m]
    x_first : position(s) of the first axle [m], shape (T,) or scalar
    """
    x = np.asarray(x_first, dtype=float)[..., None] - np.asarray(offsets, dtype=float)
    r, slope = road.evaluate(x)
    return r, speed * slope


def ride(prop: RidePropagator, road, speed: float, offsets: np.ndarray, x_start: float,
         n_steps: int, state: np.ndarray) -> np.ndarray:
    """States [q, q'] (n_steps + 1, 2D) at the step points, the first axle from
    ``x_start`` [m] onwards at ``speed`` [m/s], starting from ``state``.

    Parameters
    ----------
    prop : the propagator of the step (:func:`ride_propagator`)
    road : a profile of vbi.road
    speed : vehicle speed v [m/s]
    offsets : axle offsets behind the first axle (A,) [m]
    x_start : first axle's position at the first step point [m]
    n_steps : number of steps
    state : [q, q'] at the first step point (2D,)
    """
    xs = x_start + speed * prop.step * np.arange(n_steps + 1)
    r, rate = road_under_axles(road, speed, offsets, xs)
    out = np.empty((n_steps + 1, state.size))
    out[0] = state
    for i in range(n_steps):
        out[i + 1] = ride_step(prop, out[i], r[i], rate[i], r[i + 1], rate[i + 1])
    return out


@numba.njit(cache=True)
def ride_table(transition: np.ndarray, hold: np.ndarray, state: np.ndarray,
               road: np.ndarray, values: np.ndarray, slopes: np.ndarray, speed: float,
               offsets: np.ndarray, x_start: float, step: float, n_steps: int) -> np.ndarray:
    """The state [q, q'] after ``n_steps`` exact steps on a tabulated road (numba; the
    compiled form of :func:`ride`, allocation-free inside the loop).

    Parameters
    ----------
    transition, hold : the propagator's arrays (:class:`RidePropagator`)
    state : [q, q'] at the start (2D,)
    road : the road's row (ROAD_FIELDS: on, x0, dx, period, first index, length), e.g. a
        row of :func:`road_tables`
    values, slopes : the tables it points into [m], [1]
    speed : vehicle speed v [m/s]
    offsets : axle offsets behind the first axle (A,) [m]
    x_start : first axle's position at the start [m]
    step : time step h [s] of the propagator
    n_steps : number of steps
    """
    na = offsets.size
    n = state.size
    r0 = np.empty(na)
    d0 = np.empty(na)
    r1 = np.empty(na)
    d1 = np.empty(na)
    x = state.copy()
    y = np.empty(n)
    for a in range(na):
        r0[a], d0[a] = hermite_flat(road, 1, values, slopes, x_start - offsets[a])
        d0[a] *= speed
    for i in range(n_steps):
        xf = x_start + speed * step * (i + 1)
        for a in range(na):
            r1[a], d1[a] = hermite_flat(road, 1, values, slopes, xf - offsets[a])
            d1[a] *= speed
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += transition[j, k] * x[k]
            for a in range(na):
                acc += (hold[0, j, a] * r0[a] + hold[1, j, a] * d0[a] + hold[2, j, a] * r1[a]
                        + hold[3, j, a] * d1[a])
            y[j] = acc
        x, y = y, x
        for a in range(na):
            r0[a], d0[a] = r1[a], d1[a]
    return x


@numba.njit(cache=True, inline="always")
def hermite_flat(row: np.ndarray, at: int, values: np.ndarray, slopes: np.ndarray,
                 x: float) -> tuple[float, float]:
    """(r [m], r' [1]) at x [m] from a table stored in a batch's concatenated tables (numba).

    Parameters
    ----------
    row : a scenario's flat parameter row
    at : where its table's x0, dx, period, first index, length start in ``row``
    values, slopes : every table of the batch end to end [m], [1]
    x : position along the road [m]
    """
    return hermite_in(row[at], row[at + 1], row[at + 2], int(row[at + 3]), int(row[at + 4]),
                      values, slopes, x)


class _TablePool:
    """The distinct road tables a process rides, end to end in two arrays it keeps.

    A batch's kernel reads its tables from one pair of arrays; concatenating every table
    of every batch anew (0.75 MB per road of the default band and resolution; 1 MB before
    2026-12-24) cost more than the stationary starts.
    Each table is copied in once, the first time a batch rides it; when the pool would
    outgrow ``limit`` points it keeps only the tables of the batch asking. Arrays already
    handed out are never written where they hold a table, so a kernel running in another
    thread keeps reading valid data.
    """

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.values = np.zeros(0)
        self.slopes = np.zeros(0)
        self.where: dict[int, tuple[int, object]] = {}  # id(table) -> (start, table)
        self.used = 0
        self.lock = threading.Lock()

    def place(self, tables: dict[int, object]) -> dict[int, int]:
        """Start index of each table (keyed by id) in :attr:`values` / :attr:`slopes`."""
        with self.lock:
            missing = [key for key in tables if key not in self.where]
            need = sum(tables[key].values.size for key in missing)
            if self.used + need > self.values.size:
                self._compact(tables, need)
            for key in missing:
                table = tables[key]
                size = table.values.size
                self.values[self.used:self.used + size] = table.values
                self.slopes[self.used:self.used + size] = table.slopes
                self.where[key] = (self.used, table)  # the reference keeps the id unique
                self.used += size
            return {key: self.where[key][0] for key in tables}

    def _compact(self, tables: dict[int, object], need: int) -> None:
        """New arrays with room for ``need`` more points (doubling up to the limit): every
        table kept while they fit in the limit, else only those of ``tables``."""
        keep = {k: v for k, v in self.where.items()
                if k in tables or self.used + need <= self.limit}
        live = sum(table.values.size for _, table in keep.values())
        capacity = max(live + need, min(self.limit, 2 * (live + need)))
        values, slopes = np.zeros(capacity), np.zeros(capacity)
        self.where, self.used = {}, 0
        for key, (start, table) in keep.items():
            size = table.values.size
            values[self.used:self.used + size] = self.values[start:start + size]
            slopes[self.used:self.used + size] = self.slopes[start:start + size]
            self.where[key] = (self.used, table)
            self.used += size
        self.values, self.slopes = values, slopes


#: the tables of this process (vbi.road.TABLE_CACHE roads of the default band and
#: resolution before it keeps only a batch's: fewer at a finer road.points_per_wavelength)
_TABLES = _TablePool(limit=TABLE_CACHE * iso_table_size(ISO8608_BAND[1]))


def road_tables(roads: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kernel inputs of a batch's roads: rows (B, ROAD_FIELDS) and the tables end to end
    (values [m], slopes [1], the process's pool of tables); a smooth road's row is all
    zeros.

    Parameters
    ----------
    roads : each scenario's profile (vbi.road)
    """
    rows = np.zeros((len(roads), ROAD_FIELDS))
    distinct = {road: None for road in roads if road.kind != "smooth"}
    for road in distinct:  # once per road: a batch may hold more roads than vbi.road caches
        distinct[road] = road.periodic_table()
    ridden = {b: distinct[road] for b, road in enumerate(roads) if road.kind != "smooth"}
    if not ridden:
        return rows, np.zeros(2), np.zeros(2)
    start = _TABLES.place({id(table): table for table in ridden.values()})
    for b, table in ridden.items():
        rows[b] = (1.0, table.x0, table.dx, table.period, start[id(table)], table.values.size)
    return rows, _TABLES.values, _TABLES.slopes


#: the vehicle's ride system and its eigenbasis by its matrices: a sweep shares a vehicle
_EIGEN: dict[bytes, tuple] = {}
_EIGEN_CACHE = 1024
#: the same by the matrices object (id, with the object): no key to build per scenario
_EIGEN_OF: dict[int, tuple] = {}


def ride_eigen(matrices: VehicleMatrices) -> tuple[RideSystem, np.ndarray, np.ndarray,
                                                    np.ndarray, np.ndarray]:
    """(system, eigenvalues, eigenvectors, B0 and B1 in the eigenbasis) of the vehicle alone
    on the road (:func:`ride_system`), cached per process by the matrices' values.

    Parameters
    ----------
    matrices : the vehicle's linear form (vbi.vehicle.VehicleMatrices)
    """
    alive = _EIGEN_OF.get(id(matrices))
    if alive is not None and alive[0] is matrices:  # a sweep's vehicles share one object
        return alive[1]
    parts = (matrices.mass, matrices.stiffness, matrices.damping, matrices.contact_stiffness,
             matrices.contact_damping, matrices.contact)
    key = repr([a.shape for a in parts]).encode() + b"".join(
        np.ascontiguousarray(a, dtype=float).tobytes() for a in parts)
    hit = _EIGEN.get(key)
    if hit is None:
        system = ride_system(matrices)
        lam, vec = np.linalg.eig(system.a)
        hit = (system, lam, vec, np.linalg.solve(vec, system.b_disp),
               np.linalg.solve(vec, system.b_rate))
        if len(_EIGEN) >= _EIGEN_CACHE:
            _EIGEN.clear()
        _EIGEN[key] = hit
    if len(_EIGEN_OF) >= _EIGEN_CACHE:
        _EIGEN_OF.clear()
    _EIGEN_OF[id(matrices)] = (matrices, hit)  # the object kept: its id is not reused
    return hit


@functools.lru_cache(maxsize=TABLE_CACHE)
def _complex_components(road) -> tuple[np.ndarray, np.ndarray, bool]:
    """(n [cycle/m], A e^{i phase} [m], whether n is evenly spaced) of a road's harmonics."""
    n, amplitude, phase = road.harmonics()
    even = n.size > 2 and bool(np.allclose(np.diff(n), n[1] - n[0], rtol=1e-12, atol=0.0))
    return np.ascontiguousarray(n), amplitude * np.exp(1j * phase), even


def stationary_state(matrices: VehicleMatrices, offsets: np.ndarray, road, speed: float,
                     x_first: float) -> np.ndarray:
    """State [q, q'] (2D,) of the passive vehicle that has ridden ``road`` forever, when
    its first axle is at ``x_first`` [m]: the frequency response summed over the road's
    harmonic components (exact for the superposition; zero on a smooth road).

    Parameters
    ----------
    matrices : the vehicle's linear form (vbi.vehicle.VehicleMatrices)
    offsets : axle offsets behind the first axle (A,) [m]
    road : a profile of vbi.road (``harmonics``)
    speed : vehicle speed v [m/s]
    x_first : position of the first axle [m]
    """
    return stationary_states([matrices], [offsets], [road], [speed], [x_first])[0]


def stationary_states(matrices: Sequence[VehicleMatrices], offsets: Sequence[np.ndarray],
                      roads: Sequence, speeds: Sequence[float],
                      x_first: Sequence[float]) -> np.ndarray:
    """:func:`stationary_state` of a batch (B, 2D), the same numbers one by one.

    The frequency response of each component depends on the vehicle, its speed and the
    component's wavenumber, not on the road's phases, so it is computed once per
    (vehicle, speed, position, wavenumbers) and shared by the seeds of a speed; each road's
    components are read once per batch (a batch may hold more roads than vbi.road caches).

    Parameters
    ----------
    matrices, offsets, roads, speeds, x_first : per scenario, as :func:`stationary_state`
    """
    nb = len(roads)
    d = matrices[0].n_dofs if nb else 0
    out = np.zeros((nb, 2 * d))
    if d == 0:
        return out
    components: dict = {}
    # each distinct road's components once, stacked per wavenumber grid (a row per road):
    # the groups read their seeds' rows there instead of each copying them
    row_of: dict = {}
    by_grid: dict = {}
    groups: dict[tuple, list[int]] = {}
    for b, road in enumerate(roads):
        if road not in components:
            components[road] = _complex_components(road)
            n, u, even = components[road]
            if n.size:
                rows = by_grid.setdefault(_grid_key(n, even), [])
                row_of[road] = len(rows)
                rows.append(u)
        n, _, even = components[road]
        if n.size == 0:
            continue
        key = (id(ride_eigen(matrices[b])[0]), np.asarray(offsets[b], dtype=float).tobytes(),
               float(speeds[b]), float(x_first[b]), _grid_key(n, even))
        groups.setdefault(key, []).append(b)
    stacked = {grid: np.array(rows) for grid, rows in by_grid.items()}
    # the groups on one grid that sum the same roads (a Monte Carlo batch's speeds) in one
    # pass over the roads' components, which their sums would otherwise each stream
    passes: dict[tuple, list[list[int]]] = {}
    rows_of: dict[tuple, np.ndarray] = {}
    for key, members in groups.items():
        rows = np.array([row_of[roads[b]] for b in members], dtype=np.int64)
        shape = (ride_eigen(matrices[members[0]])[1].size, np.size(offsets[members[0]]))
        at = (key[-1], rows.tobytes(), shape)  # a pass stacks its vehicles' arrays
        rows_of.setdefault(at, rows)
        passes.setdefault(at, []).append(members)
    for at, part in passes.items():
        first = [members[0] for members in part]
        eigen = [ride_eigen(matrices[b]) for b in first]  # (system, lam, vec, W0, W1)
        n, _, even = components[roads[first[0]]]
        x_axles = np.array([float(x_first[b]) - np.asarray(offsets[b], dtype=float)
                            for b in first])
        modal = _stationary_sums(n, even, np.array([float(speeds[b]) for b in first]),
                                 x_axles, np.array([e[3] for e in eigen]),
                                 np.array([e[4] for e in eigen]), np.array([e[1] for e in eigen]),
                                 stacked[at[0]], rows_of[at])
        for members, e, sums in zip(part, eigen, modal, strict=True):
            out[members] = _to_states(e[2], sums)
    return out


def _grid_key(n: np.ndarray, even: bool):
    """A hashable key of a wavenumber grid (its size and ends when evenly spaced)."""
    return (n.size, float(n[0]), float(n[-1])) if even else n.tobytes()


#: components between exact re-anchorings of the phase recurrence of _stationary_sums
_ANCHOR = 64
#: roads of one grid from which _stationary_sums steps their sums side by side
_SIDE_BY_SIDE = 8


@numba.njit(cache=True)
def _stationary_sums(n: np.ndarray, even: bool, speeds: np.ndarray, x_axles: np.ndarray,
                     w_disp: np.ndarray, w_rate: np.ndarray, lam: np.ndarray,
                     components: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(G, S, 2D) sum_k (i w_k - lam)^-1 sum_a (W0 + i w_k W1) e^{2 pi i n_k x_a} u_sk in
    the eigenbasis, for G vehicles (speeds, positions) and S roads u on one wavenumber grid
    (numba): each component's response is computed once for all the roads, and each (vehicle,
    road)'s sum runs in k order (two partial sums), so its numbers depend on neither the
    other roads nor the other vehicles; the roads' sums are stepped side by side from
    _SIDE_BY_SIDE roads on (0.75 of the time of one road after another at 64), and each block
    of the roads' components is read once for all G vehicles (a Monte Carlo batch's speeds:
    the components of 64 roads, 6 MB, no longer streamed once per speed).

    Parameters
    ----------
    n : the roads' wavenumbers (K,) [cycle/m]
    even : n evenly spaced: the phase factors e^{2 pi i n_k x} by recurrence (re-anchored
        every _ANCHOR components) instead of a cosine and a sine each
    speeds : vehicle speed v (G,) [m/s]
    x_axles : the axles' positions (G, A) [m]
    w_disp, w_rate : B0 and B1 in the eigenbasis (G, 2D, A)
    lam : eigenvalues of A (G, 2D) [1/s]
    components : (R, K) roads' A e^{i phase} [m], a row each
    rows : (S,) the S roads' rows in ``components``
    """
    nv, d2 = lam.shape
    na = x_axles.shape[1]
    ns = rows.size
    # re, im of the even and of the odd k, the roads side by side: each road's sums are
    # its own, in k order, and the loops over the roads vectorise
    sums = np.zeros((nv, d2, 4, ns))
    # per block of _ANCHOR components: their frequencies, the axles' phase factors and the
    # responses, in loops over k that LLVM vectorises (a vehicle's factors its own: an axle
    # at zero keeps its initial ones), and the roads' components with the road index last
    omega = np.empty(_ANCHOR)
    f_re = np.ones((nv, na, _ANCHOR))
    f_im = np.zeros((nv, na, _ANCHOR))
    t_re = np.empty((d2, _ANCHOR))
    t_im = np.empty((d2, _ANCHOR))
    u_re = np.empty((_ANCHOR, ns))
    u_im = np.empty((_ANCHOR, ns))
    dn = n[1] - n[0] if even else 0.0
    for k0 in range(0, n.size, _ANCHOR):
        m = min(n.size - k0, _ANCHOR)
        if ns >= _SIDE_BY_SIDE:
            for s in range(ns):
                r = rows[s]
                for i in range(m):
                    u_re[i, s] = components[r, k0 + i].real
                    u_im[i, s] = components[r, k0 + i].imag
        for g in range(nv):
            _block_responses(k0, m, (n, even, dn, speeds[g]),
                             (x_axles[g], w_disp[g], w_rate[g], lam[g]),
                             (omega, f_re[g], f_im[g], t_re, t_im))
            if ns < _SIDE_BY_SIDE:
                for s in range(ns):
                    _road_sums(m, t_re, t_im, components[rows[s], k0:k0 + m], sums[g, :, :, s])
                continue
            for j in range(d2):
                _block_sums(m, t_re[j], t_im[j], u_re, u_im, sums[g, j])
    out = np.empty((nv, ns, d2), dtype=np.complex128)
    for g in range(nv):
        for s in range(ns):
            for j in range(d2):
                out[g, s, j] = complex(sums[g, j, 0, s] + sums[g, j, 2, s],
                                       sums[g, j, 1, s] + sums[g, j, 3, s])
    return out


@numba.njit(cache=True, inline="always")
def _road_sums(m, t_re, t_im, u, sums):
    """:func:`_block_sums` of one road (its m components u), its sums (D2, 4) in
    registers: the same numbers."""
    for j in range(t_re.shape[0]):
        re0, im0, re1, im1 = sums[j, 0], sums[j, 1], sums[j, 2], sums[j, 3]
        for i in range(0, m - 1, 2):
            re0 += t_re[j, i] * u[i].real - t_im[j, i] * u[i].imag
            im0 += t_re[j, i] * u[i].imag + t_im[j, i] * u[i].real
            re1 += t_re[j, i + 1] * u[i + 1].real - t_im[j, i + 1] * u[i + 1].imag
            im1 += t_re[j, i + 1] * u[i + 1].imag + t_im[j, i + 1] * u[i + 1].real
        if m % 2:
            re0 += t_re[j, m - 1] * u[m - 1].real - t_im[j, m - 1] * u[m - 1].imag
            im0 += t_re[j, m - 1] * u[m - 1].imag + t_im[j, m - 1] * u[m - 1].real
        sums[j, 0], sums[j, 1], sums[j, 2], sums[j, 3] = re0, im0, re1, im1


@numba.njit(cache=True, inline="always")
def _block_sums(m, t_re, t_im, u_re, u_im, sums):
    """Add one block's m components to one eigencomponent's sums (4, S) of
    :func:`_stationary_sums`: the even k (the block starts at an even k) to rows 0, 1
    (re, im), the odd to rows 2, 3, each road's in k order."""
    re0, im0, re1, im1 = sums[0], sums[1], sums[2], sums[3]
    ns = re0.size
    for i in range(0, m - 1, 2):
        tr0, ti0, tr1, ti1 = t_re[i], t_im[i], t_re[i + 1], t_im[i + 1]
        for s in range(ns):
            re0[s] += tr0 * u_re[i, s] - ti0 * u_im[i, s]
            im0[s] += tr0 * u_im[i, s] + ti0 * u_re[i, s]
            re1[s] += tr1 * u_re[i + 1, s] - ti1 * u_im[i + 1, s]
            im1[s] += tr1 * u_im[i + 1, s] + ti1 * u_re[i + 1, s]
    if m % 2:
        tr0, ti0 = t_re[m - 1], t_im[m - 1]
        for s in range(ns):
            re0[s] += tr0 * u_re[m - 1, s] - ti0 * u_im[m - 1, s]
            im0[s] += tr0 * u_im[m - 1, s] + ti0 * u_re[m - 1, s]


@numba.njit(cache=True, inline="always")
def _block_responses(k0, m, grid, vehicle, work):
    """The responses (t_re, t_im)[j, i] of the components k0 + i, i < m, of one block of
    :func:`_stationary_sums` (their phase factors re-anchored at the block's start); grid
    (n, even, dn, speed), vehicle (x_axles, w_disp, w_rate, lam), work (omega, f_re, f_im,
    t_re, t_im) as there."""
    n, even, dn, speed = grid
    x_axles, w_disp, w_rate, lam = vehicle
    omega, f_re, f_im, t_re, t_im = work
    na = x_axles.size
    for i in range(m):
        omega[i] = 2.0 * math.pi * n[k0 + i] * speed
    for a in range(na):
        if x_axles[a] == 0.0:
            continue  # the factor is 1
        theta = 2.0 * math.pi * dn * x_axles[a]
        rot_re, rot_im = math.cos(theta), math.sin(theta)
        for i in range(m):
            if not even or i == 0:
                theta = 2.0 * math.pi * n[k0 + i] * x_axles[a]
                f_re[a, i], f_im[a, i] = math.cos(theta), math.sin(theta)
            else:
                f_re[a, i] = f_re[a, i - 1] * rot_re - f_im[a, i - 1] * rot_im
                f_im[a, i] = f_re[a, i - 1] * rot_im + f_im[a, i - 1] * rot_re
    for j in range(lam.size):
        # acc / (i omega - lam), acc = sum_a (W0 + i omega W1) f_a, in real parts
        lam_re, lam_im = lam[j].real, lam[j].imag
        for i in range(m):
            acc_re = 0.0
            acc_im = 0.0
            for a in range(na):
                c_re = w_disp[j, a].real - omega[i] * w_rate[j, a].imag
                c_im = w_disp[j, a].imag + omega[i] * w_rate[j, a].real
                acc_re += c_re * f_re[a, i] - c_im * f_im[a, i]
                acc_im += c_re * f_im[a, i] + c_im * f_re[a, i]
            re = -lam_re
            im = omega[i] - lam_im
            scale = 1.0 / (re * re + im * im)
            d_re = re * scale
            d_im = -im * scale
            t_re[j, i] = acc_re * d_re - acc_im * d_im
            t_im[j, i] = acc_re * d_im + acc_im * d_re


@numba.njit(cache=True)
def _to_states(vec: np.ndarray, modal: np.ndarray) -> np.ndarray:
    """Re(vec @ modal[s]) for each row s (S, 2D), in a fixed order (numpy's matrix products
    take other kernels, with other roundings, for other numbers of rows)."""
    out = np.zeros((modal.shape[0], vec.shape[0]))
    for s in range(modal.shape[0]):
        for i in range(vec.shape[0]):
            acc = 0.0
            for j in range(vec.shape[1]):
                acc += vec[i, j].real * modal[s, j].real - vec[i, j].imag * modal[s, j].imag
            out[s, i] = acc
    return out
