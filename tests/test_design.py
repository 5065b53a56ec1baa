"""TMD design (vbi.design, vbi-tune, vbi.analysis.tmd).

Validates:
- the optimiser recovers Den Hartog's optimum on the harmonic single-mode case from a
  start far from it (frequency ratio within 1 %, damping ratio within 10 %, worst peak
  at most sqrt(1 + 2/mu) + 0.5 %);
- one engine-envelope evaluation (cases x speeds, two scenario structures in one call
  of the envelope) gives the same peaks as vbi.simulate of each point, also for cases
  made from a sweep grid;
- the written layout YAML resolves back to the designed devices;
- the shipped layouts: paper_tuned is the paper's masses and positions Den Hartog tuned;
  mtmd_mode1's harmonic peak is the one its file and docs/tmd.md quote, below a single
  Den Hartog TMD of the same total mass;
- the envelope report: envelope = max over the other dims, reduction in percent;
- vbi-tune end to end (files written, the YAML is a valid layout), and bad input: one
  line on stderr, exit 2, nothing written.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

import vbi
from vbi.cli.tune import main as tune_main
from vbi.config import resolve, scenario_from_resolved
from vbi.design import (
    EngineEnvelope,
    HarmonicEnvelope,
    OneDevice,
    cases_from_axes,
    layout_yaml,
    optimise,
    worst,
)
from vbi.errors import ConfigError
from vbi.tuning import den_hartog, den_hartog_peak

CONF = Path(__file__).resolve().parent.parent / "vbi" / "conf" / "tmd"
SINGLE_MODE = {"bridge": {"n_modes": 1, "damping": 0.0}}


def layout(name):
    """A conf/tmd option as Hydra reads it (YAML 1.2 numbers: 1.0e4 is a float)."""
    from omegaconf import OmegaConf

    return OmegaConf.to_container(OmegaConf.load(CONF / f"{name}.yaml"))


@pytest.mark.parametrize(("mass_ratio", "span_fraction"), [(0.01, 0.5), (0.05, 0.5), (0.02, 0.3)])
def test_optimiser_recovers_den_hartog(mass_ratio, span_fraction):
    device = {"span_fraction": span_fraction, "mass_ratio": mass_ratio,
              "tune": {"mode": 1, "rule": "den_hartog"}}
    envelope = HarmonicEnvelope({**SINGLE_MODE, "tmd": {"devices": [device]}})
    design = OneDevice((device,), envelope.bridge)
    result = optimise(envelope, design, start=[1.0, 0.02])
    ratio, zeta = den_hartog(mass_ratio)
    assert result.design["frequency_ratio"] == pytest.approx(ratio, rel=0.01)
    assert result.design["damping_ratio"] == pytest.approx(zeta, rel=0.10)
    assert result.value <= 1.005 * den_hartog_peak(mass_ratio)
    assert result.value == worst(envelope(result.layout))


def test_engine_envelope_is_the_engine_per_point():
    device = {"span_fraction": 0.4, "mass": 2.0e4, "tune": {"mode": 1, "rule": "den_hartog"}}
    cases = [{}, {"vehicle": {"model": "moving_force", "mass": 4.0e4}}]
    speeds = [50.0, 90.0]
    envelope = EngineEnvelope({"tmd": {"devices": [device]}}, speeds, cases,
                              target="midspan_disp_max")
    got = envelope(envelope.base_devices)
    assert got.shape == (2, 2)
    for i, case in enumerate(cases):
        for j, v in enumerate(speeds):
            cfg = {"tmd": {"devices": [device]}, "vehicle": {**case.get("vehicle", {}),
                                                            "speed": v}}
            assert got[i, j] == pytest.approx(float(vbi.simulate(cfg)["midspan_disp_max"]),
                                              rel=1e-12)


def test_cases_from_a_sweep_grid():
    device = {"span_fraction": 0.5, "mass_ratio": 0.01, "tune": {"mode": 1, "rule": "den_hartog"}}
    config = {"vehicle": {"model": "moving_force"}, "tmd": {"devices": [device]}}
    cases = cases_from_axes(config, {"vehicle": {"mass": [1.0e4, 3.0e4]},
                                     "bridge": {"n_modes": [1, 2]}})
    assert [(c["vehicle"]["mass"], c["bridge"]["n_modes"]) for c in cases] == [
        (1.0e4, 1), (1.0e4, 2), (3.0e4, 1), (3.0e4, 2)]
    envelope = EngineEnvelope(config, [70.0], cases, target="midspan_disp_max")
    got = envelope(envelope.base_devices)[:, 0]
    want = [float(vbi.simulate({**config, "vehicle": {"model": "moving_force", "mass": m,
                                                       "speed": 70.0},
                                "bridge": {"n_modes": n}})["midspan_disp_max"])
            for m, n in ((1.0e4, 1), (1.0e4, 2), (3.0e4, 1), (3.0e4, 2))]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    with pytest.raises(ConfigError, match=r"sweep\.axes\.vehicle\.speed"):
        cases_from_axes(config, {"vehicle": {"speed": [60, 90]}})


def test_layout_yaml_resolves_to_the_design():
    devices = [{"span_fraction": 0.3, "mass": 1.0e4,
                "tune": {"mode": 1, "frequency_ratio": 0.97, "damping_ratio": 0.05}},
               {"span_fraction": 0.75, "mass": 1.0e4, "stiffness": 280401.59, "damping": 0.0}]
    bridge = scenario_from_resolved(resolve()).bridge
    text = layout_yaml("designed", devices, bridge, ["a header"])
    section = yaml.safe_load(text)
    assert section["name"] == "designed" and text.startswith("# a header\n")
    tmds = scenario_from_resolved(resolve({"tmd": section})).tmds
    w = 0.97 * bridge.angular_frequencies[0]
    assert tmds[0].stiffness == pytest.approx(1.0e4 * w**2, rel=1e-12)
    assert tmds[0].damping == pytest.approx(2 * 0.05 * 1.0e4 * w, rel=1e-12)
    assert tmds[1].stiffness == 280401.59


def test_paper_tuned_is_the_paper_den_hartog_tuned():
    paper, tuned = layout("paper"), layout("paper_tuned")
    s = scenario_from_resolved(resolve({"tmd": tuned}))
    f = s.bridge.frequencies
    ratio, zeta = den_hartog(0.01)  # 10 t on N_j = 1000 t at an antinode
    for tmd, plain, mode in zip(s.tmds, paper["devices"], (2, 1, 2), strict=True):
        assert (tmd.span_fraction, tmd.mass) == (plain["span_fraction"], plain["mass"])
        assert tmd.frequency == pytest.approx(ratio * f[mode - 1], rel=1e-12)
        assert tmd.damping / (2 * tmd.mass * 2 * np.pi * tmd.frequency) == pytest.approx(zeta)


def test_spread_layout_beats_one_den_hartog_tmd():
    envelope = HarmonicEnvelope(SINGLE_MODE, ratios=np.linspace(0.7, 1.3, 6001))
    peak = worst(envelope(layout("mtmd_mode1")["devices"]))
    assert peak == pytest.approx(8.40, abs=0.01)  # the figure conf/tmd/mtmd_mode1.yaml quotes
    assert peak < 0.85 * den_hartog_peak(0.02)


def test_tmd_envelope_and_reduction():
    from vbi.analysis.tmd import plot_tmd_envelope, tmd_envelope

    acc = np.array([[[2.0, 4.0], [1.0, 3.5]], [[1.0, 3.0], [0.5, 1.0]]])  # (tmd, case, speed)
    ds = xr.Dataset({"midspan_acc_max": (("tmd", "case", "speed"), acc,
                                         {"units": "m/s^2", "long_name": "acc"})},
                    coords={"tmd": ["none", "tuned"], "speed": [50.0, 90.0], "case": [0, 1]})
    table = tmd_envelope(ds)
    np.testing.assert_allclose(table["envelope"].values, [[2.0, 4.0], [1.0, 3.0]])
    np.testing.assert_allclose(table["reduction"].sel(tmd="tuned").values, [50.0, 25.0])
    fig = plot_tmd_envelope(ds, limit=3.5)
    top = fig.axes[0]
    assert any(np.allclose(line.get_ydata(), 3.5) for line in top.get_lines())
    with pytest.raises(ValueError, match="reference='paper'"):
        tmd_envelope(ds, reference="paper")


def test_vbi_tune_end_to_end(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert tune_main(["tmd=tuned_midspan", "vehicle.model=moving_force", "bridge.n_modes=1",
                      "--speeds", "40,60,80", "--max-evaluations", "8", "--name", "opt"]) == 0
    out = capsys.readouterr()
    assert "vbi-tune: [8]" in out.err or "vbi-tune: [7]" in out.err
    lines = out.out.splitlines()
    assert lines[0].startswith("vbi-tune: optimum frequency_ratio=")
    files = sorted(p.name for p in (tmp_path / "results" / "tune").iterdir())
    assert files == ["opt.yaml", "opt_convergence.png", "opt_envelope.png"]
    text = (tmp_path / "results" / "tune" / "opt.yaml").read_text()
    assert text.startswith("# written by vbi-tune tmd=tuned_midspan vehicle.model=moving_force")
    section = yaml.safe_load(text)
    assert section["name"] == "opt"
    ds = vbi.simulate({"tmd": section, "vehicle": {"model": "moving_force"},
                       "bridge": {"n_modes": 1}})
    ratio = float(lines[0].split("frequency_ratio=")[1].split(",")[0])
    f_t = math.sqrt(float(ds["tmd_stiffness"][0]) / float(ds["tmd_mass"][0])) / (2 * math.pi)
    assert f_t == pytest.approx(ratio * float(ds["frequency"][0]), rel=1e-5)


@pytest.mark.parametrize(("args", "expected"), [
    (["tmd=none"], "device=0: the layout has 0 devices"),
    (["tmd=paper"], "tmd.devices[0].tune=None: the designed device needs"),
    (["tmd=tuned_midspan", "--device", "2"], "device=2: the layout has 1 devices"),
    (["tmd=tuned_midspan", "--speeds", "linspace(1,2,0)"], "--speeds='linspace(1,2,0)'"),
    (["tmd=tuned_midspan", "--speeds", "fast"], "--speeds='fast': must be"),
    (["tmd=tuned_midspan", "--target", "comfort"], "target='comfort': must be a peak variable"),
    (["tmd=tuned_midspan", "tmd.devices.0.tune.mode=3"], "tmd.devices[0].tune.mode=3"),
    (["tmd=tuned_midspan", "tmd.devices.0.mass_ratio=-0.01"], "tmd.devices[0].mass_ratio=-0.01"),
    (["tmd=tuned_midspan", "--cases", "missing.yaml"], "--cases='missing.yaml': cannot read"),
    (["tmd=tuned_midspan", "--bogus"], "unrecognized arguments: --bogus"),
    (["tmd=nope"], "tmd=nope: In 'config': Could not find 'tmd/nope'"),
    (["tmd=tuned_midspan", "--vehicles", "no_such_train"], "--vehicles='no_such_train': "),
])
def test_vbi_tune_bad_input_is_one_line_and_writes_nothing(tmp_path, monkeypatch, capsys, args,
                                                           expected):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        tune_main(args)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("vbi-tune: error: ") and err.count("\n") == 1, err
    assert expected in err, err
    assert list(tmp_path.iterdir()) == []
