"""Tests for the vbi-report CLI (vbi.cli.report) on synthetic Zarr stores.

Validates: a full report (curve, envelope, convergence, peak-map and change PNGs,
summary.md with the critical-speed table and figure list, critical_speeds.csv,
index.html), the default output
directory, stores without a speed dimension, and that bad input (not a store,
missing variable, unknown dimension or label) exits with status 2 and exactly one
line on stderr, no traceback - also through a real subprocess.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from vbi.cli.report import default_out_dir, main

pytestmark = pytest.mark.filterwarnings(
    "ignore::zarr.errors.UnstableSpecificationWarning", "ignore::zarr.errors.ZarrUserWarning"
)

L = 100.0
F1 = np.pi / (2 * L**2) * np.sqrt(207e9 * 0.174 / 20000.0)
PEAKS = {
    "daf": "1",
    "midspan_acc_max": "m/s^2",
    "body_acc_max": "m/s^2",
    "body_acc_rms": "m/s^2",
    "midspan_disp_max": "m",
    "body_disp_max": "m",
    "suspension_stroke_max": "m",
    "actuator_force_max": "N",
}


def make_store(
    path: Path,
    dims: tuple[str, ...] = ("speed", "n_modes", "tmd", "controller"),
    drop: tuple[str, ...] = (),
) -> Path:
    """Write a small synthetic sweep store following the dataset contract."""
    coords = {
        "speed": np.linspace(10.0, 200.0, 39),
        "n_modes": np.array([1, 2, 4]),
        "tmd": np.array(["none", "paper"]),
        "controller": np.array(["passive", "fuzzy"]),
    }
    coords = {d: coords[d] for d in dims}
    shape = tuple(c.size for c in coords.values())
    grids = np.meshgrid(*coords.values(), indexing="ij")
    base = np.ones(shape)
    for d, g in zip(dims, grids, strict=True):
        if d == "speed":
            base = base * (
                1
                + 0.7 * np.exp(-(((g - 26.0) / 9.0) ** 2))
                + 0.3 * np.exp(-(((g - 84.3) / 12.0) ** 2))
            )
        elif d == "tmd":
            base = base * np.where(g == "paper", 0.9, 1.0)
        elif d == "controller":
            base = base * np.where(g == "fuzzy", 0.7, 1.0)
    data = {}
    for var, units in PEAKS.items():
        if var not in drop:
            data[var] = (
                dims,
                base * (1.0 if var == "daf" else 0.01),
                {"units": units, "long_name": var.replace("_", " ")},
            )
    status = np.ones(shape, "i1")
    status.flat[1] = 2
    for var in data:
        data[var][1].flat[1] = np.nan
    data["status"] = (
        dims,
        status,
        {"flag_values": [0, 1, 2], "flag_meanings": "pending done failed"},
    )
    data["tmd_stroke_max"] = (
        (*dims, "tmd_index"),
        np.repeat(base[..., None], 3, -1) * 0.1,
        {"units": "m", "long_name": "TMD stroke max"},
    )
    modes = np.arange(1, 5)
    f = F1 * modes**2
    data["frequency"] = ("mode", f, {"units": "Hz", "long_name": "natural frequency"})
    data["critical_speed_paper"] = ("mode", 2 * f * L, {"units": "m/s", "long_name": "2 f_j L"})
    data["critical_speed_resonance"] = (
        "mode",
        2 * f * L / modes,
        {"units": "m/s", "long_name": "2 f_j L / j"},
    )
    ds = xr.Dataset(
        data,
        coords={**coords, "mode": modes},
        attrs={
            "config": "bridge:\n  length: 100.0\n",
            "vbi_version": "0.1.0",
            "fingerprint": "f00",
        },
    )
    if "speed" in ds.coords:
        ds["speed"].attrs.update(units="m/s", long_name="vehicle speed")
    ds.to_zarr(path, consolidated=True)
    return path


@pytest.fixture
def store(tmp_path: Path) -> Path:
    return make_store(tmp_path / "sweep.zarr")


def test_full_report(store, tmp_path, capsys):
    out = tmp_path / "out"
    assert main([str(store), "--out", str(out)]) == 0
    pngs = sorted(p.name for p in out.glob("*.png"))
    for var in ("daf", "midspan_acc_max", "body_acc_max"):
        assert f"curves_{var}.png" in pngs
        assert f"envelope_{var}.png" in pngs
        assert f"convergence_{var}.png" in pngs
        assert f"map_{var}_speed_n_modes.png" in pngs
        assert f"map_{var}_tmd_controller.png" in pngs
        assert f"reduction_{var}_controller_fuzzy_vs_passive.png" in pngs
        assert f"reduction_{var}_tmd_paper_vs_none.png" in pngs
    assert all((out / p).stat().st_size > 5000 for p in pngs)
    assert (out / pngs[0]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    table = pd.read_csv(out / "critical_speeds.csv")
    assert set(table["variable"]) == {"daf", "midspan_acc_max", "body_acc_max"}
    daf = table[(table.variable == "daf") & table.is_global]
    assert len(daf) == 3 * 2 * 2  # one global peak per (n_modes, tmd, controller)
    assert np.allclose(daf["speed"], 26.0, atol=1.0)
    assert {"alpha", "paper_mode", "resonance_mode", "paper_offset"} <= set(table.columns)

    summary = (out / "summary.md").read_text()
    assert "| n_modes | tmd | controller | speed [m/s] | alpha | peak [1] |" in summary
    assert "2 failed" not in summary and "1 failed" in summary
    for p in pngs:
        assert f"[{p}]({p})" in summary
        assert f'src="{p}"' in (out / "index.html").read_text()
    assert capsys.readouterr().err == ""


def test_default_out_dir_and_selection(store):
    assert (
        main([str(store), "--var", "daf", "--sel", "controller=fuzzy", "--map", "speed", "n_modes"])
        == 0
    )
    out = store.parent / "report" / "sweep"
    assert default_out_dir(store) == out.resolve()
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == [
        "convergence_daf.png",
        "curves_daf.png",
        "envelope_daf.png",
        "map_daf_speed_n_modes.png",
        "reduction_daf_tmd_paper_vs_none.png",
        "tmd_envelope_daf.png",
    ]
    table = pd.read_csv(out / "critical_speeds.csv")
    assert "controller" not in table.columns and set(table.variable) == {"daf"}


def test_store_without_speed_dim(tmp_path):
    store = make_store(tmp_path / "nospeed.zarr", dims=("tmd", "controller"))
    out = tmp_path / "o"
    assert main([str(store), "--out", str(out)]) == 0
    names = {p.name for p in out.glob("*.png")}
    assert "map_daf_tmd_controller.png" in names and not any(n.startswith("curves") for n in names)
    assert "no critical speeds" in (out / "summary.md").read_text()


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["{tmp}/nothing.zarr"], "no such file"),
        (["{tmp}/plain"], "not a Zarr store"),
        (["{store}", "--var", "daf", "wobble"], "unknown variable 'wobble'"),
        (["{store}", "--speed-dim", "velocity"], "unknown dimension 'velocity'"),
        (["{store}", "--sel", "mass=3"], "unknown dimension 'mass'"),
        (["{store}", "--sel", "controller=lqr"], "unknown controller 'lqr'"),
        (["{store}", "--map", "speed", "length"], "unknown dimension 'length'"),
        (["{store}", "--bogus"], "unrecognized arguments"),
    ],
)
def test_bad_input_exits_2_with_one_line(store, tmp_path, capsys, args, match):
    (tmp_path / "plain").mkdir(exist_ok=True)
    (tmp_path / "plain" / "a.txt").write_text("x")
    argv = [a.format(tmp=tmp_path, store=store) for a in args]
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("vbi-report: error: ")
    assert match in err


def test_missing_main_variables(tmp_path, capsys):
    store = make_store(tmp_path / "bare.zarr", drop=("daf", "midspan_acc_max", "body_acc_max"))
    with pytest.raises(SystemExit) as info:
        main([str(store)])
    assert info.value.code == 2
    assert "none of the main variables" in capsys.readouterr().err


def test_subprocess_error_is_one_line_without_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "vbi.cli.report", str(tmp_path / "x.zarr")],
        capture_output=True,
        text=True,
        check=False,
        cwd=Path(__file__).resolve().parents[1],
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
