"""Compiled inner loop: classical RK4 over a batch of scenarios that share a structure.

Everything here is numba ``njit``. :mod:`vbi.engine.assemble` builds the batch's arrays
(named tuples :class:`Deck`, :class:`Car`, ...); ``integrate_batch`` packs each scenario's
parameters once into one flat row (offsets in :class:`Layout`'s ``row``) and hands the
stage functions a :class:`Model` (layout, row, integer structure, fuzzy table), so that
a right-hand side evaluation reads one small array and takes no references (the stage
functions are compiled without numba's reference counting, see ``_BORROWING``). The vehicle is generic (vbi.vehicle): D degrees of
freedom with a diagonal mass, internal stiffness and damping, and per axle a contact
element joining the vehicle point l_a . q to the deck under the axle while that axle is on
the span (to the rigid road before and after). One call integrates a whole batch, scenario
after scenario, each with its own steps: the crossing is split at the sorted entry and exit
times of the axles into segments of a whole number of steps each, so every discontinuity
of the forcing falls on a step boundary and RK4 keeps its order. After the last exit the
deck and TMDs are propagated exactly in their eigenbasis (``_free_exact``, inputs from
:mod:`vbi.engine.free`; RK4 kept where the eigenbasis is ill-conditioned) while the vehicle
rides the rigid road (its exact propagator if passive, RK4 sub-steps otherwise). On a rough
road an active controller first rides ``road.approach`` the same way (RK4 sub-steps of the
vehicle alone, ``Steps.n_approach``) so that it enters in its own response. Peaks are
accumulated during the run and refined between samples (cubic Hermite for displacements,
three-point parabola otherwise), so a sampled peak does not under-read the signal's peak.

State layout per scenario (:class:`Layout`): [eta(n), eta'(n), q(D), q'(D), z(m), z'(m),
u_a(S)] with S suspensions (one actuator state each); for the quarter car (D = S = 1) this
is the first wave's [eta, eta', y, y', z, z', u_a].

Where the vehicle meets what it rides on is one function, :func:`axle_contact` (the deck
under each axle on the span, the rigid road before and after).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from vbi.control import PD as PD_LAW
from vbi.control import Fuzzy, Skyhook, code
from vbi.control.base import ROW_LIMIT, ROW_SIGNAL, ROW_SIZE, ROW_TAU
from vbi.engine.ride import ROAD_FIELDS, hermite_flat

# controller kinds: a law's code is its place in the registry vbi.control.LAWS
PASSIVE, SKYHOOK, PD, FUZZY = (code(kind) for kind in ("passive", "skyhook", "pd", "fuzzy"))
# controller parameter columns: the shared ones, then each law's own (its ROW)
C_LIMIT, C_TAU, C_SIGNAL, N_CTRL = ROW_LIMIT, ROW_TAU, ROW_SIGNAL, ROW_SIZE
SKY_DAMPING = Skyhook.column("sky_damping")
PD_KP, PD_KD = PD_LAW.column("kp"), PD_LAW.column("kd")
# the fuzzy input scales travel as their reciprocals: multiplications in the loop
FZ_INV_ERROR, FZ_INV_RATE, FZ_FORCE_SCALE = (
    Fuzzy.column(n) for n in ("inverse_error_scale", "inverse_rate_scale", "force_scale"))
# history channels
H_MID_DISP, H_MID_ACC, H_BODY_DISP, H_BODY_ACC, H_CONTACT, H_FORCE = range(6)
N_HIST = 6
# the fuzzy law's body-acceleration and force peaks: scan points per step, golden-section
# iterations, and how near the running peak a local max must be to be searched
DENSE_SCAN = 2
DENSE_ITERATIONS = 14
DENSE_FRACTION = 0.95
# The stage functions allocate nothing and only borrow arrays that integrate_batch owns, so
# they are compiled without numba's reference counting: with it, every array taken out of
# a named tuple (Model, Trackers, ...) costs an atomic incref/decref pair per call, which
# was most of a stage's time (measured: _vehicle made 24 such calls per evaluation).
_BORROWING = {"cache": True, "_nrt": False}


class RowOffsets(NamedTuple):
    """Where each per-scenario parameter starts in the scenario's flat row (``_pack_rows``).

    The fields are those of :class:`Deck` and :class:`Car` (flattened row-major) and the
    controller's parameter row ``ctrl`` (N_CTRL columns); ``size`` is the row's length.
    The kernel reads one flat row per scenario: a namedtuple of arrays costs a reference
    count per field access in compiled code, which was most of a stage's time.

    Parameters
    ----------
    inv_n, cm, km, beta, phi_pts, phi_t, mt, kt, ct : int
        where each :class:`Deck` field starts in the row [index]
    speed, inv_mass, k_int, c_int, kc, cc, contact, load, offset, upper, lower : int
        where each :class:`Car` field starts in the row [index]
    ctrl : int
        where the controller's parameter row (C_* columns) starts [index]
    road : int
        where the road's table description starts: on (0/1), x0 [m], dx [m], period [m],
        first index and length in the batch's road arrays [index]
    start : int
        where the vehicle's initial state [q, q'] starts (its stationary state on a rough
        road, zero on a smooth one) [index]
    size : int
        the row's length
    """

    inv_n: int
    cm: int
    km: int
    beta: int
    phi_pts: int
    phi_t: int
    mt: int
    kt: int
    ct: int
    speed: int
    inv_mass: int
    k_int: int
    c_int: int
    kc: int
    cc: int
    contact: int
    load: int
    offset: int
    upper: int
    lower: int
    ctrl: int
    road: int
    start: int
    size: int


class IntOffsets(NamedTuple):
    """The vehicle's integer structure in one int64 array: each suspension's axle, whether
    its lower end is the contact (0/1), each body's (bounce, pitch) dofs (-1 = no pitch).

    Parameters
    ----------
    susp_axle, lower_is_contact, body_dofs : int
        where each block starts [index]
    size : int
        the array's length
    """

    susp_axle: int
    lower_is_contact: int
    body_dofs: int
    size: int


class WorkOffsets(NamedTuple):
    """The per-evaluation scratch of the right-hand side in one float array: the deck
    displacement and velocity under each axle, the contact forces on the deck, the
    suspension strokes and their rates, the actuator forces.

    Parameters
    ----------
    deck_disp, deck_vel, contact_force, stroke, stroke_rate, actuator : int
        where each block starts [index]
    size : int
        the array's length
    """

    deck_disp: int
    deck_vel: int
    contact_force: int
    stroke: int
    stroke_rate: int
    actuator: int
    size: int


class Layout(NamedTuple):
    """Sizes, state offsets, peak-channel offsets and flat-array offsets of one batch
    structure.

    Parameters
    ----------
    n, m, d, a, s, p, nbody : int
        deck modes, TMDs, vehicle dofs, axles, suspensions, output points, bodies
    q, qd, z, zd, ua, size : int
        state offsets of q, q', z, z', the actuator states; the state's size [index]
    c_disp, c_acc, c_body, c_stroke, c_force, c_tmd, n_channels : int
        first peak channel of each group; the channel count [index]
    h_bounce, h_bounce_acc, h_contact, h_force, n_hist_vehicle : int
        first vehicle history column of each group; their count [index]
    row, ints, work : RowOffsets, IntOffsets, WorkOffsets
        offsets in the flat parameter row, integer structure and scratch
    """

    n: int  # deck modes
    m: int  # TMDs
    d: int  # vehicle dofs
    a: int  # axles
    s: int  # suspensions (= actuators)
    p: int  # deck output points
    nbody: int
    q: int  # state offset of q (then q' at qd)
    qd: int
    z: int  # state offset of z (then z' at zd)
    zd: int
    ua: int  # state offset of the actuator states
    size: int  # state size
    c_disp: int  # peak channels: deck point displacements (p), accelerations (p) after
    c_acc: int
    c_body: int  # 4 per body: bounce, bounce acc, pitch, pitch acc
    c_stroke: int  # s suspension strokes
    c_force: int  # s actuator forces
    c_tmd: int  # m TMD strokes
    n_channels: int
    h_bounce: int  # vehicle history columns: each body's bounce (nbody), its acceleration
    h_bounce_acc: int
    h_contact: int  # the ground under each axle (a)
    h_force: int  # each actuator's force (s)
    n_hist_vehicle: int
    row: RowOffsets
    ints: IntOffsets
    work: WorkOffsets


def _offsets(sizes: tuple[tuple[str, int], ...]) -> dict[str, int]:
    """Running offsets of named blocks laid end to end, and their total as ``size``."""
    out, at = {}, 0
    for name, size in sizes:
        out[name] = at
        at += size
    out["size"] = at
    return out


def layout(n: int, m: int, d: int, a: int, s: int, p: int, nbody: int) -> Layout:
    """The :class:`Layout` of a structure.

    Parameters
    ----------
    n, m : int
        Deck modes and TMDs.
    d, a, s : int
        Vehicle degrees of freedom, axles and suspensions.
    p : int
        Deck output points.
    nbody : int
        Rigid bodies of the vehicle.
    """
    q = 2 * n
    z = q + 2 * d
    ua = z + 2 * m
    c_body = 2 * p
    c_stroke = c_body + 4 * nbody
    c_force = c_stroke + s
    c_tmd = c_force + s
    row = RowOffsets(**_offsets((
        ("inv_n", n), ("cm", n), ("km", n), ("beta", 1), ("phi_pts", p * n), ("phi_t", m * n),
        ("mt", m), ("kt", m), ("ct", m), ("speed", 1), ("inv_mass", d), ("k_int", d * d),
        ("c_int", d * d), ("kc", a), ("cc", a), ("contact", a * d), ("load", a), ("offset", a),
        ("upper", s * d), ("lower", s * d), ("ctrl", N_CTRL), ("road", ROAD_FIELDS),
        ("start", 2 * d))))
    ints = IntOffsets(**_offsets((("susp_axle", s), ("lower_is_contact", s),
                                  ("body_dofs", 2 * nbody))))
    work = WorkOffsets(**_offsets((("deck_disp", a), ("deck_vel", a), ("contact_force", a),
                                   ("stroke", s), ("stroke_rate", s), ("actuator", s))))
    return Layout(n, m, d, a, s, p, nbody, q, q + d, z, z + m, ua, ua + s, 0, p, c_body,
                  c_stroke, c_force, c_tmd, c_tmd + m, 0, nbody, 2 * nbody, 2 * nbody + a,
                  2 * nbody + a + s, row, ints, work)


class Deck(NamedTuple):
    """Per-scenario deck and TMD arrays (leading dim B).

    Parameters
    ----------
    inv_n, cm, km : ndarray
        (B, n) 1 / modal mass [1/kg], modal damping [N s/m], modal stiffness [N/m]
    beta : ndarray
        (B,) pi / L [1/m]
    phi_pts, phi_t : ndarray
        (B, p, n), (B, m, n) mode shapes at the output points and the TMDs [1]
    mt, kt, ct : ndarray
        (B, m) TMD mass [kg], stiffness [N/m], damping [N s/m]
    """

    inv_n: np.ndarray  # (B, n) 1 / modal mass
    cm: np.ndarray  # (B, n) modal damping [N s/m]
    km: np.ndarray  # (B, n) modal stiffness [N/m]
    beta: np.ndarray  # (B,) pi / L
    phi_pts: np.ndarray  # (B, p, n) mode shapes at the output points
    phi_t: np.ndarray  # (B, m, n) mode shapes at the TMDs
    mt: np.ndarray  # (B, m)
    kt: np.ndarray
    ct: np.ndarray


class Car(NamedTuple):
    """Per-scenario vehicle arrays (leading dim B); see vbi.vehicle.VehicleMatrices.

    Parameters
    ----------
    speed : ndarray
        (B,) [m/s]
    inv_mass, k_int, c_int : ndarray
        (B, d) 1 / mass [1/kg], (B, d, d) internal stiffness [N/m] and damping [N s/m]
    kc, cc : ndarray
        (B, a) contact stiffness [N/m] (0: a moving force) and damping [N s/m]
    contact : ndarray
        (B, a, d) the vehicle point over each axle [1]
    load, offset : ndarray
        (B, a) static loads [N], offsets behind the first axle [m]
    upper, lower : ndarray
        (B, s, d) each suspension's body point and wheel (zero row if it ends on the contact) [1]
    susp_axle, lower_is_contact, body_dofs : ndarray
        (s,) int, (s,) bool, (nbody, 2) int (-1 = no pitch): the vehicle's structure
    road : ndarray
        (B, ROAD_FIELDS) each scenario's road row (vbi.engine.ride.road_tables; 0: smooth)
    start : ndarray
        (B, 2d) the vehicle's initial [q, q'] (its stationary state on a rough road) [m, m/s]
    road_values, road_slopes : ndarray
        the batch's road tables end to end: r [m] and r' [1]
    """

    speed: np.ndarray  # (B,)
    inv_mass: np.ndarray  # (B, d)
    k_int: np.ndarray  # (B, d, d)
    c_int: np.ndarray  # (B, d, d)
    kc: np.ndarray  # (B, a) contact stiffness (0: a moving force)
    cc: np.ndarray  # (B, a)
    contact: np.ndarray  # (B, a, d)
    load: np.ndarray  # (B, a) static loads [N]
    offset: np.ndarray  # (B, a) [m]
    upper: np.ndarray  # (B, s, d) body point of each suspension
    lower: np.ndarray  # (B, s, d) its wheel (zero row if it ends on the contact)
    susp_axle: np.ndarray  # (s,) int
    lower_is_contact: np.ndarray  # (s,) bool
    body_dofs: np.ndarray  # (nbody, 2) int, -1 = no pitch
    road: np.ndarray  # (B, ROAD_FIELDS) each scenario's road table (on = 0: smooth)
    start: np.ndarray  # (B, 2d) initial vehicle state [q, q']
    road_values: np.ndarray  # every road table of the batch end to end: r [m]
    road_slopes: np.ndarray  # and r' [1]


class Control(NamedTuple):
    """The batch's controller: its kind, each scenario's parameter row, the fuzzy table.

    Parameters
    ----------
    kind : int
        PASSIVE, SKYHOOK, PD or FUZZY
    params : ndarray
        (B, N_CTRL) parameter rows (C_* columns)
    table : ndarray
        the fuzzy surface (read-only)
    """

    kind: int
    params: np.ndarray  # (B, N_CTRL)
    table: np.ndarray  # fuzzy surface (read-only)


class Steps(NamedTuple):
    """Crossing segments between the sorted axle events, then the free phase.

    Parameters
    ----------
    seg_t0, seg_dt : ndarray
        (B, G) start and step of each segment [s]
    seg_n : ndarray
        (B, G) int steps, 0 = an empty segment
    seg_on : ndarray
        (B, G, a) bool: the axle is on the span during the segment
    dt_free : ndarray
        (B,) free step [s]
    n_free, n_sub : ndarray
        (B,) int free steps, vehicle sub-steps per free step (0: the vehicle is not
        advanced after the exit, its peaks the crossing's: ``output.vehicle_window``
        without histories; the structure's free phase is unchanged)
    dt_approach, n_approach : ndarray
        (B,) the vehicle's RK4 sub-step on the road's approach before the entry [s] and
        their count (0: the run starts at the entry from the initial state)
    """

    seg_t0: np.ndarray  # (B, G) start time of each segment [s]
    seg_dt: np.ndarray  # (B, G)
    seg_n: np.ndarray  # (B, G) int, 0 = an empty segment
    seg_on: np.ndarray  # (B, G, a) bool: the axle is on the span during the segment
    dt_free: np.ndarray  # (B,)
    n_free: np.ndarray  # (B,) int
    n_sub: np.ndarray  # (B,) int: vehicle sub-steps per free step
    dt_approach: np.ndarray  # (B,) [s]
    n_approach: np.ndarray  # (B,) int


class Free(NamedTuple):
    """Kernel inputs for the exact free phase (built by vbi.engine.free.free_propagators): U
    distinct structures of a batch of B scenarios (P = kept eigenvalues <= N).

    Parameters
    ----------
    index : (B,) int64, each scenario's structure row
    exact : (U,) bool, the structures propagated exactly (the others keep RK4)
    n_keep : (U,) int64, P
    mu : (U, N) complex, exp(lambda h_free), kept entries first
    vinv : (U, N, N) complex, rows of V^-1 for the kept eigenvalues
    vw : (U, N, N) complex, w_k V[:, k] for the kept eigenvalues
    gain : (U, 3P + 3m, N) complex, w_k (C V)[:, k], the output channels
    vehicle : (B, 2D, 2D), expm of the passive vehicle over one sub-step
    mu_sub : (B, N) complex, exp(lambda h_sub) over each scenario's vehicle sub-step h_sub
        (the structure at the history rows between free steps)
    """

    index: np.ndarray
    exact: np.ndarray
    n_keep: np.ndarray
    mu: np.ndarray
    vinv: np.ndarray
    vw: np.ndarray
    gain: np.ndarray
    vehicle: np.ndarray
    mu_sub: np.ndarray


class Model(NamedTuple):
    """One scenario as the compiled right-hand side sees it: the batch's layout, the
    scenario's flat parameter row (``layout.row``), the vehicle's integer structure
    (``layout.ints``), the fuzzy surface, the controller kind, the convective switch and
    the output point at mid-span (whose histories are recorded).

    Parameters
    ----------
    lay : Layout
    row : ndarray
        the scenario's flat parameter row
    ints : ndarray
        int64 structure (IntOffsets)
    table : ndarray
        the fuzzy surface
    kind : int
        the controller kind
    convective : bool
        the contact's convective term
    mid : int
        the output point at mid-span
    road_values, road_slopes : ndarray
        the batch's road tables end to end: r [m] and r' [1]
    """

    lay: Layout
    row: np.ndarray
    ints: np.ndarray
    table: np.ndarray
    kind: int
    convective: bool
    mid: int
    road_values: np.ndarray
    road_slopes: np.ndarray


class Trackers(NamedTuple):
    """Running peaks of every channel and their last two samples (see ``_track``).

    Parameters
    ----------
    peak : ndarray
        (channels,) running |peak|
    prev_s, prev_t : ndarray
        (channels, 2) the last two samples and their times [s] (or the rate, see _track_smooth)
    count : ndarray
        (channels,) int samples since the last restart
    """

    peak: np.ndarray
    prev_s: np.ndarray
    prev_t: np.ndarray
    count: np.ndarray


class Out(NamedTuple):
    """The kernel's outputs, filled in place.

    Parameters
    ----------
    peaks : ndarray
        (B, n_channels)
    peaks_crossing : ndarray
        (B, n_channels) the same peaks up to the last exit, both limits there (the
        crossing alone: ``output.vehicle_window=crossing`` reads the vehicle's channels)
    body_acc_rms : ndarray
        (B, nbody) rms bounce acceleration over the crossing [m/s^2]
    final_state : ndarray
        (B, size)
    record : bool
        whether to fill the histories
    hist_t, hist, hist_tmd, hist_vehicle : ndarray
        (B, H) times [s]; (B, H, N_HIST), (B, H, m), (B, H, n_hist_vehicle) histories
    hist_state : ndarray
        (B, H, 3 size) with ``record``: the crossing's states, their derivatives and, at a
        segment's end (an axle event, the exit), the left limit of the derivative (NaN
        elsewhere); the exit row holds the exit state (vbi.engine.rough interpolates
        them). (B, H, 0): not recorded
    """

    peaks: np.ndarray  # (B, n_channels)
    peaks_crossing: np.ndarray  # (B, n_channels) the peaks up to the last exit
    body_acc_rms: np.ndarray  # (B, nbody) each body's bounce acceleration, rms over the crossing
    final_state: np.ndarray  # (B, size)
    record: bool
    hist_t: np.ndarray  # (B, H) when record
    hist: np.ndarray  # (B, H, N_HIST)
    hist_tmd: np.ndarray  # (B, H, m)
    hist_vehicle: np.ndarray  # (B, H, n_hist_vehicle): Layout's h_* columns
    hist_state: np.ndarray  # (B, H, 3 size) crossing states, derivatives, left limits; or (B, H, 0)


@njit(cache=True, inline="always")
def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@njit(cache=True, inline="always")
def surface_lookup(table, e, de):
    """Bilinear interpolation of a table on the uniform grid [-1, 1]^2 (inputs clipped).

    Parameters
    ----------
    table : ndarray
        (ne, nd) values on the uniform grid
    e, de : float
        the inputs, each in [-1, 1] (clipped); NaN if either is NaN
    """
    if e != e or de != de:  # NaN (a diverged state) has no cell: int(NaN) read outside the table
        return np.nan
    ne = table.shape[0]
    nd = table.shape[1]
    e = _clip(e, -1.0, 1.0)
    de = _clip(de, -1.0, 1.0)
    fe = (e + 1.0) * (0.5 * (ne - 1))
    fd = (de + 1.0) * (0.5 * (nd - 1))
    i = min(int(fe), ne - 2)
    j = min(int(fd), nd - 2)
    te = fe - i
    td = fd - j
    return (
        (1.0 - te) * (1.0 - td) * table[i, j]
        + te * (1.0 - td) * table[i + 1, j]
        + (1.0 - te) * td * table[i, j + 1]
        + te * td * table[i + 1, j + 1]
    )


@njit(cache=True, inline="always")
def _command(kind, row, at, table, r, rd, y, yd):
    """Saturated actuator force command [N] from suspension (r, rd) and body (y, yd) state;
    the controller's parameters are row[at + C_*]."""
    if kind == PASSIVE:
        return 0.0
    if row[at + C_SIGNAL] == 0.0:
        e = -r
        de = -rd
    else:
        e = -y
        de = -yd
    if kind == SKYHOOK:
        u = -row[at + SKY_DAMPING] * yd
    elif kind == PD:
        u = row[at + PD_KP] * e + row[at + PD_KD] * de
    else:
        u = row[at + FZ_FORCE_SCALE] * surface_lookup(table, e * row[at + FZ_INV_ERROR],
                                                      de * row[at + FZ_INV_RATE])
    lim = row[at + C_LIMIT]
    return _clip(u, -lim, lim)


@njit(cache=True, inline="always")
def _shapes(theta, beta, n, shapes, stage, axle):
    """shapes[stage, 0, axle, j] = sin(j theta), shapes[stage, 1, axle, j] = j beta cos(j theta)
    by the Chebyshev recurrence."""
    s1 = np.sin(theta)
    c1 = np.cos(theta)
    s_prev = 0.0
    c_prev = 1.0
    sin_j = s1
    cos_j = c1
    for j in range(n):
        shapes[stage, 0, axle, j] = sin_j
        shapes[stage, 1, axle, j] = (j + 1) * beta * cos_j
        s_next = 2.0 * c1 * sin_j - s_prev
        c_next = 2.0 * c1 * cos_j - c_prev
        s_prev = sin_j
        c_prev = cos_j
        sin_j = s_next
        cos_j = c_next


@njit(**_BORROWING)
def _axle_shapes(t, on, shapes, stage, lay, row):
    """Mode shapes (and their slopes) under every axle on the span at time t, axle a at
    x_a = v t - offset_a, into shapes[stage]."""
    beta = row[lay.row.beta]
    v = row[lay.row.speed]
    for a in range(lay.a):
        if on[a]:
            _shapes(beta * (v * t - row[lay.row.offset + a]), beta, lay.n, shapes, stage, a)


@njit(cache=True, inline="always")
def axle_contact(t, x, on, shapes, stage, model, work):
    """The displacement and velocity [m, m/s] under each axle at time t, into ``work``'s
    ``deck_disp`` and ``deck_vel``: the deck (sum_j phi_j(x_a) eta_j and its total rate,
    convective term included) while the axle is on the span, the rigid road (0) before and
    after. This is the one place where the vehicle meets what it rides on (a road profile
    under the axle adds here).

    Parameters
    ----------
    t : float
        time since the first axle's entry [s]
    x : ndarray
        the state
    on : ndarray
        (a,) bool: the axle is on the span
    shapes : ndarray
        (3, 2, a, n) mode shapes and slopes by stage
    stage : int
        which stage's shapes
    model : Model
        the scenario
    work : ndarray
        scratch (WorkOffsets) receiving deck_disp [m] and deck_vel [m/s]
    """
    lay = model.lay
    n = lay.n
    v = model.row[lay.row.speed]
    disp = lay.work.deck_disp
    vel = lay.work.deck_vel
    for a in range(lay.a):
        w = 0.0
        wd = 0.0
        if on[a]:
            for j in range(n):
                w += shapes[stage, 0, a, j] * x[j]
                wd += shapes[stage, 0, a, j] * x[n + j]
                if model.convective:
                    wd += v * shapes[stage, 1, a, j] * x[j]
        work[disp + a] = w
        work[vel + a] = wd
    ro = lay.row.road
    if model.row[ro] != 0.0:  # a road profile under every axle, on the span or not
        for a in range(lay.a):
            r, slope = hermite_flat(model.row, ro + 1, model.road_values, model.road_slopes,
                                    v * t - model.row[lay.row.offset + a])
            work[disp + a] += r
            work[vel + a] += v * slope


@njit(cache=True, inline="always")
def _dot_state(row, at, x, first, d):
    """sum_k row[at + k] x[first + k] over k < d."""
    acc = 0.0
    for k in range(d):
        acc += row[at + k] * x[first + k]
    return acc


@njit(**_BORROWING)
def _vehicle(x, dx, model, work):
    """The vehicle part of dx/dt given the ground under each axle (work's deck_disp,
    deck_vel; see axle_contact).

    Fills dx for q, q' and u_a; ``work`` receives the dynamic contact force on the deck of
    each axle [N, upward] (actuators ending on the contact included), the suspension
    strokes, their rates and the actuator forces.
    """
    lay = model.lay
    row = model.row
    ints = model.ints
    table = model.table
    kind = model.kind
    ro = lay.row
    wo = lay.work
    d = lay.d
    iq = lay.q
    iv = lay.qd
    for i in range(d):
        g = 0.0
        for k in range(d):
            g -= row[ro.k_int + i * d + k] * x[iq + k] + row[ro.c_int + i * d + k] * x[iv + k]
        dx[iv + i] = g
    for a in range(lay.a):
        fa = 0.0
        kc = row[ro.kc + a]
        if kc != 0.0:
            at = ro.contact + a * d
            p = _dot_state(row, at, x, iq, d)
            pd = _dot_state(row, at, x, iv, d)
            fa = kc * (p - work[wo.deck_disp + a]) + row[ro.cc + a] * (pd - work[wo.deck_vel + a])
            for k in range(d):
                dx[iv + k] -= row[at + k] * fa
        work[wo.contact_force + a] = fa
    for s in range(lay.s):
        a = ints[lay.ints.susp_axle + s]
        on_contact = ints[lay.ints.lower_is_contact + s] != 0
        up = ro.upper + s * d
        low = ro.lower + s * d
        y = _dot_state(row, up, x, iq, d)
        yd = _dot_state(row, up, x, iv, d)
        if on_contact:
            lo = work[wo.deck_disp + a]
            lod = work[wo.deck_vel + a]
        else:
            lo = _dot_state(row, low, x, iq, d)
            lod = _dot_state(row, low, x, iv, d)
        r = y - lo
        rd = yd - lod
        work[wo.stroke + s] = r
        work[wo.stroke_rate + s] = rd
        us = 0.0
        iu = lay.ua + s
        dx[iu] = 0.0
        if kind != PASSIVE:
            tau = row[ro.ctrl + C_TAU]
            if tau > 0.0:
                us = x[iu]
                dx[iu] = (_command(kind, row, ro.ctrl, table, r, rd, y, yd) - us) / tau
            else:
                us = _command(kind, row, ro.ctrl, table, r, rd, y, yd)
            for k in range(d):
                dx[iv + k] += (row[up + k] - row[low + k]) * us
            if on_contact:
                work[wo.contact_force + a] -= us
        work[wo.actuator + s] = us
    for i in range(d):
        dx[iq + i] = x[iv + i]
        dx[iv + i] *= row[ro.inv_mass + i]


@njit(cache=True, inline="always")
def _tmd_stroke(x, k, lay, row):
    """Stroke of TMD k against the deck under it and its rate [m, m/s]."""
    n = lay.n
    at = lay.row.phi_t + k * n
    return (x[lay.z + k] - _dot_state(row, at, x, 0, n),
            x[lay.zd + k] - _dot_state(row, at, x, n, n))


@njit(**_BORROWING)
def _deriv(t, x, dx, on, shapes, stage, model, work):
    """dx/dt of one scenario at time t with the axles ``on`` the span (their mode shapes in
    shapes[stage])."""
    lay = model.lay
    row = model.row
    ro = lay.row
    n = lay.n
    axle_contact(t, x, on, shapes, stage, model, work)
    _vehicle(x, dx, model, work)
    for j in range(n):
        dx[j] = x[n + j]
        dx[n + j] = 0.0
    for a in range(lay.a):
        if on[a]:
            load = work[lay.work.contact_force + a] - row[ro.load + a]
            for j in range(n):
                dx[n + j] += shapes[stage, 0, a, j] * load
    for k in range(lay.m):
        stroke, rate = _tmd_stroke(x, k, lay, row)
        fk = row[ro.kt + k] * stroke + row[ro.ct + k] * rate
        dx[lay.z + k] = x[lay.zd + k]
        dx[lay.zd + k] = -fk / row[ro.mt + k]
        at = ro.phi_t + k * n
        for j in range(n):
            dx[n + j] += row[at + j] * fk
    for j in range(n):
        dx[n + j] = (dx[n + j] - row[ro.cm + j] * x[n + j] - row[ro.km + j] * x[j]) * row[ro.inv_n + j]


@njit(cache=True, inline="always")
def _track(c, s, t, peak, prev_s, prev_t, count):
    """Update the running |peak| of channel c with sample s at time t (parabolic refinement)."""
    if count[c] >= 2:
        y0 = prev_s[c, 0]
        y1 = prev_s[c, 1]
        if abs(y1) >= abs(y0) and abs(y1) >= abs(s):
            h1 = prev_t[c, 1] - prev_t[c, 0]
            h2 = t - prev_t[c, 1]
            d1 = (y1 - y0) / h1
            d2 = (s - y1) / h2
            curv = (d2 - d1) / (h1 + h2)
            if curv != 0.0:
                b = d1 + curv * h1
                sv = -b / (2.0 * curv)
                if -h1 <= sv <= h2:
                    val = abs(y1 + b * sv + curv * sv * sv)
                    if val > peak[c]:
                        peak[c] = val
    _sample_only(c, s, t, peak, prev_s, prev_t, count)


@njit(cache=True, inline="always")
def _sample_only(c, s, t, peak, prev_s, prev_t, count):
    """Sample s of channel c without refinement (for channels _dense_peaks refines, and
    the bookkeeping of _track): the running |peak| and the last two samples."""
    a = abs(s)
    if a > peak[c]:
        peak[c] = a
    prev_s[c, 0] = prev_s[c, 1]
    prev_t[c, 0] = prev_t[c, 1]
    prev_s[c, 1] = s
    prev_t[c, 1] = t
    count[c] += 1


@njit(cache=True, inline="always")
def _dense_candidate(c, s, at_end, peak, prev_s, count):
    """True when the previous sample of channel c is a local max of |s| near the running
    peak (or, at the end of a segment, the last two samples still rise)."""
    if count[c] < 2:
        return False
    y0 = abs(prev_s[c, 0])
    y1 = abs(prev_s[c, 1])
    y2 = abs(s)
    rising_end = at_end and y2 >= y1
    if not ((y1 >= y0 and y1 >= y2) or rising_end):
        return False
    return max(y1, y2) >= DENSE_FRACTION * peak[c]


@njit(cache=True)
def _dense_channels(lay, ints):
    """Peak channels of the vehicle whose values may have corners under a fuzzy law: each
    body's bounce and pitch accelerations, each actuator's force (-1: no such channel)."""
    out = np.full(2 * lay.nbody + lay.s, -1, dtype=np.int64)
    for k in range(lay.nbody):
        for w in range(2):
            if ints[lay.ints.body_dofs + 2 * k + w] >= 0:
                out[2 * k + w] = lay.c_body + 4 * k + 2 * w + 1
    for s in range(lay.s):
        out[2 * lay.nbody + s] = lay.c_force + s
    return out


@njit(cache=True, inline="always")
def _dense_value(j, dx, work, lay, ints):
    """Value of dense channel j (see _dense_channels) from a derivative dx and the
    actuator forces in ``work``."""
    if j < 2 * lay.nbody:
        return dx[lay.qd + ints[lay.ints.body_dofs + j]]
    return work[lay.work.actuator + j - 2 * lay.nbody]


class Dense(NamedTuple):
    """Work arrays of the fuzzy law's dense peak search (_dense_track).

    Parameters
    ----------
    xa, fa, xb, fb : ndarray
        the sample before last and the last: state and derivative
    xs, dxs : ndarray
        the interpolated state and its derivative
    shapes, work : ndarray
        mode shapes (1, 2, a, n) and scratch (WorkOffsets) of the search
    wanted, best_t, best_v : ndarray
        per dense channel: searched channel (-1: none), best time [s] and value
    cap : ndarray
        per dense channel: the largest value it can take (the forces' cap, inf for the
        accelerations); a channel whose running peak has reached it is not searched
    """

    xa: np.ndarray  # the sample before last: state and derivative
    fa: np.ndarray
    xb: np.ndarray  # the last sample
    fb: np.ndarray
    xs: np.ndarray  # the interpolated state and its derivative
    dxs: np.ndarray
    shapes: np.ndarray  # (1, 2, a, n) mode shapes at the interpolation time
    work: np.ndarray  # the right-hand side's scratch (WorkOffsets)
    wanted: np.ndarray  # (channels,) int: the channels with a candidate peak
    best_t: np.ndarray
    best_v: np.ndarray
    cap: np.ndarray


@njit(**_BORROWING)
def _dense_eval(t, t0, h, xc, fc, on, dense, model):
    """The derivative at t in [t0, t0 + 2h] of the cubic Hermite interpolant of the state
    through dense's (xa, fa) at t0, (xb, fb) at t0 + h and (xc, fc) at t0 + 2h, into
    dense.dxs (and the forces into dense.work)."""
    xs = dense.xs
    if t <= t0 + h:
        w = (t - t0) / h
        x0, f0, x1, f1 = dense.xa, dense.fa, dense.xb, dense.fb
    else:
        w = (t - t0 - h) / h
        x0, f0, x1, f1 = dense.xb, dense.fb, xc, fc
    w2 = w * w
    w3 = w2 * w
    h00 = 2.0 * w3 - 3.0 * w2 + 1.0
    h10 = (w3 - 2.0 * w2 + w) * h
    h01 = -2.0 * w3 + 3.0 * w2
    h11 = (w3 - w2) * h
    for i in range(xs.shape[0]):
        xs[i] = h00 * x0[i] + h10 * f0[i] + h01 * x1[i] + h11 * f1[i]
    _axle_shapes(t, on, dense.shapes, 0, model.lay, model.row)
    _deriv(t, xs, dense.dxs, on, dense.shapes, 0, model, dense.work)


@njit(cache=True, inline="always")
def _dense_at(t, t0, h, xc, fc, on, dense, model, j):
    """|value| of dense channel j at t on the interpolant (see _dense_eval)."""
    _dense_eval(t, t0, h, xc, fc, on, dense, model)
    return abs(_dense_value(j, dense.dxs, dense.work, model.lay, model.ints))


@njit(**_BORROWING)
def _dense_peaks(t0, h, xc, fc, on, dense, model, peak):
    """Peaks of the wanted dense channels over two crossing steps [t0, t0 + 2h].

    The fuzzy surface has kinks, so the body accelerations and the forces have corners
    where a parabola through three samples misreads the peak (by O(h), not O(h^3)).
    Between the samples the state is the cubic Hermite interpolant of the RK4 solution
    (its error is of the integrator's order); the channels are scanned at DENSE_SCAN
    points per step, then each peak is located by a golden-section search around its best
    scan point (a corner is no obstacle to it)."""
    channels = dense.wanted
    best_t = dense.best_t
    best_v = dense.best_v
    nc = channels.shape[0]
    ns = 2 * DENSE_SCAN
    for j in range(nc):
        best_t[j] = 0.0
        best_v[j] = 0.0
    for k in range(ns + 1):
        t = t0 + 2.0 * h * k / ns
        _dense_eval(t, t0, h, xc, fc, on, dense, model)
        for j in range(nc):
            val = (abs(_dense_value(j, dense.dxs, dense.work, model.lay, model.ints))
                   if channels[j] >= 0 else 0.0)
            if val > best_v[j]:
                best_v[j] = val
                best_t[j] = t
    golden = 0.5 * (np.sqrt(5.0) - 1.0)
    for j in range(nc):
        if channels[j] < 0:
            continue
        lo = max(t0, best_t[j] - 2.0 * h / ns)
        hi = min(t0 + 2.0 * h, best_t[j] + 2.0 * h / ns)
        p = hi - golden * (hi - lo)
        q = lo + golden * (hi - lo)
        fp = _dense_at(p, t0, h, xc, fc, on, dense, model, j)
        fq = _dense_at(q, t0, h, xc, fc, on, dense, model, j)
        for _ in range(DENSE_ITERATIONS):
            best_v[j] = max(best_v[j], fp, fq)
            if fp >= fq:
                hi = q
                q, fq = p, fp
                p = hi - golden * (hi - lo)
                fp = _dense_at(p, t0, h, xc, fc, on, dense, model, j)
            else:
                lo = p
                p, fp = q, fq
                q = lo + golden * (hi - lo)
                fq = _dense_at(q, t0, h, xc, fc, on, dense, model, j)
        best_v[j] = max(best_v[j], fp, fq)
        if best_v[j] > peak[channels[j]]:
            peak[channels[j]] = best_v[j]


@njit(**_BORROWING)
def _dense_track(x, dx, t, h, on, at_end, channels, dense, model, work, tr):
    """Sample the dense channels at t (state x, derivative dx, forces in ``work``) and
    search the last two steps (of h) when one of them has a local max near its peak;
    ``dense`` holds the previous two samples and the search's own work arrays."""
    lay = model.lay
    ints = model.ints
    peak, prev_s, prev_t, count = tr
    wanted = dense.wanted
    search = False
    for j in range(channels.shape[0]):
        ch = channels[j]
        wanted[j] = -1
        # a force whose peak has reached its cap cannot end above it (the peak is capped
        # there at the end): on a rough road the fuzzy force rides the surface's flat top
        # and every wiggle of it was a candidate, a search at a third of the steps
        if ch >= 0 and peak[ch] < dense.cap[j] and _dense_candidate(
                ch, _dense_value(j, dx, work, lay, ints), at_end, peak, prev_s, count):
            wanted[j] = ch  # only the channels with a candidate are searched
            search = True
    if search:
        _dense_peaks(t - 2.0 * h, h, x, dx, on, dense, model, peak)
    for j in range(channels.shape[0]):
        ch = channels[j]
        if ch >= 0:
            _sample_only(ch, _dense_value(j, dx, work, lay, ints), t, peak, prev_s, prev_t,
                         count)


@njit(**_BORROWING)
def _dense_shift(x, dx, dense):
    """The window of _dense_track moves one sample on: (xa, fa) <- (xb, fb) <- (x, dx)."""
    for i in range(x.shape[0]):
        dense.xa[i] = dense.xb[i]
        dense.fa[i] = dense.fb[i]
        dense.xb[i] = x[i]
        dense.fb[i] = dx[i]


@njit(cache=True, inline="always")
def _hermite_at(p0, m0, p1, m1, h, u):
    u2 = u * u
    u3 = u2 * u
    return ((2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * h * m0
            + (-2 * u3 + 3 * u2) * p1 + (u3 - u2) * h * m1)


@njit(cache=True, inline="always")
def _cubic_peak(p0, m0, p1, m1, h, peak):
    """The larger of ``peak`` and |the cubic Hermite's interior extrema| between samples p0,
    p1 with rates m0, m1 over h > 0 (the rates of opposite signs or zero)."""
    qa = 6.0 * p0 + 3.0 * h * m0 - 6.0 * p1 + 3.0 * h * m1
    qb = -6.0 * p0 - 4.0 * h * m0 + 6.0 * p1 - 2.0 * h * m1
    qc = h * m0
    if qa == 0.0:
        if qb != 0.0:
            u = -qc / qb
            if 0.0 < u < 1.0:
                val = abs(_hermite_at(p0, m0, p1, m1, h, u))
                if val > peak:
                    peak = val
    else:
        disc = qb * qb - 4.0 * qa * qc
        if disc >= 0.0:
            sq = np.sqrt(disc)
            for u in ((-qb + sq) / (2.0 * qa), (-qb - sq) / (2.0 * qa)):
                if 0.0 < u < 1.0:
                    val = abs(_hermite_at(p0, m0, p1, m1, h, u))
                    if val > peak:
                        peak = val
    return peak


@njit(cache=True, inline="always")
def _track_smooth(c, s, ds, t, peak, prev_s, prev_t, count):
    """Running |peak| of a channel whose rate ds is known: cubic Hermite between samples."""
    a = abs(s)
    if a > peak[c]:
        peak[c] = a
    if count[c] >= 1:
        m0 = prev_t[c, 0]  # the previous sample's rate is kept in prev_t[c, 0]
        h = t - prev_t[c, 1]
        if m0 * ds <= 0.0 and h > 0.0:
            peak[c] = _cubic_peak(prev_s[c, 1], m0, s, ds, h, peak[c])
    prev_s[c, 1] = s
    prev_t[c, 1] = t
    prev_t[c, 0] = ds
    count[c] += 1


@njit(**_BORROWING)
def _track_vehicle(x, dx, t, model, work, tr, accelerations=True):
    """Body bounce/pitch (displacement and, with ``accelerations``, acceleration) and
    actuator forces (in ``work``) at t."""
    lay = model.lay
    ints = model.ints
    peak, prev_s, prev_t, count = tr
    iq = lay.q
    iv = lay.qd
    for k in range(lay.nbody):
        ch = lay.c_body + 4 * k
        for w in range(2):
            dof = ints[lay.ints.body_dofs + 2 * k + w]
            if dof >= 0:
                _track_smooth(ch + 2 * w, x[iq + dof], x[iv + dof], t, peak, prev_s, prev_t,
                              count)
                if accelerations:
                    _track(ch + 2 * w + 1, dx[iv + dof], t, peak, prev_s, prev_t, count)
    if accelerations:
        for s in range(lay.s):
            _track(lay.c_force + s, work[lay.work.actuator + s], t, peak, prev_s, prev_t,
                   count)


@njit(**_BORROWING)
def _restart_jumps(lay, tr):
    """Accelerations and forces may have a corner or a jump at an event: new segments."""
    count = tr.count
    for p in range(lay.p):
        count[lay.c_acc + p] = 0
    for k in range(lay.nbody):
        count[lay.c_body + 4 * k + 1] = 0
        count[lay.c_body + 4 * k + 3] = 0
    for s in range(lay.s):
        count[lay.c_force + s] = 0


@njit(cache=True, inline="always")
def _accumulate_rms(dx, dt, add, lay, ints, rms):
    """Trapezoidal integral of each body's squared bounce acceleration (dx its derivative):
    rms[0] the integrals, rms[1] the previous squares; ``add`` the panel ending here."""
    for k in range(lay.nbody):
        acc = dx[lay.qd + ints[lay.ints.body_dofs + 2 * k]]
        if add:
            rms[0, k] += 0.5 * (rms[1, k] + acc * acc) * dt
        rms[1, k] = acc * acc


class Rigid(NamedTuple):
    """Work arrays of the vehicle alone on the rigid road (_vehicle_substeps): the RK4
    stages of the vehicle's part of the state, a stage state, the right-hand side's
    scratch, every axle off the span and mode shapes (3 stages, as _rk4_step's; unread
    while every axle is off).

    Parameters
    ----------
    k1, k2, k3, k4, xs, start : ndarray
        RK4 stages, stage state, the state at a free step's start
    work : ndarray
        scratch (WorkOffsets)
    off : ndarray
        (a,) bool, all False
    shapes : ndarray
        (3, 2, a, n) mode shapes (unread while every axle is off)
    """

    k1: np.ndarray
    k2: np.ndarray
    k3: np.ndarray
    k4: np.ndarray
    xs: np.ndarray
    start: np.ndarray  # the state at a free RK4 step's start
    work: np.ndarray
    off: np.ndarray
    shapes: np.ndarray


@njit(cache=True, inline="always")
def _vehicle_at(t, x, out, rigid, model):
    """out = the vehicle's derivative at x (its q, q', u_a entries), off the span at t."""
    axle_contact(t, x, rigid.off, rigid.shapes, 0, model, rigid.work)
    _vehicle(x, out, model, rigid.work)


@njit(cache=True, inline="always")
def _vehicle_stage(t, x, slope, hh, out, rigid, model):
    """out = the vehicle's derivative at x + hh * slope (its q, q', u_a entries), off the
    span at time t."""
    lay = model.lay
    xs = rigid.xs
    for i in range(lay.q, lay.z):
        xs[i] = x[i] + hh * slope[i]
    for i in range(lay.ua, lay.size):
        xs[i] = x[i] + hh * slope[i]
    _vehicle_at(t, xs, out, rigid, model)


@njit(**_BORROWING)
def _vehicle_substeps(x, t, h, n_sub, exact, prop, model, tr, rigid):
    """Advance the vehicle alone on the rigid road by n_sub sub-steps of h from the state in
    x (its q, q', u_a entries), tracking its peaks after each; a passive vehicle by its
    exact propagator ``prop`` (2d, 2d) when ``exact``, else RK4. rigid.k1 holds the
    vehicle's derivative at the start, and at the end."""
    lay = model.lay
    d2 = 2 * lay.d
    iq = lay.q
    k1, k2, k3, k4, xs = rigid.k1, rigid.k2, rigid.k3, rigid.k4, rigid.xs
    for sub in range(n_sub):
        ts = t + sub * h
        if exact:
            for i in range(d2):
                g = 0.0
                for k in range(d2):
                    g += prop[i, k] * x[iq + k]
                xs[i] = g
            for i in range(d2):
                x[iq + i] = xs[i]
        else:
            _vehicle_stage(ts + 0.5 * h, x, k1, 0.5 * h, k2, rigid, model)
            _vehicle_stage(ts + 0.5 * h, x, k2, 0.5 * h, k3, rigid, model)
            _vehicle_stage(ts + h, x, k3, h, k4, rigid, model)
            for i in range(lay.q, lay.z):
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            for i in range(lay.ua, lay.size):
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        _vehicle_at(ts + h, x, k1, rigid, model)
        _track_vehicle(x, k1, ts + h, model, rigid.work, tr)


@njit(cache=True, inline="always")
def _channel(gain, fi, ch, q, nk):
    """Output channel ch of structure fi: Re(sum_k gain[fi, ch, k] q_k) (weights folded in)."""
    acc = 0.0
    for k in range(nk):
        acc += gain[fi, ch, k].real * q[k].real - gain[fi, ch, k].imag * q[k].imag
    return acc


@njit(cache=True, inline="always")
def _structure_index(i, lay):
    """State index of entry i of the structure state [eta, eta', z, z'] (vbi.engine.free)."""
    return i if i < 2 * lay.n else i + 2 * lay.d


@njit(cache=True)
def _free_exact(b, x, t0, row0, model, st, fr, out, tr, rigid):
    """The free phase of scenario b from its exit state x at t0: the structure exactly in its
    eigenbasis (vbi.engine.free), the vehicle on the rigid road; leaves the final state in x.
    History rows start at row0: one per free step and, for a vehicle sub-stepped n_sub
    times, one after each of its sub-steps (the structure there by ``fr.mu_sub``), so that
    a vehicle faster than the structure (a rough road's) is recorded at its own step."""
    lay = model.lay
    peak, prev_s, prev_t, count = tr
    gain = fr.gain
    mu = fr.mu
    fi = fr.index[b]
    n = lay.n
    m = lay.m
    p = lay.p
    size = 2 * n + 2 * m
    nk = fr.n_keep[fi]
    q = np.empty(nk, dtype=np.complex128)
    for k in range(nk):
        acc = 0.0j
        for i in range(size):
            acc += fr.vinv[fi, k, i] * x[_structure_index(i, lay)]
        q[k] = acc
    dt = st.dt_free[b]
    n_sub = st.n_sub[b]
    n_free = st.n_free[b]
    h = dt / max(n_sub, 1)  # n_sub 0: the vehicle stays at its exit state (Steps)
    rows = n_sub if out.record and lay.d else 1  # history rows per free step
    q_sub = np.empty(nk, dtype=np.complex128)
    # the exact propagator has no road input: RK4 sub-steps ride a profile
    exact_vehicle = model.kind == PASSIVE and model.row[lay.row.road] == 0.0
    prop = fr.vehicle[b]
    _vehicle_at(t0, x, rigid.k1, rigid, model)
    for step in range(n_free + 1):
        t = t0 + step * dt
        for pt in range(p):
            _track_smooth(lay.c_disp + pt, _channel(gain, fi, 3 * pt, q, nk),
                          _channel(gain, fi, 3 * pt + 1, q, nk), t, peak, prev_s, prev_t, count)
            _track(lay.c_acc + pt, _channel(gain, fi, 3 * pt + 2, q, nk), t, peak, prev_s,
                   prev_t, count)
        for j in range(m):
            _track_smooth(lay.c_tmd + j, _channel(gain, fi, 3 * p + j, q, nk),
                          _channel(gain, fi, 3 * p + m + j, q, nk), t, peak, prev_s, prev_t,
                          count)
        if step == 0:
            _track_vehicle(x, rigid.k1, t, model, rigid.work, tr)
            _copy_row(peak, out.peaks_crossing, b)  # up to the exit, both limits
        if out.record:
            _record_free(out, b, row0 + step * rows, t, x, q, nk, fi, gain, model, rigid)
        if step == n_free:
            break
        if rows > 1:
            # the same sub-steps one at a time (t + j h + 0 h is t + j h: the same bits),
            # each recorded with the structure carried from this step's q
            for k in range(nk):
                q_sub[k] = q[k]
            for j in range(n_sub):
                _vehicle_substeps(x, t + j * h, h, 1, exact_vehicle, prop, model, tr, rigid)
                if j < n_sub - 1:
                    for k in range(nk):
                        q_sub[k] = q_sub[k] * fr.mu_sub[b, k]
                    _record_free(out, b, row0 + step * rows + j + 1, t + (j + 1) * h, x,
                                 q_sub, nk, fi, gain, model, rigid)
        for k in range(nk):
            q[k] = q[k] * mu[fi, k]
        if lay.d and rows == 1:
            _vehicle_substeps(x, t, h, n_sub, exact_vehicle, prop, model, tr, rigid)
    for i in range(size):
        acc = 0.0
        for k in range(nk):
            acc += fr.vw[fi, i, k].real * q[k].real - fr.vw[fi, i, k].imag * q[k].imag
        x[_structure_index(i, lay)] = acc


@njit(**_BORROWING)
def _record_free(out, b, row, t, x, q, nk, fi, gain, model, rigid):
    """History row of the exact free phase (the structure from its eigen-coordinates q)."""
    lay = model.lay
    mid = model.mid
    out.hist_t[b, row] = t
    out.hist[b, row, H_MID_DISP] = _channel(gain, fi, 3 * mid, q, nk)
    out.hist[b, row, H_MID_ACC] = _channel(gain, fi, 3 * mid + 2, q, nk)
    _record_vehicle(out, b, row, x, rigid.k1, model, rigid.work)
    for j in range(lay.m):
        out.hist_tmd[b, row, j] = _channel(gain, fi, 3 * lay.p + 2 * lay.m + j, q, nk)


@njit(**_BORROWING)
def _record_vehicle(out, b, row, x, dx, model, work):
    """The vehicle's history channels: every body's bounce and its acceleration, every
    axle's ground displacement (work's deck_disp), every actuator's force; the first of
    each also in the quarter car's channels of ``out.hist``."""
    lay = model.lay
    ints = model.ints
    hv = out.hist_vehicle
    for k in range(lay.nbody):
        dof = ints[lay.ints.body_dofs + 2 * k]
        hv[b, row, lay.h_bounce + k] = x[lay.q + dof]
        hv[b, row, lay.h_bounce_acc + k] = dx[lay.qd + dof]
    for a in range(lay.a):
        hv[b, row, lay.h_contact + a] = work[lay.work.deck_disp + a]
    for s in range(lay.s):
        hv[b, row, lay.h_force + s] = work[lay.work.actuator + s]
    if lay.nbody:
        dof = ints[lay.ints.body_dofs]
        out.hist[b, row, H_BODY_DISP] = x[lay.q + dof]
        out.hist[b, row, H_BODY_ACC] = dx[lay.qd + dof]
    else:
        out.hist[b, row, H_BODY_DISP] = 0.0
        out.hist[b, row, H_BODY_ACC] = 0.0
    out.hist[b, row, H_CONTACT] = work[lay.work.deck_disp] if lay.a else 0.0
    out.hist[b, row, H_FORCE] = work[lay.work.actuator] if lay.s else 0.0


@njit(**_BORROWING)
def _track_sample(x, k1, t, on_span, model, work, tr):
    """Deck, suspension (on the span) and TMD peaks of one sample (state x, derivative k1;
    the strokes in ``work``)."""
    lay = model.lay
    row = model.row
    peak, prev_s, prev_t, count = tr
    n = lay.n
    for pt in range(lay.p):
        at = lay.row.phi_pts + pt * n
        _track_smooth(lay.c_disp + pt, _dot_state(row, at, x, 0, n), _dot_state(row, at, x, n, n),
                      t, peak, prev_s, prev_t, count)
        _track(lay.c_acc + pt, _dot_state(row, at, k1, n, n), t, peak, prev_s, prev_t, count)
    if on_span:
        for s in range(lay.s):
            _track_smooth(lay.c_stroke + s, work[lay.work.stroke + s],
                          work[lay.work.stroke_rate + s], t, peak, prev_s, prev_t, count)
    for k in range(lay.m):
        stroke, rate = _tmd_stroke(x, k, lay, row)
        _track_smooth(lay.c_tmd + k, stroke, rate, t, peak, prev_s, prev_t, count)


class Stages(NamedTuple):
    """RK4 work arrays of the coupled step (each of the state's size).

    Parameters
    ----------
    k1, k2, k3, k4, xs : ndarray
        the RK4 stages and the stage state
    """

    k1: np.ndarray
    k2: np.ndarray
    k3: np.ndarray
    k4: np.ndarray
    xs: np.ndarray


@njit(**_BORROWING)
def _rk4_step(x, t, dt, on, shapes, model, stages, work):
    """One RK4 step of the coupled system from (x, stages.k1 = f(t, x)); shapes[0] holds the
    mode shapes at t, and the step leaves those of t + dt there."""
    lay = model.lay
    k1, k2, k3, k4, xs = stages
    _axle_shapes(t + 0.5 * dt, on, shapes, 1, lay, model.row)
    _axle_shapes(t + dt, on, shapes, 2, lay, model.row)
    ns = x.shape[0]
    for i in range(ns):
        xs[i] = x[i] + 0.5 * dt * k1[i]
    _deriv(t + 0.5 * dt, xs, k2, on, shapes, 1, model, work)
    for i in range(ns):
        xs[i] = x[i] + 0.5 * dt * k2[i]
    _deriv(t + 0.5 * dt, xs, k3, on, shapes, 1, model, work)
    for i in range(ns):
        xs[i] = x[i] + dt * k3[i]
    _deriv(t + dt, xs, k4, on, shapes, 2, model, work)
    for i in range(ns):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    for a in range(lay.a):
        for j in range(lay.n):
            shapes[0, 0, a, j] = shapes[2, 0, a, j]
            shapes[0, 1, a, j] = shapes[2, 1, a, j]


@njit(cache=True)
def _put(rows, at, block):
    """rows[:, at:at + k] = block (B, k)."""
    for b in range(block.shape[0]):
        for k in range(block.shape[1]):
            rows[b, at + k] = block[b, k]


@njit(cache=True)
def _pack_rows(lay, deck, car, ctrl):
    """One flat parameter row per scenario (B, lay.row.size), in the order of RowOffsets."""
    nb = car.speed.shape[0]
    n, m, d, a, s, p = lay.n, lay.m, lay.d, lay.a, lay.s, lay.p
    ro = lay.row
    rows = np.zeros((nb, ro.size))
    _put(rows, ro.inv_n, deck.inv_n.reshape((nb, n)))
    _put(rows, ro.cm, deck.cm.reshape((nb, n)))
    _put(rows, ro.km, deck.km.reshape((nb, n)))
    _put(rows, ro.beta, deck.beta.reshape((nb, 1)))
    _put(rows, ro.phi_pts, deck.phi_pts.reshape((nb, p * n)))
    _put(rows, ro.phi_t, deck.phi_t.reshape((nb, m * n)))
    _put(rows, ro.mt, deck.mt.reshape((nb, m)))
    _put(rows, ro.kt, deck.kt.reshape((nb, m)))
    _put(rows, ro.ct, deck.ct.reshape((nb, m)))
    _put(rows, ro.speed, car.speed.reshape((nb, 1)))
    _put(rows, ro.inv_mass, car.inv_mass.reshape((nb, d)))
    _put(rows, ro.k_int, car.k_int.reshape((nb, d * d)))
    _put(rows, ro.c_int, car.c_int.reshape((nb, d * d)))
    _put(rows, ro.kc, car.kc.reshape((nb, a)))
    _put(rows, ro.cc, car.cc.reshape((nb, a)))
    _put(rows, ro.contact, car.contact.reshape((nb, a * d)))
    _put(rows, ro.load, car.load.reshape((nb, a)))
    _put(rows, ro.offset, car.offset.reshape((nb, a)))
    _put(rows, ro.upper, car.upper.reshape((nb, s * d)))
    _put(rows, ro.lower, car.lower.reshape((nb, s * d)))
    _put(rows, ro.ctrl, ctrl.params.reshape((nb, N_CTRL)))
    _put(rows, ro.road, car.road.reshape((nb, ROAD_FIELDS)))
    _put(rows, ro.start, car.start.reshape((nb, 2 * d)))
    return rows


@njit(cache=True)
def _pack_ints(lay, car):
    """The vehicle's integer structure as one array, in the order of IntOffsets."""
    io = lay.ints
    ints = np.zeros(io.size, dtype=np.int64)
    for s in range(lay.s):
        ints[io.susp_axle + s] = car.susp_axle[s]
        ints[io.lower_is_contact + s] = 1 if car.lower_is_contact[s] else 0
    for k in range(lay.nbody):
        for w in range(2):
            ints[io.body_dofs + 2 * k + w] = car.body_dofs[k, w]
    return ints


@njit(**_BORROWING)
def _left_limit(x, t, dt, on, shapes, channels, dense, model, stages, work, tr):
    """Samples at a segment's end (the next event) with the axles still as they were: the
    left limits of the deck accelerations, strokes, body accelerations and forces, whose
    parabolic refinement then restarts. Leaves the derivative there in stages.k2."""
    lay = model.lay
    peak, prev_s, prev_t, count = tr
    k2 = stages.k2
    n = lay.n
    _deriv(t, x, k2, on, shapes, 0, model, work)
    for pt in range(lay.p):
        _track(lay.c_acc + pt, _dot_state(model.row, lay.row.phi_pts + pt * n, k2, n, n), t,
               peak, prev_s, prev_t, count)
    for s in range(lay.s):
        _track_smooth(lay.c_stroke + s, work[lay.work.stroke + s], work[lay.work.stroke_rate + s],
                      t, peak, prev_s, prev_t, count)
    if model.kind == FUZZY and lay.s > 0:
        _dense_track(x, k2, t, dt, on, True, channels, dense, model, work, tr)
    else:
        for k in range(lay.nbody):
            for w in range(2):
                dof = model.ints[lay.ints.body_dofs + 2 * k + w]
                if dof >= 0:
                    _track(lay.c_body + 4 * k + 2 * w + 1, k2[lay.qd + dof], t, peak, prev_s,
                           prev_t, count)
        for s in range(lay.s):
            _track(lay.c_force + s, work[lay.work.actuator + s], t, peak, prev_s, prev_t,
                   count)
    _restart_jumps(lay, tr)


@njit(**_BORROWING)
def _free_rk4(x, t_exit, b, model, st, fr, out, row0, stages, rigid, tr):
    """The free phase by RK4 (an ill-conditioned eigenbasis), history rows from row0: the
    coupled step, the vehicle's part redone by n_sub sub-steps when it is faster than the
    structure. Every axle is off the span: rigid's shapes and work serve the whole step."""
    lay = model.lay
    k1 = stages.k1
    shapes = rigid.shapes
    work = rigid.work
    start = rigid.start
    prop = fr.vehicle[b]
    dt = st.dt_free[b]
    n_sub = st.n_sub[b]
    n_free = st.n_free[b]
    for step in range(n_free + 1):
        t = t_exit + step * dt
        _deriv(t, x, k1, rigid.off, shapes, 0, model, work)
        _track_sample(x, k1, t, False, model, work, tr)
        if step == 0 or n_sub == 1:
            # (a sub-stepped vehicle is tracked at its sub-steps, below)
            _track_vehicle(x, k1, t, model, work, tr)
        if step == 0:
            _copy_row(tr.peak, out.peaks_crossing, b)  # up to the exit, both limits
        if out.record:
            _record(out, b, row0 + step, t, x, k1, model, work)
        if step == n_free:
            break
        for i in range(x.shape[0]):
            start[i] = x[i]
        _rk4_step(x, t, dt, rigid.off, shapes, model, stages, work)
        if n_sub != 1 and lay.d:
            # the uncoupled vehicle: redo its part of the step with n_sub RK4 sub-steps,
            # or with none (n_sub 0) keep it at its exit state
            if n_sub > 1:
                _vehicle_at(t, start, rigid.k1, rigid, model)
                _vehicle_substeps(start, t, dt / n_sub, n_sub, False, prop, model, tr, rigid)
            for i in range(lay.q, lay.z):
                x[i] = start[i]
            for i in range(lay.ua, lay.size):
                x[i] = start[i]


class CrossWork(NamedTuple):
    """Scratch of the crossing phase, shared by every scenario of a batch.

    Parameters
    ----------
    stages : Stages
        RK4 stages (``k1`` is the derivative at the sample)
    work : ndarray
        the right-hand side's scratch (``Layout.work``)
    shapes : ndarray
        (3, 2, a, n) mode shapes under each axle at the RK4 stage times
    dense : Dense
        the fuzzy law's dense peak search
    channels : ndarray
        the channels that search covers
    rms : ndarray
        (2, bodies) rms accumulators
    ints : ndarray
        the vehicle's integer structure (``Layout.ints``)
    """

    stages: Stages
    work: np.ndarray
    shapes: np.ndarray
    dense: Dense
    channels: np.ndarray
    rms: np.ndarray
    ints: np.ndarray


@njit(cache=True)
def integrate_batch(lay, deck, car, ctrl, convective, mid, st, fr, out):
    """Integrate every scenario of a batch; fills ``out`` (peaks, rms, final state,
    histories with H >= the scenario's sample count when ``out.record``).

    ``mid`` is the output point that is mid-span (its histories are recorded).

    Parameters
    ----------
    lay : Layout
    deck, car, ctrl : Deck, Car, Control
        the batch's arrays
    convective : bool
        the contact's convective term
    mid : int
        the output point at mid-span
    st, fr : Steps, Free
        steps and free-phase propagators
    out : Out
        the outputs, filled in place
    """
    nb = car.speed.shape[0]
    ns = lay.size
    n = lay.n
    na = lay.a
    rows = _pack_rows(lay, deck, car, ctrl)
    ints = _pack_ints(lay, car)
    x = np.zeros(ns)
    stages = Stages(np.zeros(ns), np.zeros(ns), np.zeros(ns), np.zeros(ns), np.zeros(ns))
    work = np.zeros(lay.work.size)
    shapes = np.zeros((3, 2, na, n))
    rigid = Rigid(np.zeros(ns), np.zeros(ns), np.zeros(ns), np.zeros(ns), np.zeros(ns),
                  np.zeros(ns), np.zeros(lay.work.size), np.zeros(na, dtype=np.bool_),
                  np.zeros((3, 2, na, n)))
    nch = lay.n_channels
    tr = Trackers(np.zeros(nch), np.zeros((nch, 2)), np.zeros((nch, 2)),
                  np.zeros(nch, dtype=np.int64))
    rms = np.zeros((2, lay.nbody))
    # fuzzy runs: the body accelerations and the forces have corners (_dense_peaks)
    fuzzy = ctrl.kind == FUZZY and lay.s > 0
    # the surface's largest |S|: a fuzzy force never exceeds force_scale times it
    surface_max = np.max(np.abs(ctrl.table)) if fuzzy else np.inf
    channels = _dense_channels(lay, ints)
    nc = channels.shape[0]
    dense = Dense(np.zeros(ns), np.zeros(ns), np.zeros(ns), np.zeros(ns), np.zeros(ns),
                  np.zeros(ns), np.zeros((1, 2, na, n)), np.zeros(lay.work.size),
                  np.zeros(nc, dtype=np.int64), np.zeros(nc), np.zeros(nc),
                  np.full(nc, np.inf))
    cw = CrossWork(stages, work, shapes, dense, channels, rms, ints)
    for b in range(nb):
        model = Model(lay, rows[b], ints, ctrl.table, ctrl.kind, convective, mid,
                      car.road_values, car.road_slopes)
        x[:] = 0.0
        for i in range(2 * lay.d):
            x[lay.q + i] = model.row[lay.row.start + i]
        n_approach = st.n_approach[b]
        if n_approach > 0:  # an active vehicle settles on the road before the entry
            h = st.dt_approach[b]
            _vehicle_at(-n_approach * h, x, rigid.k1, rigid, model)
            _vehicle_substeps(x, -n_approach * h, h, n_approach, False, fr.vehicle[b], model,
                              tr, rigid)
        tr.peak[:] = 0.0  # peaks and samples from the entry on
        tr.count[:] = 0
        rms[:, :] = 0.0
        limit = _force_cap(model, surface_max, fuzzy)
        for s in range(lay.s):
            dense.cap[2 * lay.nbody + s] = limit
        t, row, crossing = _crossing(b, x, model, st, fuzzy, cw, tr, out)
        # the free phase: every axle off the span
        if fr.exact[fr.index[b]]:
            _free_exact(b, x, t, row, model, st, fr, out, tr, rigid)
        else:
            _free_rk4(x, t, b, model, st, fr, out, row, stages, rigid, tr)
        _copy_row(tr.peak, out.peaks, b)
        _cap_forces(b, lay, ctrl.kind, limit, out.peaks)
        _cap_forces(b, lay, ctrl.kind, limit, out.peaks_crossing)
        for k in range(lay.nbody):
            out.body_acc_rms[b, k] = np.sqrt(rms[0, k] / crossing)
        out.final_state[b, :] = x


@njit(**_BORROWING)
def _force_cap(model, surface_max, fuzzy):
    """The largest force peak [N] of a scenario: the law's limit and, under the fuzzy law,
    force_scale times the surface's largest |S| (``surface_max``), which no force exceeds."""
    lay = model.lay
    limit = model.row[lay.row.ctrl + C_LIMIT]
    if fuzzy:
        limit = min(limit, abs(model.row[lay.row.ctrl + FZ_FORCE_SCALE]) * surface_max)
    return limit


@njit(cache=True, inline="always")
def _copy_row(values, into, b):
    """``values`` into row b of ``into`` (a loop: a slice copy would need numba's runtime)."""
    for i in range(values.shape[0]):
        into[b, i] = values[i]


@njit(**_BORROWING)
def _cap_forces(b, lay, kind, limit, peaks):
    """Scenario b's force peaks in row b of ``peaks`` capped at ``limit``: the parabola
    overshoots a saturated force's flat top (the law's limit, or the fuzzy surface's own
    extreme: after the exit the force is tracked by the parabola, and a vehicle riding a
    rough road reaches that top there)."""
    if kind != PASSIVE:
        for s in range(lay.s):
            if peaks[b, lay.c_force + s] > limit:
                peaks[b, lay.c_force + s] = limit


@njit(**_BORROWING)
def _crossing(b, x, model, st, fuzzy, cw, tr, out):
    """The crossing of scenario b: segments between axle events, each a whole number of
    RK4 steps; returns (exit time [s], next history row, crossing duration [s])."""
    stages, work, shapes, dense, channels = cw.stages, cw.work, cw.shapes, cw.dense, cw.channels
    lay, ints, rms = model.lay, cw.ints, cw.rms
    k1 = stages.k1
    ns = lay.size
    n_seg = st.seg_n.shape[1]
    crossing = 0.0
    row = 0
    t = 0.0
    last = -1
    for g in range(n_seg):
        if st.seg_n[b, g] > 0:
            last = g
    # the crossing: segments between axle events, each a whole number of steps
    for g in range(last + 1):
        steps = st.seg_n[b, g]
        if steps == 0:
            continue
        dt = st.seg_dt[b, g]
        t0 = st.seg_t0[b, g]
        on = st.seg_on[b, g]
        crossing += steps * dt
        _axle_shapes(t0, on, shapes, 0, lay, model.row)
        for step in range(steps):
            t = t0 + step * dt
            _deriv(t, x, k1, on, shapes, 0, model, work)
            _track_sample(x, k1, t, True, model, work, tr)
            _track_vehicle(x, k1, t, model, work, tr, not fuzzy)
            if fuzzy:
                _dense_track(x, k1, t, dt, on, False, channels, dense, model, work, tr)
                _dense_shift(x, k1, dense)  # the last two samples, for _dense_peaks
            _accumulate_rms(k1, dt, step > 0, lay, ints, rms)
            if out.record:
                _record(out, b, row, t, x, k1, model, work)
                row += 1
            _rk4_step(x, t, dt, on, shapes, model, stages, work)
        t = t0 + steps * dt
        _left_limit(x, t, dt, on, shapes, channels, dense, model, stages, work, tr)
        _accumulate_rms(stages.k2, dt, True, lay, ints, rms)
        if out.record and out.hist_state.shape[2] == 3 * ns:
            for i in range(ns):  # the left limit at the event; the exit row's state
                out.hist_state[b, row, 2 * ns + i] = stages.k2[i]
                out.hist_state[b, row, i] = x[i]
                out.hist_state[b, row, ns + i] = stages.k2[i]
    return t, row, crossing


@njit(**_BORROWING)
def _record(out, b, row, t, x, k1, model, work):
    """History row of a sample of the coupled system (state x, derivative k1)."""
    lay = model.lay
    n = lay.n
    at = lay.row.phi_pts + model.mid * n
    out.hist_t[b, row] = t
    out.hist[b, row, H_MID_DISP] = _dot_state(model.row, at, x, 0, n)
    out.hist[b, row, H_MID_ACC] = _dot_state(model.row, at, k1, n, n)
    _record_vehicle(out, b, row, x, k1, model, work)
    for k in range(lay.m):
        out.hist_tmd[b, row, k] = x[lay.z + k]
    if out.hist_state.shape[2] == 3 * lay.size:
        for i in range(lay.size):
            out.hist_state[b, row, i] = x[i]
            out.hist_state[b, row, lay.size + i] = k1[i]
