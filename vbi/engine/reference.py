"""Reference path: the same physics written as matrices, integrated by scipy's DOP853.

Independent of the compiled kernel (other formulation, other integrator, adaptive
steps with tight tolerances); used by the tests to verify the engine. Slow.

Generalised coordinates q = [eta_1..eta_n, y, z_1..z_m]; M q'' + C(t) q' + K(t) q =
F(t) + B U(t), with the vehicle's coupling terms present only while 0 <= t < L/v.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from vbi.engine.scenario import Scenario


@dataclass(frozen=True)
class ReferenceResult:
    """Dense samples of the reference solution and their peaks."""

    time: np.ndarray
    midspan_disp: np.ndarray
    midspan_acc: np.ndarray
    body_disp: np.ndarray
    body_acc: np.ndarray
    stroke: np.ndarray  # NaN off the span
    actuator_force: np.ndarray
    tmd_stroke: np.ndarray  # (m, T)
    final_state: np.ndarray
    peaks: dict[str, float]


def system_matrices(s: Scenario, x_vehicle: float | None):
    """Diagonal mass (dof,), stiffness and damping (dof, dof) of q = [eta, y, z], with the
    vehicle spring and damper attached at x_vehicle [m] (None: off the span)."""
    br, ve = s.bridge, s.vehicle
    n, m = br.n_modes, len(s.tmds)
    dof = n + 1 + m
    nm = br.modal_mass
    mass = np.zeros(dof)
    mass[:n] = nm
    mass[n] = ve.mass
    stiff = np.zeros((dof, dof))
    damp = np.zeros((dof, dof))
    stiff[:n, :n] = np.diag(nm * br.angular_frequencies**2)
    damp[:n, :n] = np.diag(np.full(n, br.modal_damping))
    for k, t in enumerate(s.tmds):
        # spring between TMD mass (dof n+1+k) and the deck at x_k: energy 1/2 k (z - phi.eta)^2
        g = np.zeros(dof)
        g[:n] = -br.mode_shapes(t.span_fraction * br.length)
        g[n + 1 + k] = 1.0
        mass[n + 1 + k] = t.mass
        stiff += t.stiffness * np.outer(g, g)
        damp += t.damping * np.outer(g, g)
    if ve.has_body:
        g = np.zeros(dof)
        g[n] = 1.0
        if x_vehicle is not None:
            g[:n] = -br.mode_shapes(x_vehicle)
        stiff += ve.stiffness * np.outer(g, g)
        damp += ve.damping * np.outer(g, g)
    else:
        mass[n] = 1.0  # a dummy body that never moves
    return mass, stiff, damp


def reference_rhs(s: Scenario, on_span: bool):
    """(rhs(t, state), parts(t, state)) of one phase; state = [q, q', u_a] (2 dof + 1)."""
    br, ve = s.bridge, s.vehicle
    n, m = br.n_modes, len(s.tmds)
    dof = n + 1 + m
    j = br.mode_numbers
    beta = np.pi / br.length
    off_mass, off_k, off_c = system_matrices(s, None)
    ctrl = s.controller
    kind = getattr(ctrl, "kind", "passive")

    def command(r, rd, y, yd):
        if kind == "passive":
            return 0.0
        e, de = (-r, -rd) if getattr(ctrl, "signal", "suspension") == "suspension" else (-y, -yd)
        if kind == "skyhook":
            u = -ctrl.sky_damping * yd
        elif kind == "pd":
            u = ctrl.kp * e + ctrl.kd * de
        else:
            return float(ctrl.force(e, de))  # already saturated
        return float(np.clip(u, -ctrl.force_limit, ctrl.force_limit))

    tau = getattr(ctrl, "time_constant", 0.0) if kind != "passive" else 0.0

    def parts(t, state):
        q, qd = state[:dof], state[dof : 2 * dof]
        ua = state[2 * dof]
        force = np.zeros(dof)
        if on_span:
            xv = ve.speed * t
            phi = np.sin(j * beta * xv)
            dphi = j * beta * np.cos(j * beta * xv)
            mass, kk, cc = system_matrices(s, xv)
            if ve.has_body and s.solver.convective:
                # c (y' - phi.eta' - v phi'.eta): the convective part acts like a stiffness
                g = np.zeros(dof)
                g[n] = 1.0
                g[:n] = -phi
                h = np.zeros(dof)
                h[:n] = -ve.speed * dphi
                kk = kk + ve.damping * np.outer(g, h)
            wc = phi @ q[:n]
            wcd = phi @ qd[:n] + (ve.speed * dphi @ q[:n] if s.solver.convective else 0.0)
            force[:n] = -ve.weight * phi
        else:
            mass, kk, cc = off_mass, off_k, off_c
            phi = np.zeros(n)
            wc = wcd = 0.0
        u = 0.0
        dua = 0.0
        r = rd = 0.0
        if ve.has_body:
            r, rd = q[n] - wc, qd[n] - wcd
            cmd = command(r, rd, q[n], qd[n])
            if tau > 0:
                u, dua = ua, (cmd - ua) / tau
            else:
                u = cmd
            force[n] += u
            force[:n] -= u * phi
        qdd = (force - cc @ qd - kk @ q) / mass
        if not ve.has_body:
            qdd[n] = 0.0
        return qd, qdd, dua, wc, r, u

    def rhs(t, state):
        qd, qdd, dua, *_ = parts(t, state)
        return np.concatenate([qd, qdd, [dua]])

    return rhs, parts


def reference_solve(s: Scenario, samples_per_second: float = 2000.0, rtol: float = 1e-11,
                    atol: float = 1e-15) -> ReferenceResult:
    """Integrate one scenario with DOP853 in two phases (on the span, free vibration)."""
    br, ve = s.bridge, s.vehicle
    n, m = br.n_modes, len(s.tmds)
    dof = n + 1 + m
    phi_mid = br.mode_shapes(br.length / 2)
    state = np.zeros(2 * dof + 1)
    chunks = []
    t0 = 0.0
    for on, duration in ((True, s.crossing_time), (False, s.free_vibration_time)):
        if duration <= 0:
            continue
        rhs, parts = reference_rhs(s, on)
        sol = solve_ivp(rhs, (t0, t0 + duration), state, method="DOP853", rtol=rtol, atol=atol,
                        dense_output=True)
        tt = np.linspace(t0, t0 + duration, max(3, int(duration * samples_per_second) + 1))
        ys = sol.sol(tt)
        rec = {"t": tt, "md": [], "ma": [], "bd": [], "ba": [], "st": [], "u": [], "ts": []}
        for i, t in enumerate(tt):
            _, qdd, _, _, r, u = parts(t, ys[:, i])
            q = ys[:dof, i]
            rec["md"].append(phi_mid @ q[:n])
            rec["ma"].append(phi_mid @ qdd[:n])
            rec["bd"].append(q[n] if ve.has_body else 0.0)
            rec["ba"].append(qdd[n] if ve.has_body else 0.0)
            rec["st"].append(r if (on and ve.has_body) else np.nan)
            rec["u"].append(u)
            rec["ts"].append([q[n + 1 + k] - br.mode_shapes(t_.span_fraction * br.length) @ q[:n]
                              for k, t_ in enumerate(s.tmds)])
        chunks.append(rec)
        state = sol.y[:, -1]
        t0 += duration
    cat = {key: np.concatenate([np.asarray(c[key], dtype=float).reshape(len(c["t"]), -1)
                                for c in chunks]) for key in chunks[0]}
    time = cat["t"][:, 0]
    tmd = cat["ts"].T if m else np.zeros((0, time.size))

    def peak(a):
        a = a[np.isfinite(a)]
        return float(np.max(np.abs(a))) if a.size else 0.0

    peaks = {
        "midspan_disp_max": peak(cat["md"][:, 0]),
        "midspan_acc_max": peak(cat["ma"][:, 0]),
        "body_disp_max": peak(cat["bd"][:, 0]),
        "body_acc_max": peak(cat["ba"][:, 0]),
        "suspension_stroke_max": peak(cat["st"][:, 0]),
        "actuator_force_max": peak(cat["u"][:, 0]),
    }
    return ReferenceResult(time, cat["md"][:, 0], cat["ma"][:, 0], cat["bd"][:, 0],
                           cat["ba"][:, 0], cat["st"][:, 0], cat["u"][:, 0], tmd, state,
                           peaks)
