"""Exact moving-force trains (vbi.engine.moving_force.run_force_trains).

Validates, each against something independent of the solver:
- one axle on an undamped deck: the whole history against Fryba's closed form (REFERENCES.md)
  to 1e-9 of the peak, and the DAF table of REFERENCES.md to 2e-4; the undamped resonant
  case (Omega_1 = omega_1, where the step formula needs its limit) against the closed-form
  limit (sin wt - wt cos wt) / (2 w^2) to 1e-9;
- the paper's bridge under one moving force against the RK4 kernel
  (vbi.engine.batch.run_kernel) within its documented accuracy (displacement 1e-4, acceleration 1e-3);
- superposition: a train equals the sum of its axles' single-force responses shifted by
  offset / v, to 1e-6 of the peak (deck displacement, acceleration, TMD displacement);
- a deck with two TMDs (one damped, one not) under a train: histories and final state
  against scipy DOP853 (rtol 1e-12) of the same linear system written as M, C, K here;
- the state is exact whatever the output step (final state equal to 1e-10 at 2.5 and 80
  samples per period) and the peaks converge as the step shrinks (observed order > 3 for
  displacements, > 2 for accelerations);
- resonance: HSLM-A3 (D = 20 m) on a 20 m span, peak mid-span acceleration against speed
  peaks at v = f_1 D / i, i = 1, 2, 3, within one step (0.25 m/s) of the grid;
- cancellation (Yang, Yau & Hsu, Eng. Struct. 19 (1997) 936-944): at v = f_1 D the
  free vibration left by every axle vanishes when L / D = (2k - 1) / 2, k >= 2
  (L / D = 1.5, 2.5 here), so the mode-1 resonance does not build up;
- bad input raises ConfigError naming the argument.
"""

import itertools
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

from vbi.config import scenario_from_config
from vbi.engine.batch import run_kernel
from vbi.engine.moving_force import grouped_arguments, run_force_trains
from vbi.errors import ConfigError
from vbi.model import GRAVITY, Bridge

CONF = Path(__file__).resolve().parents[1] / "vbi" / "conf" / "vehicle"
# a 20 m simply supported railway deck (f_1 = 4.97 Hz), as in benchmarks/bench_trains.py
SPAN, EI, MU = 20.0, 2.4e10, 15000.0


def hslm(k):
    axles = yaml.safe_load((CONF / f"hslm_a{k}.yaml").read_text())["axles"]
    return np.array([a["offset"] for a in axles]), np.array([a["load"] for a in axles])


def run(speed, offsets, loads, *, length=SPAN, ei=EI, mu=MU, zeta=0.0, n=1, tmd=None,
        points=(0.5,), free_vibration=0.0, **kw):
    """run_force_trains on B = len(speed) scenarios of one deck and one train."""
    speed = np.atleast_1d(np.asarray(speed, dtype=float))
    nb = speed.size
    zeta = np.broadcast_to(np.asarray(zeta, dtype=float), (n,))
    tmd = np.zeros((4, 0)) if tmd is None else np.asarray(tmd, dtype=float)
    return run_force_trains(**grouped_arguments(dict(
        length=np.full(nb, length), flexural_rigidity=np.full(nb, ei),
        mass_per_length=np.full(nb, mu), damping_ratio=np.tile(zeta, (nb, 1)), speed=speed,
        axle_offset=np.tile(offsets, (nb, 1)), axle_load=np.tile(loads, (nb, 1)),
        tmd_span_fraction=np.tile(tmd[0], (nb, 1)), tmd_mass=np.tile(tmd[1], (nb, 1)),
        tmd_stiffness=np.tile(tmd[2], (nb, 1)), tmd_damping=np.tile(tmd[3], (nb, 1)),
        points=np.asarray(points, dtype=float), free_vibration=np.full(nb, free_vibration),
        **kw)))


def frequencies(n, length=SPAN, ei=EI, mu=MU):
    j = np.arange(1, n + 1)
    return (j * np.pi / length) ** 2 * np.sqrt(ei / mu)


# ------------------------------------------------------------------ one axle, closed form


def fryba(t, v, n, length=SPAN, ei=EI, mu=MU, load=1.0, x=0.5):
    """Deflection (z up) at x L of the undamped beam under one force, forced then free."""
    j = np.arange(1, n + 1)
    w = frequencies(n, length, ei, mu)
    big = j * np.pi * v / length
    amp = 2.0 * load / (mu * length) / (w**2 - big**2)
    te = length / v
    tt = np.minimum(t, te)[:, None]
    eta = amp * (np.sin(big * tt) - big / w * np.sin(w * tt))
    e0 = amp * (np.sin(big * te) - big / w * np.sin(w * te))
    d0 = amp * (big * np.cos(big * te) - big * np.cos(w * te))
    tf = np.maximum(t - te, 0.0)[:, None]
    eta = np.where(t[:, None] <= te, eta, e0 * np.cos(w * tf) + d0 / w * np.sin(w * tf))
    return -eta @ np.sin(j * np.pi * x)


def test_one_axle_history_equals_fryba_closed_form():
    n, v = 30, 0.25 * 2 * frequencies(1)[0] / (2 * np.pi) * SPAN
    top = frequencies(n)[-1] / (2 * np.pi) * 1.001  # every mode in the outputs
    r = run([v], [0.0], [1.0], n=n, free_vibration=0.3, histories=True, max_frequency=top)
    t = r["time"][0]
    w = fryba(t, v, n)
    assert t[-1] == pytest.approx(SPAN / v + 0.3, rel=1e-12)
    assert np.abs(r["deck_disp"][0][:, 0] - w).max() < 1e-9 * np.abs(w).max()


DAF_TABLE = [(0.1, 1.0965), (0.25, 1.2576), (0.5, 1.7054), (0.617, 1.7317)]


def test_daf_table_of_references():
    """REFERENCES.md's DAF (max over the forced and the free phase), paper bridge, 30 modes."""
    br = Bridge(damping=0.0, n_modes=30)
    speeds = [a * 2 * br.frequencies[0] * br.length for a, _ in DAF_TABLE]
    r = run(speeds, [0.0], [1.0], length=br.length, ei=br.flexural_rigidity,
            mu=br.mass_per_length, n=30, free_vibration=1 / br.frequencies[0],
            max_frequency=br.frequencies[-1] * 1.001)
    daf = r["deck_disp_max"][:, 0] / br.static_midspan_deflection(1.0)
    np.testing.assert_allclose(daf, [d for _, d in DAF_TABLE], rtol=2e-4)


def test_undamped_resonant_limit():
    """Omega_1 = omega_1 (v = 2 f_1 L): eta = (2P / mu L) (sin wt - wt cos wt) / (2 w^2)."""
    w = frequencies(1)[0]
    v = w * SPAN / np.pi
    r = run([v], [0.0], [1.0], n=1, histories=True)
    t = r["time"][0]
    eta = 2.0 / (MU * SPAN) * (np.sin(w * t) - w * t * np.cos(w * t)) / (2 * w**2)
    assert np.abs(r["deck_disp"][0][:, 0] + eta).max() < 1e-9 * np.abs(eta).max()


# ------------------------------------------------------------------ today's RK4 engine


@pytest.mark.parametrize("speed", [42.16, 90.0])
def test_against_rk4_engine(speed):
    """The paper's bridge (c_eq = 1750, 2 modes) under its quarter car's weight as a force,
    against the RK4 kernel (run_batch itself now sends moving forces to this solver)."""
    scenario = scenario_from_config({"vehicle": {"model": "moving_force", "speed": speed},
                                     "solver": {"free_vibration": 3.0}})
    ds = {k: v[0] for k, v in run_kernel([scenario]).peaks.items()}
    br = Bridge()
    zeta = br.damping / (2 * br.mass_per_length * br.angular_frequencies)
    r = run([speed], [0.0], [2172.0 * GRAVITY], length=br.length, ei=br.flexural_rigidity,
            mu=br.mass_per_length, zeta=zeta, n=2, free_vibration=3.0)
    assert r["deck_disp_max"][0, 0] == pytest.approx(float(ds["midspan_disp_max"]), rel=1e-4)
    assert r["deck_acc_max"][0, 0] == pytest.approx(float(ds["midspan_acc_max"]), rel=1e-3)


# ------------------------------------------------------------------ superposition


def test_train_is_the_sum_of_shifted_single_axles():
    v, h = 25.0, 1e-3
    # offsets on the sample grid (multiples of v h = 0.025 m), so that shifts are whole rows
    offsets = np.array([0.0, 3.0, 14.0, 17.0, 20.525])
    loads = np.array([170e3, 170e3, 150e3, 200e3, 120e3])
    tmd = [[0.5], [5000.0], [5000.0 * (2 * np.pi * 4.8) ** 2], [2000.0]]
    common = {"n": 3, "zeta": 0.02, "tmd": tmd, "points": (0.5, 0.25), "dt": h,
              "histories": True}
    total = (offsets[-1] + SPAN) / v + 0.5  # every run ends at the same time
    train = run([v], offsets, loads, free_vibration=0.5, **common)
    single = run([v], [0.0], [1.0], free_vibration=total - SPAN / v, **common)
    assert train["dt"][0] == pytest.approx(h, rel=1e-12)
    assert single["dt"][0] == pytest.approx(h, rel=1e-12)
    for key in ("deck_disp", "deck_acc", "tmd_disp"):
        one = single[key][0]
        rows = one.shape[0]
        summed = np.zeros_like(one)
        for o, p in zip(offsets, loads, strict=True):
            k = round(o / (v * h))
            summed[k:] += p * one[:rows - k]
        got = train[key][0]
        assert got.shape == summed.shape
        assert np.abs(got - summed).max() < 1e-6 * np.abs(summed).max(), key


# ------------------------------------------------------------------ TMDs against DOP853


def reference_linear(speed, offsets, loads, n, zeta, tmd, t_eval, points):
    """DOP853 of M y'' + C y' + K y = f(t), y = [eta, z], built here from the physics."""
    frac, mt, kt, ct = (np.asarray(a, dtype=float) for a in tmd)
    m = frac.size
    j = np.arange(1, n + 1)
    w = frequencies(n)
    big_n = MU * SPAN / 2
    phi = np.sin(np.pi * np.outer(frac, j))  # (m, n)
    mass = np.diag(np.concatenate([np.full(n, big_n), mt]))
    stiff = np.zeros((n + m, n + m))
    damp = np.zeros((n + m, n + m))
    stiff[:n, :n] = np.diag(big_n * w**2) + phi.T @ np.diag(kt) @ phi
    damp[:n, :n] = np.diag(2 * zeta * big_n * w) + phi.T @ np.diag(ct) @ phi
    stiff[:n, n:], stiff[n:, :n], stiff[n:, n:] = -phi.T * kt, -(kt[:, None] * phi), np.diag(kt)
    damp[:n, n:], damp[n:, :n], damp[n:, n:] = -phi.T * ct, -(ct[:, None] * phi), np.diag(ct)
    inv_m = np.linalg.inv(mass)
    size = n + m

    def force(t):
        f = np.zeros(size)
        x = speed * t - offsets
        on = (x >= 0) & (x <= SPAN)
        f[:n] = -(loads[on][:, None] * np.sin(np.pi * np.outer(x[on], j) / SPAN)).sum(axis=0)
        return f

    def rhs(t, y):
        return np.concatenate([y[size:], inv_m @ (force(t) - damp @ y[size:] - stiff @ y[:size])])

    events = np.unique(np.concatenate([[0.0, t_eval[-1]], offsets / speed,
                                       (offsets + SPAN) / speed]))
    events = events[events <= t_eval[-1]]
    y = np.zeros(2 * size)
    states = np.zeros((t_eval.size, 2 * size))
    for a, b in itertools.pairwise(events):
        sel = (t_eval >= a) & (t_eval <= b)
        sol = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-12, atol=1e-16,
                        dense_output=True)
        states[sel] = sol.sol(t_eval[sel]).T
        y = sol.y[:, -1]
    phi_p = np.sin(np.pi * np.outer(points, j))
    acc = np.array([rhs(t, s)[size:size + n] for t, s in zip(t_eval, states, strict=True)])
    return {"deck_disp": states[:, :n] @ phi_p.T, "deck_acc": acc @ phi_p.T,
            "tmd_disp": states[:, n:size], "final": y}


def test_tmds_against_dop853():
    offsets = np.array([0.0, 2.5, 17.5, 20.0])
    loads = np.array([180e3, 180e3, 160e3, 160e3])
    f1 = frequencies(1)[0] / (2 * np.pi)
    tmd = [[0.5, 0.3], [8000.0, 3000.0],
           [8000.0 * (2 * np.pi * 0.98 * f1) ** 2, 3000.0 * (2 * np.pi * 3.9 * f1) ** 2],
           [0.0, 900.0]]
    n, zeta, v, points = 3, 0.01, 70.0, (0.5, 0.3)
    r = run([v], offsets, loads, n=n, zeta=zeta, tmd=tmd, points=points, free_vibration=0.4,
            histories=True)
    t = r["time"][0]
    ref = reference_linear(v, offsets, loads, n, zeta, tmd, t, np.asarray(points))
    for key in ("deck_disp", "deck_acc", "tmd_disp"):
        span = np.abs(ref[key]).max()
        assert np.abs(r[key][0] - ref[key]).max() < 1e-8 * span, key
    # final state, [eta, eta', z, z'] against DOP853's [eta, z, eta', z']
    m = 2
    y = ref["final"]
    expect = np.concatenate([y[:n], y[n + m:2 * n + m], y[n:n + m], y[2 * n + m:]])
    scale = np.abs(expect).max()
    assert np.abs(r["final_state"][0] - expect).max() < 1e-8 * scale
    assert r["ok"].all()
    assert r["tmd_stroke_max"].shape == (1, 2)


# ------------------------------------------------------------------ step independence, order


def test_state_exact_at_any_step_and_peaks_converge():
    offsets, loads = hslm(3)
    speeds = [60.0, 99.4]
    common = {"n": 3, "zeta": 0.01, "free_vibration": 0.5}
    ref = run(speeds, offsets, loads, samples_per_period=640, **common)
    err_d, err_a = [], []
    spp = [5.0, 10.0, 20.0]
    for s in [2.5, *spp, 80.0]:
        r = run(speeds, offsets, loads, samples_per_period=s, **common)
        scale = np.abs(ref["final_state"]).max()
        assert np.abs(r["final_state"] - ref["final_state"]).max() < 1e-10 * scale
        if s in spp:
            err_d.append(np.abs(r["deck_disp_max"] / ref["deck_disp_max"] - 1).max())
            err_a.append(np.abs(r["deck_acc_max"] / ref["deck_acc_max"] - 1).max())
    order_d = -np.polyfit(np.log(spp), np.log(err_d), 1)[0]
    order_a = -np.polyfit(np.log(spp), np.log(err_a), 1)[0]
    assert order_d > 3.0, (err_d, order_d)
    assert order_a > 2.0, (err_a, order_a)
    assert err_d[-1] < 1e-7 and err_a[-1] < 1e-4  # the default, 20 samples per period


# ------------------------------------------------------------------ resonance, cancellation


def test_hslm_resonance_speeds():
    offsets, loads = hslm(3)  # D = 20 m
    step = 0.25
    speeds = np.arange(25.0, 125.0 + step / 2, step)
    r = run(speeds, offsets, loads, n=3, zeta=0.01, free_vibration=0.5)
    acc = r["deck_acc_max"][:, 0]
    f1 = frequencies(1)[0] / (2 * np.pi)
    for i in (1, 2, 3):
        v_i = f1 * 20.0 / i
        window = np.abs(speeds - v_i) < 0.1 * v_i
        best = speeds[window][np.argmax(acc[window])]
        assert abs(best - v_i) <= step, (i, v_i, best)
        # a true resonance: the peak stands out of its +-10 % window
        assert acc[window].max() > 1.5 * acc[window][[0, -1]].max()


def test_cancellation_of_mode_1_resonance():
    """At v = f_1 D every axle leaves mode 1 at rest when L / D = 1.5 or 2.5 (cos(w L / 2v) = 0)
    and with the largest free vibration when L / D = 1."""
    offsets, loads = hslm(3)
    residual = {}
    for ratio in (1.0, 1.5, 2.5):
        length = ratio * 20.0
        w = frequencies(1, length=length)[0]
        r = run([w / (2 * np.pi) * 20.0], offsets, loads, length=length, n=1)
        eta, rate = r["final_state"][0]
        residual[ratio] = np.hypot(eta, rate / w) / (loads[0] * length**3 / (48 * EI))
    assert residual[1.0] > 10.0
    assert residual[1.5] < 1e-9
    assert residual[2.5] < 1e-9
    # damped, 3 modes: no resonance peak at f_1 D when L / D = 1.5, a sharp one at L / D = 1
    for ratio, peaked in ((1.0, True), (1.5, False)):
        length = ratio * 20.0
        v1 = frequencies(1, length=length)[0] / (2 * np.pi) * 20.0
        speeds = v1 * np.linspace(0.8, 1.2, 41)
        acc = run(speeds, offsets, loads, length=length, n=3, zeta=0.01,
                  free_vibration=0.5)["deck_acc_max"][:, 0]
        assert (np.argmax(acc) == 20) == peaked, (ratio, speeds[np.argmax(acc)] / v1)


# ------------------------------------------------------------------ bad input


def _good(**change):
    kw = {"length": [20.0], "flexural_rigidity": [EI], "mass_per_length": [MU],
          "damping_ratio": [[0.01, 0.01]], "speed": [50.0],
          "axle_offset": [[0.0, 3.0, 0.0]], "axle_load": [[1e5, 1e5, 0.0]],
          "tmd_span_fraction": [[0.5]], "tmd_mass": [[1e3]], "tmd_stiffness": [[1e6]],
          "tmd_damping": [[0.0]], "points": [0.5], "free_vibration": [0.1]}
    kw.update(change)
    return kw


@pytest.mark.parametrize("change, key", [
    ({"axle_offset": [[0.0, -3.0, 0.0]]}, "axle_offset[0, 1]"),
    ({"axle_offset": [[3.0, 0.0, 0.0]], "axle_load": [[1e5, 1e5, 1e5]]}, "axle_offset[0, 1]"),
    ({"axle_load": [[1e5, -1.0, 0.0]]}, "axle_load[0, 1]"),
    ({"axle_load": [[0.0, 0.0, 0.0]]}, "axle_load[0]"),
    ({"axle_offset": [[0.0, np.nan, 0.0]]}, "axle_offset[0, 1]"),
    ({"speed": [0.0]}, "speed[0]"),
    ({"length": [-1.0]}, "length[0]"),
    ({"damping_ratio": [[0.01, 1.0]]}, "damping_ratio[0, 1]"),
    ({"damping_ratio": [0.01, 0.01]}, "damping_ratio"),
    ({"tmd_span_fraction": [[1.5]]}, "tmd_span_fraction[0, 0]"),
    ({"tmd_mass": [[0.0]]}, "tmd_mass[0, 0]"),
    ({"tmd_damping": [[-1.0]]}, "tmd_damping[0, 0]"),
    ({"points": [0.5, 1.2]}, "points[1]"),
    ({"free_vibration": [-0.1]}, "free_vibration[0]"),
    ({"axle_load": [[1e5, 1e5]]}, "axle_load"),
    ({"dt": 0.0}, "dt[0]"),
    ({"max_frequency": -5.0}, "max_frequency"),
])
def test_bad_input_names_the_argument(change, key):
    with pytest.raises(ConfigError) as err:
        run_force_trains(**grouped_arguments(_good(**change)))
    assert err.value.key == key


def test_padding_is_ignored():
    """Zero-load padding (any offset) changes nothing."""
    base = run_force_trains(**grouped_arguments(_good()))
    padded = run_force_trains(**grouped_arguments(_good(axle_offset=[[0.0, 3.0, 0.0, 99.0]],
                                      axle_load=[[1e5, 1e5, 0.0, 0.0]])))
    for key in ("deck_disp_max", "deck_acc_max", "tmd_stroke_max", "final_state"):
        np.testing.assert_array_equal(base[key], padded[key])


def test_defective_structure_is_flagged_not_fatal():
    """A critically damped TMD at a support (decoupled, a double eigenvalue) cannot be
    diagonalised: that scenario is ok=False with NaN outputs; the others in the batch are not
    touched."""
    mt, kt = 1000.0, 1.0e6
    good = run_force_trains(**grouped_arguments(_good()))
    kw = _good(length=[20.0, 20.0], flexural_rigidity=[EI, EI], mass_per_length=[MU, MU],
               damping_ratio=[[0.01, 0.01]] * 2, speed=[50.0, 50.0],
               axle_offset=[[0.0, 3.0, 0.0]] * 2, axle_load=[[1e5, 1e5, 0.0]] * 2,
               tmd_span_fraction=[[0.5], [0.0]], tmd_mass=[[1e3], [mt]],
               tmd_stiffness=[[1e6], [kt]], tmd_damping=[[0.0], [2 * np.sqrt(kt * mt)]],
               free_vibration=[0.1, 0.1])
    both = run_force_trains(**grouped_arguments(kw))
    assert both["ok"].tolist() == [True, False]
    assert np.isnan(both["deck_disp_max"][1]).all()
    np.testing.assert_array_equal(both["deck_disp_max"][0], good["deck_disp_max"][0])
