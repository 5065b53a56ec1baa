"""Tuned mass damper on one beam mode (Den Hartog): the model's TMD-deck coupling, with
an optimally tuned and damped TMD at the antinode, limits the steady-state harmonic
amplification of an undamped mode to sqrt(1 + 2/mu) within 2 %.

The steady state is computed from the assembled system matrices (exact frequency
response); the compiled kernel is checked against the same matrices in the transient
test below and in test_engine_reference.py.
"""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from vbi.config import scenario_from_config
from vbi.engine import Solver, run_batch
from vbi.engine.reference import reference_solve, system_matrices


def den_hartog_scenario(mass_ratio, span_fraction=0.5, mode=1):
    base = scenario_from_config({"bridge": {"damping": 0.0, "n_modes": mode}})
    br = base.bridge
    phi = np.sin(mode * np.pi * span_fraction)
    m_t = mass_ratio * br.modal_mass / phi**2  # mu = m_t phi^2 / N_j
    f_t = br.frequencies[mode - 1] / (1 + mass_ratio)
    zeta = np.sqrt(3 * mass_ratio / (8 * (1 + mass_ratio) ** 3))
    k_t = m_t * (2 * np.pi * f_t) ** 2
    c_t = 2 * zeta * m_t * 2 * np.pi * f_t
    return scenario_from_config(
        {"bridge": {"damping": 0.0, "n_modes": mode},
         "tmd": {"devices": [{"span_fraction": span_fraction, "mass": float(m_t),
                              "stiffness": float(k_t), "damping": float(c_t)}]}}
    )


def steady_amplification(scenario, omega):
    """|eta_j| N_j omega_j^2 / F for a harmonic modal force F on the last mode."""
    mass, k, c = system_matrices(scenario, None)
    n = scenario.bridge.n_modes
    dof = mass.size
    keep = [i for i in range(dof) if i != n]  # drop the (unused) vehicle body
    m_, k_, c_ = np.diag(mass)[np.ix_(keep, keep)], k[np.ix_(keep, keep)], c[np.ix_(keep, keep)]
    force = np.zeros(len(keep))
    force[n - 1] = 1.0
    x = np.linalg.solve(k_ - omega**2 * m_ + 1j * omega * c_, force)
    return abs(x[n - 1]) * (
        scenario.bridge.modal_mass * scenario.bridge.angular_frequencies[n - 1] ** 2
    )


@pytest.mark.parametrize("mass_ratio", [0.01, 0.05])
@pytest.mark.parametrize("span_fraction,mode", [(0.5, 1), (0.3, 1)])
def test_optimal_tmd_peak_amplification(mass_ratio, span_fraction, mode):
    s = den_hartog_scenario(mass_ratio, span_fraction, mode)
    w = s.bridge.angular_frequencies[mode - 1]
    grid = np.linspace(0.6 * w, 1.4 * w, 4001)
    amp = np.array([steady_amplification(s, om) for om in grid])
    i = int(np.argmax(amp))
    res = minimize_scalar(lambda om: -steady_amplification(s, om),
                          bounds=(grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]),
                          method="bounded", options={"xatol": 1e-10})
    peak = -res.fun
    assert peak == pytest.approx(np.sqrt(1 + 2 / mass_ratio), rel=0.02)


def test_kernel_transient_with_damped_tmd_matches_reference():
    """The kernel's TMD coupling (damped, off-antinode) against the matrix reference."""
    s = den_hartog_scenario(0.05, span_fraction=0.3, mode=1)
    s = type(s)(bridge=s.bridge, vehicle=s.vehicle, tmds=s.tmds, controller=s.controller,
                solver=Solver(free_vibration=10.0))
    ref = reference_solve(s)
    got = run_batch([s])
    assert got.tmd_stroke_max[0, 0] == pytest.approx(np.abs(ref.tmd_stroke[0]).max(), rel=1e-4)
    assert got.peaks["midspan_disp_max"][0] == pytest.approx(ref.peaks["midspan_disp_max"], rel=1e-4)
