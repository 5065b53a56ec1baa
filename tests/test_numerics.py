"""Numerical hygiene of the fixed-step engine: convergence at RK4's order as dt -> 0,
energy conservation in undamped free vibration, mode-count convergence of the
mid-span displacement, and the stability guard on explicit time steps."""

import numpy as np
import pytest

from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.engine import free, run_batch
from vbi.engine.reference import reference_solve
from vbi.errors import ConfigError


def _scenario(**solver):
    return scenario_from_config(
        {"vehicle": {"speed": 70.0}, "tmd": {"devices": PAPER_TMD_DEVICES}, "solver": solver}
    )


def _as_reference_layout(x, n, m):
    """Kernel state [eta, eta', y, y', z, z', u] -> reference [eta, y, z, eta', y', z']."""
    q = np.concatenate([x[:n], x[2 * n: 2 * n + 1], x[2 * n + 2: 2 * n + 2 + m]])
    dq = np.concatenate([x[n: 2 * n], x[2 * n + 1: 2 * n + 2], x[2 * n + 2 + m: 2 * n + 2 + 2 * m]])
    return np.concatenate([q, dq])


def test_convergence_order_four():
    ref = reference_solve(_scenario(), samples_per_second=100)
    errors = []
    for spp in (16, 32, 64):
        got = run_batch([_scenario(steps_per_period=spp)]).final_state[0]
        got = _as_reference_layout(got, 2, 3)
        errors.append(np.abs(got - ref.final_state[:-1]).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # classical RK4: error ratio 16 per halving of dt
    assert np.all(orders > 3.5) and np.all(orders < 4.6), orders


def test_peaks_converge_as_dt_shrinks():
    ref = reference_solve(_scenario(), samples_per_second=8000)
    errs = []
    for spp in (10, 20, 40):
        got = run_batch([_scenario(steps_per_period=spp)]).peaks
        errs.append(abs(got["midspan_disp_max"][0] / ref.peaks["midspan_disp_max"] - 1)
                    + abs(got["body_disp_max"][0] / ref.peaks["body_disp_max"] - 1))
    assert errs[2] < errs[1] < errs[0]
    assert errs[0] / errs[2] > 16  # at least 2nd order overall across two halvings


def _energy(s, x):
    """Mechanical energy of beam + TMDs + body (body on the rigid road after the exit)."""
    br = s.bridge
    n, m = br.n_modes, len(s.tmds)
    eta, deta = x[:n], x[n:2 * n]
    y, dy = x[2 * n], x[2 * n + 1]
    z, dz = x[2 * n + 2: 2 * n + 2 + m], x[2 * n + 2 + m: 2 * n + 2 + 2 * m]
    e = 0.5 * br.modal_mass * np.sum(deta**2 + br.angular_frequencies**2 * eta**2)
    for k, t in enumerate(s.tmds):
        w = br.mode_shapes(t.span_fraction * br.length) @ eta
        e += 0.5 * t.mass * dz[k] ** 2 + 0.5 * t.stiffness * (z[k] - w) ** 2
    e += 0.5 * s.vehicle.mass * dy**2 + 0.5 * s.vehicle.stiffness * y**2
    return e


def _free_energy_drift(spp: float) -> float:
    """Relative energy change over 20 s of undamped free vibration after the exit."""
    cfg = {"bridge": {"damping": 0.0, "n_modes": 4}, "vehicle": {"speed": 60.0, "damping": 0.0},
           "tmd": {"devices": PAPER_TMD_DEVICES}}
    at_exit, later = (
        scenario_from_config({**cfg, "solver": {"free_vibration": fv, "steps_per_period": spp}})
        for fv in (0.0, 20.0)
    )
    e0 = _energy(at_exit, run_batch([at_exit]).final_state[0])
    assert e0 > 0
    return abs(_energy(later, run_batch([later]).final_state[0]) / e0 - 1)


def test_energy_conserved_in_undamped_free_vibration():
    # the exact eigenbasis propagation: only rounding, over about 70 periods of mode 4
    assert _free_energy_drift(30) < 1e-10


def test_energy_drift_of_the_rk4_free_phase(monkeypatch):
    # a free phase too ill-conditioned for the eigenbasis keeps RK4: force that path
    monkeypatch.setattr(free, "COND_LIMIT", 0.0)
    drift = _free_energy_drift(30)
    assert 1e-12 < drift < 1e-5  # RK4 is not symplectic: a small but real drift
    # RK4's amplitude error is O(dt^4) per unit time: halving dt divides it by about 16
    assert _free_energy_drift(60) < drift / 8


def test_midspan_displacement_converges_with_mode_count():
    peaks = {}
    for n in (1, 2, 4, 8, 16):
        s = scenario_from_config({"bridge": {"n_modes": n}, "vehicle": {"speed": 90.0}})
        peaks[n] = run_batch([s]).peaks
    d16 = peaks[16]["midspan_disp_max"][0]
    diffs = [abs(peaks[n]["midspan_disp_max"][0] / d16 - 1) for n in (1, 4, 8)]
    assert diffs[0] > diffs[1] > diffs[2]
    assert diffs[2] < 1e-3  # displacement: 8 modes are within 0.1 % of 16
    # accelerations converge more slowly (REFERENCES.md)
    a_diff8 = abs(peaks[8]["midspan_acc_max"][0] / peaks[16]["midspan_acc_max"][0] - 1)
    assert a_diff8 > diffs[2]


def test_explicit_unstable_dt_refused_stable_accepted():
    with pytest.raises(ConfigError, match=r"solver\.dt=0\.5"):
        run_batch([_scenario(dt=0.5)])
    ok = run_batch([_scenario(dt=0.01)])
    assert ok.ok[0]
