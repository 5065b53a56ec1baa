"""The exact free phase (vbi.engine.free): after the exit the deck and TMDs are linear and
time-invariant, and the engine propagates them in the eigenbasis instead of integrating.

Validates: the kernel-layout matrix equals the reference path's M^-1 K, M^-1 C off the
span; the free-phase histories and the whole final state agree with DOP853 (rtol 1e-11)
to 1e-6 (histories) and 1e-8 (final state) of the signal's range; real eigenvalues (an overdamped TMD) are handled; a batch
of distinct structures decomposes each its own; the RK4 path that an ill-conditioned
eigenbasis falls back to agrees with the exact one to RK4's accuracy (1e-4 on peaks).
"""

import numpy as np
import pytest

from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.engine import free, run_batch
from vbi.engine.assemble import assemble
from vbi.engine.reference import reference_solve, system_matrices


def _scenario(speed=180.0, devices=PAPER_TMD_DEVICES, controller=None, **extra):
    cfg = {"vehicle": {"speed": speed}, "tmd": {"devices": devices}, **extra}
    if controller:
        cfg["controller"] = controller
    return scenario_from_config(cfg)


def test_structure_matrix_equals_reference_matrices():
    s = _scenario(bridge={"n_modes": 3})
    n, m = 3, 3
    a = assemble([s]).arrays
    mat = free.structure_matrix(a, n, m)[0]
    mass, stiff, damp = system_matrices(s, None)
    keep = [*range(n), *range(n + 1, n + 1 + m)]  # drop the body (uncoupled off the span)
    minv = 1.0 / mass[keep]
    k_red = stiff[np.ix_(keep, keep)] * minv[:, None]
    c_red = damp[np.ix_(keep, keep)] * minv[:, None]
    dof = n + m
    want = np.block([[np.zeros((dof, dof)), np.eye(dof)], [-k_red, -c_red]])
    # reference order [eta, z, eta', z'] -> kernel order [eta, eta', z, z']
    order = [*range(n), *range(dof, dof + n), *range(n, dof), *range(dof + n, 2 * dof)]
    want = want[np.ix_(order, order)]
    np.testing.assert_allclose(mat, want, rtol=1e-13, atol=1e-13 * np.abs(want).max())


@pytest.mark.parametrize("devices", [PAPER_TMD_DEVICES, []], ids=["paper_tmds", "no_tmd"])
def test_free_history_and_final_state_match_reference(devices):
    # a fine crossing step, so that the exit state carries almost no RK4 error
    s = _scenario(devices=devices, solver={"free_vibration": 12.0, "steps_per_period": 300})
    got = run_batch([s], histories=True)
    ref = reference_solve(s, samples_per_second=4000)
    t = got.time[0]
    free_part = t >= s.crossing_time
    assert free_part.sum() > 300
    want = np.interp(t[free_part], ref.time, ref.midspan_disp)
    mid = got.histories["midspan_disp"][0][free_part]
    # 4000 samples/s make the linear interpolation of the reference good to about 1e-7
    np.testing.assert_allclose(mid, want, atol=1e-6 * np.abs(want).max())
    n, m = 2, len(devices)
    x = got.final_state[0]
    ref_q = np.concatenate([ref.final_state[:n], ref.final_state[n + 1:n + 1 + m]])
    dof = n + 1 + m
    ref_v = np.concatenate([ref.final_state[dof:dof + n], ref.final_state[dof + n + 1:2 * dof]])
    got_q = np.concatenate([x[:n], x[2 * n + 2:2 * n + 2 + m]])
    got_v = np.concatenate([x[n:2 * n], x[2 * n + 2 + m:2 * n + 2 + 2 * m]])
    np.testing.assert_allclose(got_q, ref_q, atol=1e-8 * np.abs(ref_q).max())
    np.testing.assert_allclose(got_v, ref_v, atol=1e-8 * np.abs(ref_v).max())


def test_tmd_displacement_history_matches_reference():
    s = _scenario(solver={"free_vibration": 6.0})
    got = run_batch([s], histories=True)
    ref = reference_solve(s, samples_per_second=4000)
    t = got.time[0]
    sel = t > s.crossing_time
    # the reference gives strokes z_k - w(x_k); the paper's TMD 2 sits at mid-span, so
    # its displacement is its stroke plus the mid-span deflection
    mid_tmd = got.tmd_disp[0][1][sel]
    want = np.interp(t[sel], ref.time, ref.tmd_stroke[1] + ref.midspan_disp)
    np.testing.assert_allclose(mid_tmd, want, atol=1e-6 * np.abs(want).max())


def test_overdamped_tmd_real_eigenvalues():
    heavy = [dict(d, damping=2e6) for d in PAPER_TMD_DEVICES]
    s = _scenario(devices=heavy)
    a = assemble([s]).arrays
    lam = np.linalg.eigvals(free.structure_matrix(a, 2, 3)[0])
    assert np.sum(lam.imag == 0.0) >= 2  # some real eigenvalues: weight-1 entries
    got = run_batch([s])
    ref = reference_solve(s, samples_per_second=4000)
    for name in ("midspan_disp_max", "body_disp_max"):
        np.testing.assert_allclose(got.peaks[name][0], ref.peaks[name], rtol=1e-4)
    np.testing.assert_allclose(got.tmd_stroke_max[0], np.abs(ref.tmd_stroke).max(axis=1),
                               rtol=1e-4)


def test_batch_of_distinct_structures_equals_separate_runs():
    factors = (0.8, 1.3, 1.1)
    tuned = [dict(d, stiffness=d["stiffness"] * f)
             for d, f in zip(PAPER_TMD_DEVICES, factors, strict=True)]
    scenarios = [_scenario(90.0), _scenario(90.0, tuned), _scenario(150.0), _scenario(150.0, tuned)]
    together = run_batch(scenarios)
    for b, s in enumerate(scenarios):
        alone = run_batch([s])
        assert together.peaks["midspan_disp_max"][b] == alone.peaks["midspan_disp_max"][0]
        np.testing.assert_array_equal(together.final_state[b], alone.final_state[0])
    assert together.peaks["midspan_disp_max"][0] != together.peaks["midspan_disp_max"][1]


@pytest.mark.parametrize("controller", [None, {"kind": "fuzzy"}], ids=["passive", "fuzzy"])
def test_rk4_fallback_agrees_with_exact(monkeypatch, controller):
    scenarios = [_scenario(v, controller=controller) for v in (60.0, 120.0, 200.0)]
    exact = run_batch(scenarios)
    monkeypatch.setattr(free, "COND_LIMIT", 0.0)  # every eigenbasis "ill-conditioned"
    assert not _propagators(scenarios).exact.any()
    rk4 = run_batch(scenarios)
    assert not np.array_equal(exact.final_state, rk4.final_state)
    for name in ("midspan_disp_max", "body_disp_max", "midspan_acc_max", "body_acc_max"):
        np.testing.assert_allclose(rk4.peaks[name], exact.peaks[name], rtol=1e-4)
    np.testing.assert_allclose(rk4.tmd_stroke_max, exact.tmd_stroke_max, rtol=1e-4)


def _propagators(scenarios):
    asm = assemble(scenarios)
    return free.free_propagators(asm.arrays, asm.n, asm.m, asm.steps.dt_free, asm.steps.n_sub)


def test_mixed_batch_exact_real_and_defective():
    # undamped (complex pairs), overdamped (real eigenvalues) and a critically damped TMD
    # on the support (uncoupled: an exactly defective pair, which keeps RK4), one batch
    devices = [{"span_fraction": 0.5, "mass": 1e4, "stiffness": 17525.08, "damping": 0.0},
               {"span_fraction": 0.5, "mass": 1e4, "stiffness": 17525.08, "damping": 5e6},
               {"span_fraction": 0.0, "mass": 1e4, "stiffness": 1e4, "damping": 2e4}]
    scenarios = [_scenario(90.0, [d], solver={"free_vibration": 3.0}) for d in devices]
    fp = _propagators(scenarios)
    assert fp.exact[fp.index].tolist() == [True, True, False]
    together = run_batch(scenarios)
    for b, s in enumerate(scenarios):
        np.testing.assert_array_equal(together.final_state[b], run_batch([s]).final_state[0])
        ref = reference_solve(s, samples_per_second=4000)
        np.testing.assert_allclose(together.peaks["midspan_disp_max"][b],
                                   ref.peaks["midspan_disp_max"], rtol=1e-4)
        np.testing.assert_allclose(together.tmd_stroke_max[b], np.abs(ref.tmd_stroke).max(axis=1),
                                   rtol=1e-4)


def test_condition_is_scale_free_and_speeds_share_one_decomposition():
    # a short stiff bridge with many modes: raw eigenvectors look ill-conditioned (units),
    # the balanced ones do not, so it stays on the exact path
    stiff = _scenario(50.0, [], bridge={"length": 10.0, "n_modes": 30})
    assert _propagators([stiff]).exact.all()
    speeds = [_scenario(v) for v in np.linspace(20.0, 200.0, 20)]
    fp = _propagators(speeds)
    assert fp.exact.shape == (1,) and fp.vinv.shape[0] == 1  # one copy for 20 speeds
    assert np.all(fp.index == 0) and fp.vehicle.shape[0] == 20
