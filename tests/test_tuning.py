"""TMD tuning rules (vbi.tuning) resolved where scenarios are built.

Validates, against closed forms and independent numerics:
- Den Hartog through the rule: a device given as ``mass_ratio`` (or ``mass``) and
  ``tune: {mode: 1, rule: den_hartog}`` limits the steady-state amplification of an
  undamped single mode under a harmonic force to sqrt(1 + 2/mu) within 2 %, at
  mid-span and off the antinode (the steady state from the engine's system matrices,
  as in test_den_hartog.py);
- Warburton's rule is the minimum of the primary's displacement variance under white
  noise (integrated numerically over frequency, minimised with scipy);
- a placement sweep through the sweep grid (``tmd.devices.0.span_fraction``) keeps the
  device tuned to the mode at every position, and its peak amplification is smallest at
  the antinode of the tuned mode (a fixed-stiffness device moved there is detuned);
- the resolved mass, stiffness and damping are in the dataset and in the sweep store;
- bad input (both stiffness and tune, a mode above n_modes, a node of the tuned mode,
  mass_ratio <= 0): a ConfigError naming key and value; on the command line one line,
  exit 2, nothing written.
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from scipy.optimize import minimize

import vbi
from vbi.cli.sweep import main as sweep_main
from vbi.config import resolve, scenario_from_config, scenario_from_resolved
from vbi.design import HarmonicEnvelope
from vbi.errors import ConfigError
from vbi.model import Bridge
from vbi.sweep.plan import build_plan
from vbi.tuning import den_hartog, den_hartog_peak, warburton

SINGLE_MODE = {"n_modes": 1, "damping": 0.0}


def tuned(span_fraction=0.5, mode=1, rule="den_hartog", **mass):
    mass = mass or {"mass_ratio": 0.01}
    return {"span_fraction": span_fraction, **mass, "tune": {"mode": mode, "rule": rule}}


def peak_amplification(envelope, scenario):
    """Largest steady-state amplification, refined around the grid's maximum."""
    amp = envelope.response(scenario)
    i = int(np.argmax(amp))
    fine = HarmonicEnvelope({"bridge": SINGLE_MODE}, ratios=np.linspace(
        envelope.ratios[max(i - 1, 0)], envelope.ratios[min(i + 1, amp.size - 1)], 401))
    return float(fine.response(scenario).max())


@pytest.mark.parametrize("mass_ratio", [0.01, 0.05])
@pytest.mark.parametrize("span_fraction", [0.5, 0.3])
@pytest.mark.parametrize("given", ["mass_ratio", "mass"])
def test_den_hartog_rule_limits_the_harmonic_peak(mass_ratio, span_fraction, given):
    bridge = Bridge(**{**resolve()["bridge"], **SINGLE_MODE})
    phi = math.sin(math.pi * span_fraction)
    mass = {"mass_ratio": mass_ratio} if given == "mass_ratio" else \
        {"mass": mass_ratio * bridge.modal_mass / phi**2}
    s = scenario_from_config({"bridge": SINGLE_MODE, "tmd": {"devices": [
        tuned(span_fraction, **mass)]}})
    (tmd,) = s.tmds
    # the rule's numbers, written out independently of vbi.tuning
    m_t = mass_ratio * bridge.modal_mass / phi**2
    w_t = bridge.angular_frequencies[0] / (1 + mass_ratio)
    zeta = math.sqrt(3 * mass_ratio / (8 * (1 + mass_ratio) ** 3))
    assert tmd.mass == pytest.approx(m_t, rel=1e-12)
    assert tmd.stiffness == pytest.approx(m_t * w_t**2, rel=1e-12)
    assert tmd.damping == pytest.approx(2 * zeta * m_t * w_t, rel=1e-12)
    envelope = HarmonicEnvelope({"bridge": SINGLE_MODE})
    assert peak_amplification(envelope, s) == pytest.approx(math.sqrt(1 + 2 / mass_ratio),
                                                            rel=0.02)


@pytest.mark.parametrize("mass_ratio", [0.01, 0.05])
def test_warburton_rule_minimises_the_white_noise_variance(mass_ratio):
    ratios = np.linspace(1e-3, 4.0, 60001)
    envelope = HarmonicEnvelope({"bridge": SINGLE_MODE}, ratios=ratios)

    def variance(x):
        device = {"span_fraction": 0.5, "mass_ratio": mass_ratio,
                  "tune": {"mode": 1, "frequency_ratio": x[0], "damping_ratio": x[1]}}
        return float(np.trapezoid(envelope([device])[0] ** 2, ratios))

    best = minimize(variance, [1.0, 0.1], method="Nelder-Mead",
                    options={"xatol": 1e-6, "fatol": 1e-12, "maxfev": 2000}).x
    ratio, zeta = warburton(mass_ratio)
    assert best[0] == pytest.approx(ratio, rel=2e-3)
    assert best[1] == pytest.approx(zeta, rel=2e-2)
    # and it is not Den Hartog's (the two optima differ by more than the tolerance)
    assert abs(den_hartog(mass_ratio)[1] - zeta) > 0.1 * zeta


def placement_plan(device, values="linspace(0.1,0.9,9)"):
    return build_plan({"bridge": SINGLE_MODE, "tmd": {"devices": [device]},
                       "sweep": {"axes": {"tmd": {"devices": {"0": {"span_fraction": values}}}}}},
                      lambda group, option: {})


def test_placement_sweep_keeps_the_tuning_and_is_best_at_the_antinode():
    mass = 2.0e4  # 2 % of N_1 at mid-span; the mass ratio falls as sin^2 off it
    plan = placement_plan(tuned(0.5, mass=mass))
    grid = plan.grid
    scenarios = grid.scenarios(grid.chunk_region(0))
    x = np.asarray(grid.axes[0].values)
    bridge = scenarios[0].bridge
    envelope = HarmonicEnvelope({"bridge": SINGLE_MODE})
    peaks = np.array([peak_amplification(envelope, s) for s in scenarios])
    mu = mass * np.sin(np.pi * x) ** 2 / bridge.modal_mass
    for s, m in zip(scenarios, mu, strict=True):
        (tmd,) = s.tmds
        assert tmd.frequency == pytest.approx(bridge.frequencies[0] / (1 + m), rel=1e-12)
    np.testing.assert_allclose(peaks, np.sqrt(1 + 2 / mu), rtol=0.02)
    assert x[np.argmin(peaks)] == 0.5
    assert np.all(np.diff(peaks[: 5]) < 0) and np.all(np.diff(peaks[4:]) > 0)
    # the same device with its mid-span stiffness frozen is detuned when moved
    fixed = scenarios[4].tmds[0]
    plain = {"span_fraction": 0.5, "mass": fixed.mass, "stiffness": fixed.stiffness,
             "damping": fixed.damping}
    frozen = placement_plan(plain).grid
    frozen_peaks = np.array([peak_amplification(envelope, s)
                             for s in frozen.scenarios(frozen.chunk_region(0))])
    assert frozen_peaks[4] == pytest.approx(peaks[4], rel=1e-12)
    assert np.all(frozen_peaks[[0, 1, 7, 8]] > 1.2 * peaks[[0, 1, 7, 8]])


def test_resolved_constants_in_the_dataset():
    ds = vbi.simulate({"vehicle": {"model": "moving_force"}, "tmd": {"devices": [
        tuned(0.25, mode=2, mass=1.0e4), {"span_fraction": 0.5, "mass": 1.0e4,
                                          "stiffness": 17525.08}]}})
    s = scenario_from_resolved(resolve({"tmd": {"devices": [tuned(0.25, mode=2, mass=1.0e4)]}}))
    assert ds["tmd_stiffness"].values[0] == s.tmds[0].stiffness
    assert ds["tmd_stiffness"].values[1] == 17525.08
    assert ds["tmd_damping"].values.tolist() == [s.tmds[0].damping, 0.0]
    assert ds["tmd_mass"].attrs["units"] == "kg"
    f2 = ds["frequency"].values[1]
    assert np.sqrt(ds["tmd_stiffness"].values[0] / 1.0e4) / (2 * np.pi) == pytest.approx(
        f2 / 1.01, rel=1e-12)


def test_the_sweep_store_says_what_was_simulated(tmp_path, monkeypatch, capsys,
                                                  in_process_cluster):
    import xarray as xr

    monkeypatch.chdir(tmp_path)
    assert sweep_main(["tmd=tuned_midspan", "vehicle.model=moving_force", "bridge.n_modes=1",
                       "sweep.axes.vehicle.speed=[60]", "~sweep.axes.tmd",
                       "~sweep.axes.bridge", "~sweep.axes.controller",
                       "sweep.axes.tmd.devices.0.span_fraction=[0.2,0.5]",
                       "cluster.n_workers=1", "sweep.progress=false"]) == 0
    ds = xr.open_zarr(tmp_path / "results" / "sweep.zarr")
    k = ds["tmd_stiffness"].sel(speed=60.0, tmd_index=0).values
    m = ds["tmd_mass"].sel(speed=60.0, tmd_index=0).values
    w1 = 2 * np.pi * float(ds["frequency"].sel(mode=1))
    # mass ratio 0.01 to the effective modal mass N_1 / phi^2 at each position
    np.testing.assert_allclose(m, 0.01 * 1.0e6 / np.sin(np.pi * np.array([0.2, 0.5])) ** 2)
    np.testing.assert_allclose(k, m * (w1 / 1.01) ** 2, rtol=1e-12)
    assert (ds["status"].values == 1).all()


@pytest.mark.filterwarnings("ignore:Consolidated metadata")
def test_an_unfinished_store_of_an_older_vbi_is_refused(tmp_path, monkeypatch, capsys,
                                                        in_process_cluster):
    """A store without the TMD constants (an older vbi) and with pending scenarios."""
    import zarr

    monkeypatch.chdir(tmp_path)
    args = ["tmd=single_midspan", "vehicle.model=moving_force", "bridge.n_modes=1",
            "sweep.axes.vehicle.speed=[60,90]", "~sweep.axes.tmd", "~sweep.axes.bridge",
            "~sweep.axes.controller", "cluster.n_workers=1", "sweep.progress=false"]
    assert sweep_main(args) == 0
    path = tmp_path / "results" / "sweep.zarr"
    group = zarr.open_group(str(path), mode="r+")
    for name in ("tmd_mass", "tmd_stiffness", "tmd_damping"):
        del group[name]
    group["status"][0] = 0
    # an older vbi wrote no chunk records either: in a store with records, a missing
    # variable is damage to this vbi's store and is rebuilt (tests/test_store_urls.py)
    del group.attrs["integrity"]
    shutil.rmtree(path / ".vbi" / "chunks")
    zarr.consolidate_metadata(str(path))
    capsys.readouterr()
    before = sorted(p.relative_to(path) for p in path.rglob("*"))
    with pytest.raises(SystemExit) as exit_:
        sweep_main(args)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "was written by an older vbi (no tmd_mass, tmd_stiffness, " \
        "tmd_damping)" in err, err
    assert sorted(p.relative_to(path) for p in path.rglob("*")) == before


BAD = [
    ({"span_fraction": 0.5, "mass": 1e4, "stiffness": 1e5, "tune": {"mode": 1}},
     "tmd.devices[0].stiffness", "100000.0"),
    (tuned(0.5, mode=3), "tmd.devices[0].tune.mode", "3"),
    (tuned(0.5, mode=2), "tmd.devices[0].span_fraction", "0.5"),
    (tuned(0.5, mass_ratio=0.0), "tmd.devices[0].mass_ratio", "0.0"),
    (tuned(0.5, mass_ratio=-0.01), "tmd.devices[0].mass_ratio", "-0.01"),
    (tuned(0.5, rule="optimal"), "tmd.devices[0].tune.rule", "optimal"),
    ({"span_fraction": 0.5, "mass_ratio": 0.01, "tune": {"mode": 1}},
     "tmd.devices[0].tune.frequency_ratio", "None"),
    ({"span_fraction": 0.5, "mass_ratio": 0.01, "tune": {"mode": 1, "rule": "den_hartog",
                                                          "damping": 0.1}},
     "tmd.devices[0].tune.damping", "0.1"),
    ({"span_fraction": 0.5, "mass_ratio": 0.01, "stiffness": 1e5},
     "tmd.devices[0].mass_ratio", "0.01"),
]


@pytest.mark.parametrize(("device", "key", "value"), BAD)
def test_bad_tuning_names_key_and_value(device, key, value):
    with pytest.raises(ConfigError) as err:
        vbi.simulate({"tmd": {"devices": [device]}})
    assert err.value.key == key
    assert f"{key}={value}" in str(err.value) or f"{key}={value!r}" in str(err.value)


@pytest.mark.parametrize(("args", "expected"), [
    (["+tmd.devices.0.stiffness=1e5"], "tmd.devices[0].stiffness=100000.0: give either"),
    (["tmd.devices.0.tune.mode=3"], "tmd.devices[0].tune.mode=3: must be a mode number 1..bridge.n_modes=2"),
    (["tmd.devices.0.tune.mode=2"], "tmd.devices[0].span_fraction=0.5: is a node of mode 2"),
    (["tmd.devices.0.mass_ratio=0"], "tmd.devices[0].mass_ratio=0.0: must be a finite number > 0"),
    (["sweep.axes.tmd.devices.0.span_fraction=[0.25,1.0]"],
     "tmd.devices[0].span_fraction=1.0: is a node of mode 1"),
])
def test_bad_tuning_on_the_command_line(tmp_path, monkeypatch, capsys, args, expected):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        sweep_main(["sweep=smoke", "tmd=tuned_midspan", "~sweep.axes.tmd", "~sweep.axes.bridge",
                    *args])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("vbi-sweep: error: ") and err.count("\n") == 1, err
    assert expected in err, err
    assert list(tmp_path.iterdir()) == []


def test_den_hartog_closed_forms():
    """The rule functions against REFERENCES.md's formulas at one point (mu = 0.02)."""
    assert den_hartog(0.02) == pytest.approx((1 / 1.02, math.sqrt(0.06 / (8 * 1.02**3))))
    assert den_hartog_peak(0.02) == pytest.approx(math.sqrt(101.0))
