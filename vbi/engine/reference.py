"""Reference path: the same physics written as matrices, integrated by scipy's DOP853.

Independent of the compiled kernel (other formulation, other integrator, adaptive
steps with tight tolerances); used by the tests to verify the engine. Slow.

Generalised coordinates q = [eta_1..eta_n, q_v (the vehicle's dofs, vbi.vehicle),
z_1..z_m]; M q'' + C(t) q' + K(t) q = F(t) + B(t) U(t). Each axle's contact element
(tyre, or the suspension itself without a wheel) joins the vehicle to the deck while
that axle is on the span and to the rigid road otherwise; the run is integrated piece
by piece between the axles' entry and exit times, then the free vibration.

On a road profile r(x) (vbi.road) every axle, on the span or not, sees the contact
displacement deck + r(x_a) and velocity deck rate + v r'(x_a), x_a = v t - offset_a.
The run then starts at t = -approach / v (first axle at x = -approach) with the
vehicle in its stationary state on the road alone (vbi.engine.ride.stationary_state,
passive) and the deck at rest, rides the approach, the span and, after the exit, the
road beyond it; the samples and peaks cover t >= 0 (the entry onwards), as on a smooth
road.
"""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from vbi.engine.ride import road_under_axles, stationary_state
from vbi.engine.scenario import Scenario


@dataclass(frozen=True)
class ReferenceResult:
    """Dense samples of the reference solution and their peaks.

    ``peaks`` holds the scalar peaks of vbi.engine.PEAK_NAMES and, as arrays,
    ``deck_disp_max`` / ``deck_acc_max`` (P,) at ``points`` and ``body_peaks``
    (n_bodies, 4) as vbi.engine.batch.BODY_PEAK_NAMES.
    """

    time: np.ndarray
    midspan_disp: np.ndarray
    midspan_acc: np.ndarray
    body_disp: np.ndarray
    body_acc: np.ndarray
    stroke: np.ndarray  # NaN off the span (first suspension)
    actuator_force: np.ndarray  # first actuator
    tmd_stroke: np.ndarray  # (m, T)
    final_state: np.ndarray
    peaks: dict


def _positions(s: Scenario, t: float | None) -> np.ndarray:
    """Axle positions x_a = v t - offset_a [m], NaN off the span (t None: all off)."""
    offsets = s.vehicle.offsets
    if t is None:
        return np.full(offsets.shape, np.nan)
    x = s.vehicle.speed * t - offsets
    return np.where((x >= 0.0) & (x < s.bridge.length), x, np.nan)


def system_matrices(s: Scenario, x_vehicle: float | np.ndarray | None):
    """Diagonal mass (dof,), stiffness and damping (dof, dof) of q = [eta, q_v, z], with
    each axle's contact element attached at its position (``x_vehicle``: one position
    [m] for every axle, an array per axle with NaN off the span, or None: off the span)."""
    br, ve = s.bridge, s.vehicle
    vm = ve.matrices
    n, d, m = br.n_modes, vm.n_dofs, len(s.tmds)
    dof = n + d + m
    nm = br.modal_mass
    mass = np.zeros(dof)
    mass[:n] = nm
    mass[n:n + d] = vm.mass
    stiff = np.zeros((dof, dof))
    damp = np.zeros((dof, dof))
    stiff[:n, :n] = np.diag(nm * br.angular_frequencies**2)
    damp[:n, :n] = np.diag(br.modal_dampings)
    stiff[n:n + d, n:n + d] = vm.stiffness
    damp[n:n + d, n:n + d] = vm.damping
    for k, t in enumerate(s.tmds):
        # spring between TMD mass (dof n+d+k) and the deck at x_k: energy 1/2 k (z - phi.eta)^2
        g = np.zeros(dof)
        g[:n] = -br.mode_shapes(t.span_fraction * br.length)
        g[n + d + k] = 1.0
        mass[n + d + k] = t.mass
        stiff += t.stiffness * np.outer(g, g)
        damp += t.damping * np.outer(g, g)
    xs = np.full(ve.n_axles, np.nan) if x_vehicle is None else np.broadcast_to(
        np.asarray(x_vehicle, dtype=float), (ve.n_axles,))
    for a in range(ve.n_axles):
        if vm.contact_stiffness[a] == 0.0 and vm.contact_damping[a] == 0.0:
            continue
        g = _contact_vector(s, a, xs[a])
        stiff += vm.contact_stiffness[a] * np.outer(g, g)
        damp += vm.contact_damping[a] * np.outer(g, g)
    return mass, stiff, damp


def _contact_vector(s: Scenario, a: int, x: float) -> np.ndarray:
    """g with g.q = (vehicle point of axle a) - (deck under it; 0 off the span)."""
    n, d = s.bridge.n_modes, s.vehicle.matrices.n_dofs
    g = np.zeros(n + d + len(s.tmds))
    g[n:n + d] = s.vehicle.matrices.contact[a]
    if np.isfinite(x):
        g[:n] = -s.bridge.mode_shapes(x)
    return g


def _fixed_matrices(s: Scenario, on: np.ndarray):
    """(mass, K, C) of one piece without the contact elements of the axles ``on`` the span
    (those move: reference_rhs adds them at each t); the others tie to the rigid road."""
    mass, stiff, damp = system_matrices(s, None)
    vm = s.vehicle.matrices
    n, d = s.bridge.n_modes, vm.n_dofs
    # off the span a contact element only touches the vehicle's block: rebuild that block
    # from the axles off the span (not by subtracting: a rail contact of 2e9 N/m would
    # leave rounding in the suspension's entries)
    stiff[n:n + d, n:n + d], damp[n:n + d, n:n + d] = vm.rigid_road(~np.asarray(on, dtype=bool))
    return mass, stiff, damp


@dataclass(frozen=True)
class _Piece:
    """What reference_rhs keeps fixed over one piece of the run."""

    s: Scenario
    on_axles: tuple[int, ...]  # the axles on the span
    mass: np.ndarray  # (dof,)
    stiffness: np.ndarray  # (dof, dof) without the moving contact elements
    damping: np.ndarray
    contact: np.ndarray  # (A, dof) g_a off the span (_contact_vector; the deck part is added on it)
    wavenumbers: np.ndarray  # j pi / L (n,)
    offsets: np.ndarray  # (A,) [m]


def _moving_contacts(p: _Piece, t: float, q: np.ndarray, qd: np.ndarray):
    """(force, K q + C q', phi, phi', g) with each axle on the span at its place at t:
    its static load and its contact element k (g.q) g + c (g.q' - v phi'.eta) g, the
    convective part (c != 0 only) acting like a stiffness."""
    ve, vm = p.s.vehicle, p.s.vehicle.matrices
    n = p.wavenumbers.size
    force = np.zeros(p.mass.size)
    elastic = p.stiffness @ q + p.damping @ qd
    phi = np.zeros((p.offsets.size, n))
    dphi = np.zeros((p.offsets.size, n))
    g = p.contact.copy()
    for a in p.on_axles:
        xa = ve.speed * t - p.offsets[a]
        phi[a] = np.sin(p.wavenumbers * xa)
        dphi[a] = p.wavenumbers * np.cos(p.wavenumbers * xa)
        g[a, :n] = -phi[a]
        force[:n] -= vm.load[a] * phi[a]
        rate = g[a] @ qd
        if p.s.solver.convective and vm.contact_damping[a] != 0.0:
            rate -= ve.speed * (dphi[a] @ q[:n])
        elastic += (vm.contact_stiffness[a] * (g[a] @ q) + vm.contact_damping[a] * rate) * g[a]
    return force, elastic, phi, dphi, g


def reference_rhs(s: Scenario, t_probe: float | bool | None):
    """(rhs(t, state), parts(t, state)) of one piece of the run, in which the same axles
    are on the span as at ``t_probe`` (None or False: the free phase; True: every axle on
    the span, the first wave's one-axle crossing); state = [q, q', u_a].

    The matrices of :func:`system_matrices`, each moving contact element applied as its
    rank-one product (the fixed part built once per piece, not per call)."""
    br, ve = s.bridge, s.vehicle
    vm = ve.matrices
    n, d, m = br.n_modes, vm.n_dofs, len(s.tmds)
    ns = len(vm.suspension_axle)
    dof = n + d + m
    if isinstance(t_probe, bool | np.bool_):
        on = np.full(ve.n_axles, bool(t_probe))
    else:
        on = np.isfinite(_positions(s, t_probe))
    contact = np.array([_contact_vector(s, a, np.nan) for a in range(ve.n_axles)]).reshape(
        ve.n_axles, dof)
    piece = _Piece(s, tuple(int(a) for a in np.flatnonzero(on)), *_fixed_matrices(s, on),
                   contact, br.mode_numbers * (np.pi / br.length), ve.offsets)
    ctrl = s.controller
    tau = ctrl.lag
    rough = s.road.kind != "smooth"
    upper, lower, below, axle = vm.upper, vm.lower, vm.lower_is_contact, vm.suspension_axle

    def parts(t, state):
        q, qd = state[:dof], state[dof:2 * dof]
        ua = state[2 * dof:]
        force, elastic, phi, dphi, g = _moving_contacts(piece, t, q, qd)
        road = road_rate = np.zeros(piece.offsets.size)
        if rough:
            road, road_rate = road_under_axles(s.road, ve.speed, piece.offsets, ve.speed * t)
            # contact stretch g.q - r: the road pushes the vehicle point up and the deck
            # under the axle down (g's deck part is -phi on the span)
            force += (vm.contact_stiffness * road + vm.contact_damping * road_rate) @ g
        wc = phi @ q[:n]
        wcd = phi @ qd[:n] + (ve.speed * dphi @ q[:n] if s.solver.convective else 0.0)
        qv, qvd = q[n:n + d], qd[n:n + d]
        y, yd = upper @ qv, upper @ qvd
        r = y - np.where(below, wc[axle] + road[axle], lower @ qv)
        rd = yd - np.where(below, wcd[axle] + road_rate[axle], lower @ qvd)
        u = np.zeros(ns)
        dua = np.zeros(ns)
        for k in range(ns if ctrl.active else 0):
            cmd = ctrl.command(r[k], rd[k], y[k], yd[k])
            if tau > 0:
                u[k], dua[k] = ua[k], (cmd - ua[k]) / tau
            else:
                u[k] = cmd
            force[n:n + d] += u[k] * (upper[k] - lower[k])
            if below[k]:
                force[:n] -= u[k] * phi[axle[k]]
        qdd = (force - elastic) / piece.mass
        return qd, qdd, dua, wc, r, rd, u

    def rhs(t, state):
        qd, qdd, dua, *_ = parts(t, state)
        return np.concatenate([qd, qdd, dua])

    return rhs, parts


def _pieces(s: Scenario) -> list[tuple[float, float, bool]]:
    """(start, end, on the span) of each piece of the run (the approach first on a road)."""
    ve, length = s.vehicle, s.bridge.length
    events = np.unique(np.concatenate([ve.offsets, ve.offsets + length]) / ve.speed)
    pieces = [(float(a), float(b), True) for a, b in itertools.pairwise(events)
              if b - a > 1e-12 * events[-1]]
    if s.road.kind != "smooth" and s.road.approach > 0:
        pieces.insert(0, (-s.road.approach / ve.speed, 0.0, False))
    end = float(events[-1])
    if s.free_vibration_time > 0:
        pieces.append((end, end + s.free_vibration_time, False))
    return pieces


def reference_solve(s: Scenario, samples_per_second: float = 2000.0, rtol: float = 1e-11,
                    atol: float = 1e-15, points=(0.5,)) -> ReferenceResult:
    """Integrate one scenario with DOP853 piece by piece (between the axles' entry and exit
    times, then the free vibration) and sample it densely."""
    br, ve = s.bridge, s.vehicle
    vm = ve.matrices
    n, d, m = br.n_modes, vm.n_dofs, len(s.tmds)
    dof = n + d + m
    ns = len(vm.suspension_axle)
    phi_pts = br.mode_shapes(np.asarray(points, dtype=float) * br.length)  # (P, n)
    phi_mid = br.mode_shapes(br.length / 2)
    phi_tmd = np.array([br.mode_shapes(t.span_fraction * br.length) for t in s.tmds]).reshape(m, n)
    body_dofs = vm.body_dofs
    state = np.zeros(2 * dof + ns)
    if s.road.kind != "smooth":
        start = stationary_state(vm, ve.offsets, s.road, ve.speed, -s.road.approach)
        state[n:n + d], state[dof + n:dof + n + d] = start[:d], start[d:]
    rec: dict[str, list] = {k: [] for k in ("t", "md", "ma", "pd", "pa", "bd", "ba", "st",
                                            "u", "ts", "body")}
    for t0, t1, on in _pieces(s):
        rhs, parts = reference_rhs(s, 0.5 * (t0 + t1) if on else None)
        sol = solve_ivp(rhs, (t0, t1), state, method="DOP853", rtol=rtol, atol=atol,
                        dense_output=True)
        if t1 <= 0.0:  # the approach: ridden, not sampled
            state = sol.y[:, -1]
            continue
        tt = np.linspace(t0, t1, max(3, int((t1 - t0) * samples_per_second) + 1))
        ys = sol.sol(tt)
        for i, t in enumerate(tt):
            _, qdd, _, _, r, _, u = parts(t, ys[:, i])
            q = ys[:dof, i]
            rec["t"].append(t)
            rec["md"].append(phi_mid @ q[:n])
            rec["ma"].append(phi_mid @ qdd[:n])
            rec["pd"].append(phi_pts @ q[:n])
            rec["pa"].append(phi_pts @ qdd[:n])
            body = np.full((len(body_dofs), 4), np.nan)
            for b, (bounce, pitch) in enumerate(body_dofs):
                body[b, :2] = q[n + bounce], qdd[n + bounce]
                if pitch >= 0:
                    body[b, 2:] = q[n + pitch], qdd[n + pitch]
            rec["body"].append(body)
            rec["bd"].append(body[0, 0] if len(body_dofs) else 0.0)
            rec["ba"].append(body[0, 1] if len(body_dofs) else 0.0)
            rec["st"].append(r if on else np.full(ns, np.nan))
            rec["u"].append(u)
            rec["ts"].append(q[n + d:] - phi_tmd @ q[:n])
        state = sol.y[:, -1]
    time = np.array(rec["t"])
    stroke = np.array(rec["st"]).reshape(time.size, ns)
    force = np.array(rec["u"]).reshape(time.size, ns)
    tmd = np.array(rec["ts"]).reshape(time.size, m).T
    body = np.array(rec["body"]).reshape(time.size, len(body_dofs), 4)

    def peak(a, axis=None):
        a = np.abs(np.asarray(a, dtype=float))
        if a.size == 0:
            return 0.0
        with warnings.catch_warnings():  # an all-NaN column (no pitch) stays NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.nanmax(a, axis=axis)

    has_body = bool(len(body_dofs))
    peaks = {
        "midspan_disp_max": float(peak(rec["md"])),
        "midspan_acc_max": float(peak(rec["ma"])),
        "body_disp_max": float(peak(rec["bd"])) if has_body else np.nan,
        "body_acc_max": float(peak(rec["ba"])) if has_body else np.nan,
        "suspension_stroke_max": float(peak(stroke)) if ns else np.nan,
        "actuator_force_max": float(peak(force)),
        "deck_disp_max": peak(np.array(rec["pd"]), axis=0),
        "deck_acc_max": peak(np.array(rec["pa"]), axis=0),
        "body_peaks": peak(body, axis=0) if has_body else np.zeros((0, 4)),
    }
    return ReferenceResult(time, np.array(rec["md"]), np.array(rec["ma"]), np.array(rec["bd"]),
                           np.array(rec["ba"]), stroke[:, 0] if ns else np.full(time.size, np.nan),
                           force[:, 0] if ns else np.zeros(time.size), tmd, state, peaks)
