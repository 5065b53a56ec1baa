"""The reference physics as a plain numpy right-hand side, matrices built once per phase.

The same equations as :func:`vbi.engine.reference.reference_rhs` (q = [eta, y, z], state
[q, q', u_a]), arranged so that nothing is rebuilt per call: the deck and TMD matrices
are fixed; the moving contact only enters through the suspension force
f_s = k r + c r' on the direction g = [-phi(vt), 1, 0], which is what k g g^T q and
c g g^T q' (plus the convective term) of the reference matrices reduce to. The tests
check it against ``reference_rhs`` point by point. Two uses:

* the wide-range accuracy test's reference (DOP853, tight tolerances), fast enough to
  run a hundred scenarios;
* the fair per-scenario baseline of ``benchmarks/bench_engine.py`` (a plain
  ``solve_ivp`` loop at the tolerance that matches the engine's accuracy).

Peaks come from samples of the dense output, evaluated vectorised over time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from vbi.engine.reference import system_matrices
from vbi.engine.scenario import Scenario


@dataclass(frozen=True)
class PhaseSystem:
    """Matrices of one scenario that do not depend on time (built once)."""

    scenario: Scenario
    mass: np.ndarray  # (dof,) diagonal mass [kg]
    stiffness: np.ndarray  # (dof, dof) deck + TMDs, the body spring left out [N/m]
    damping: np.ndarray  # (dof, dof) [N s/m]
    phi_mid: np.ndarray  # (n,) mode shapes at mid-span
    phi_tmd: np.ndarray  # (m, n) mode shapes under the TMDs

    @classmethod
    def build(cls, s: Scenario) -> PhaseSystem:
        """The off-span matrices of ``s`` without the vehicle's spring and damper."""
        br = s.bridge
        mass, stiff, damp = system_matrices(s, None)
        if s.vehicle.has_body:
            n = br.n_modes
            # system_matrices(s, None) ties the body to the rigid road: take that back out,
            # f_s carries it (on or off the span)
            stiff[n, n] -= s.vehicle.stiffness
            damp[n, n] -= s.vehicle.damping
        phi_tmd = np.array([br.mode_shapes(t.span_fraction * br.length) for t in s.tmds])
        return cls(s, mass, stiff, damp, br.mode_shapes(br.length / 2),
                   phi_tmd.reshape(len(s.tmds), br.n_modes))


def _evaluate(system: PhaseSystem, on_span: bool, t, state):
    """(q'', u_a', w_c, r, U) at time(s) t for state(s) (2 dof + 1[, T])."""
    s = system.scenario
    br, ve = s.bridge, s.vehicle
    n = br.n_modes
    dof = system.mass.size
    q, qd, ua = state[:dof], state[dof:2 * dof], state[2 * dof]
    eta, etad = q[:n], qd[:n]
    force = -(system.stiffness @ q + system.damping @ qd)
    if on_span:
        theta = np.multiply.outer(br.mode_numbers * (np.pi / br.length), ve.speed * np.asarray(t))
        phi = np.sin(theta)  # (n[, T])
        wc = np.sum(phi * eta, axis=0)
        wcd = np.sum(phi * etad, axis=0)
        if s.solver.convective:
            dphi = (br.mode_numbers * np.pi / br.length)[(...,) + (None,) * (theta.ndim - 1)]
            wcd = wcd + ve.speed * np.sum(dphi * np.cos(theta) * eta, axis=0)
        force[:n] -= ve.weight * phi
    else:
        phi = np.zeros_like(eta)
        wc = wcd = np.zeros_like(ua)
    u = np.zeros_like(ua)
    dua = np.zeros_like(ua)
    r = np.zeros_like(ua)
    if ve.has_body:
        y, yd = q[n], qd[n]
        r, rd = y - wc, yd - wcd
        cmd = s.controller.command(r, rd, y, yd)
        tau = s.controller.lag
        if tau > 0:
            u, dua = ua, (cmd - ua) / tau
        else:
            u = cmd
        fs = ve.stiffness * r + ve.damping * rd - u  # on the deck, upward; -fs on the body
        force[n] -= fs
        force[:n] += fs * phi
    qdd = force / (system.mass if np.ndim(t) == 0 else system.mass[:, None])
    return qdd, dua, wc, r, u


def phase_rhs(system: PhaseSystem, on_span: bool):
    """rhs(t, state) of one phase, for scipy's solve_ivp."""
    dof = system.mass.size

    def rhs(t, state):
        qdd, dua, *_ = _evaluate(system, on_span, t, state)
        out = np.empty_like(state)
        out[:dof] = state[dof:2 * dof]
        out[dof:2 * dof] = qdd
        out[2 * dof] = dua
        return out

    return rhs


def solve_peaks(s: Scenario, method: str = "DOP853", rtol: float = 1e-9, atol: float = 1e-15,
                samples_per_second: float = 2000.0) -> tuple[dict[str, float], np.ndarray]:
    """Integrate one scenario (crossing, then free vibration) with ``solve_ivp``.

    Returns the sampled peaks (the keys of :data:`vbi.engine.batch.PEAK_NAMES` plus
    ``tmd_stroke_max`` as a list) and the final state [q, q', u_a].
    """
    system = PhaseSystem.build(s)
    n, m = s.bridge.n_modes, len(s.tmds)
    dof = system.mass.size
    state = np.zeros(2 * dof + 1)
    peaks = dict.fromkeys(("midspan_disp_max", "midspan_acc_max", "body_disp_max",
                           "body_acc_max", "suspension_stroke_max", "actuator_force_max"), 0.0)
    tmd = np.zeros(m)
    t0 = 0.0
    for on, duration in ((True, s.crossing_time), (False, s.free_vibration_time)):
        if duration <= 0:
            continue
        sol = solve_ivp(phase_rhs(system, on), (t0, t0 + duration), state, method=method,
                        rtol=rtol, atol=atol, dense_output=True)
        tt = np.linspace(t0, t0 + duration, max(3, int(duration * samples_per_second) + 1))
        ys = sol.sol(tt)
        qdd, _, _, r, u = _evaluate(system, on, tt, ys)
        for key, values in (("midspan_disp_max", system.phi_mid @ ys[:n]),
                            ("midspan_acc_max", system.phi_mid @ qdd[:n]),
                            ("actuator_force_max", u)):
            peaks[key] = max(peaks[key], float(np.max(np.abs(values))))
        if s.vehicle.has_body:
            peaks["body_disp_max"] = max(peaks["body_disp_max"], float(np.max(np.abs(ys[n]))))
            peaks["body_acc_max"] = max(peaks["body_acc_max"], float(np.max(np.abs(qdd[n]))))
            if on:
                peaks["suspension_stroke_max"] = float(np.max(np.abs(r)))
        if m:
            stroke = ys[n + 1:n + 1 + m] - system.phi_tmd @ ys[:n]
            tmd = np.maximum(tmd, np.max(np.abs(stroke), axis=1))
        state = sol.y[:, -1]
        t0 += duration
    peaks["tmd_stroke_max"] = tmd.tolist()
    return peaks, state
