"""What vbi-report's figures show, read from their metadata (figures.json), per store shape.

Validates, for small synthetic stores that follow the dataset contract - the default
grid's dims, a 17-value TMD position sweep, a store with a length-1 dim and a partial
store with failed and pending scenarios - every defect listed in issue 13's "Why":
short labels with units, at most 8 lines per panel (an envelope beyond), one panel
per n_modes, critical speeds as top-axis ticks, the alpha axis, a peak at the range
end flagged, no title cut off, legends present above 16 curves, the default maps
(speed x n_modes, speed x every swept numeric dim), option maps with the values in
the cells and a colour scale centred on the baseline, change maps centred on 0 with
robust symmetric limits and "change [%]"; plus --limit, --format, index.html, the
coverage line and pending masks, all-or-nothing output and the 1e308 axis refusal.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import vbi.analysis.report
from vbi.cli import report

pytestmark = pytest.mark.filterwarnings(
    "ignore::zarr.errors.UnstableSpecificationWarning", "ignore::zarr.errors.ZarrUserWarning"
)

L = 100.0
F1 = np.pi / (2 * L**2) * np.sqrt(207e9 * 0.174 / 20000.0)
V1 = 2 * F1 * L  # 42.16 m/s
DEFAULT = {
    "speed": np.linspace(10.0, 200.0, 24),
    "n_modes": np.array([1, 2, 4, 8]),
    "tmd": np.array(["none", "paper"]),
    "controller": np.array(["passive", "fuzzy"]),
}
COORD_ATTRS = {
    "speed": {"units": "m/s", "long_name": "vehicle speed"},
    "span_fraction": {"units": "1", "long_name": "position x / L"},
    "mass": {"units": "kg", "long_name": "TMD mass"},
}


def build_store(path: Path, coords: dict[str, np.ndarray], status=None, noise=0.0) -> Path:
    """A store with daf (a bump at alpha 0.61), deck acceleration rising to the last
    speed (its peak is at the range end) and body acceleration, where the second option
    of tmd / controller lowers the response by 1 % / 30 %, plus ``noise`` (relative)."""
    dims = tuple(coords)
    grids = dict(zip(dims, np.meshgrid(*coords.values(), indexing="ij"), strict=True))
    shape = tuple(c.size for c in coords.values())
    v = grids["speed"]
    factor = np.ones(shape)
    if "tmd" in grids:
        factor = factor * np.where(grids["tmd"] == "paper", 0.99, 1.0)
    if "controller" in grids:
        factor = factor * np.where(grids["controller"] == "fuzzy", 0.7, 1.0)
    if "span_fraction" in grids:
        factor = factor * (1 - 0.2 * np.sin(np.pi * grids["span_fraction"]))
    rng = np.random.default_rng(0)
    factor = factor * (1 + noise * rng.standard_normal(shape))
    bump = 1 + 0.66 * np.exp(-(((v - 25.8) / 12.0) ** 2))
    data = {
        "daf": (dims, bump * factor, {"units": "1", "long_name": "dynamic amplification "
                                      "midspan_disp_max / (m g L^3 / 48 EI)"}),
        "midspan_acc_max": (dims, 0.001 * v * factor, {"units": "m/s^2",
                                                       "long_name": "max abs mid-span acc"}),
        "body_acc_max": (dims, 0.01 * bump * factor, {"units": "m/s^2",
                                                      "long_name": "max abs body acc"}),
    }
    status = np.ones(shape, "i1") if status is None else status
    data["status"] = (dims, status, {"flag_values": [0, 1, 2],
                                     "flag_meanings": "pending done failed"})
    modes = np.arange(1, 9)
    f = F1 * modes**2
    data["frequency"] = ("mode", f, {"units": "Hz", "long_name": "natural frequency"})
    data["critical_speed_paper"] = ("mode", 2 * f * L, {"units": "m/s"})
    data["critical_speed_resonance"] = ("mode", 2 * f * L / modes, {"units": "m/s"})
    ds = xr.Dataset(data, coords={**coords, "mode": modes},
                    attrs={"config": "bridge:\n  length: 100.0\n", "fingerprint": "t"})
    for d, a in COORD_ATTRS.items():
        if d in ds.coords:
            ds[d].attrs.update(a)
    ds.to_zarr(path, consolidated=True)
    return path


def run_report(store: Path, out: Path, *args: str) -> dict:
    assert report.main([str(store), "--out", str(out), *args]) == 0
    return json.loads((out / "figures.json").read_text())


@pytest.fixture(scope="module")
def default_report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("default")
    store = build_store(tmp / "default.zarr", DEFAULT)
    out = tmp / "report"
    return out, run_report(store, out, "--var", "daf", "midspan_acc_max", "--limit", "3.5")


def test_default_store_curves(default_report):
    _, figs = default_report
    curves = figs["curves_daf"]
    assert len(curves["panels"]) == 4  # one per n_modes
    assert [p["title"] for p in curves["panels"]] == [f"n_modes={n}" for n in (1, 2, 4, 8)]
    for p in curves["panels"]:
        assert p["lines"] == 4 and p["bands"] == 0  # tmd x controller, colour x style
        assert p["ylabel"] in ("DAF [-]", "")  # short label on the left column only
        assert p["critical_ticks"][0] == "2f₁L"
    assert curves["panels"][0]["critical_ticks"] == ["2f₁L"]  # n_modes=1: mode 1 only
    assert "2f₂L = 2f₄L/4" in curves["panels"][3]["critical_ticks"]
    assert curves["panels"][3]["alpha_axis"].startswith("α = v / (2 f₁ L)")
    assert curves["panels"][3]["xlabel"] == "v [m/s]"
    # the title is plain words, not the formula, and is not repeated as the y label
    assert "48 EI" not in curves["suptitle"] and curves["suptitle"] != "DAF [-]"
    assert len([e for e in curves["legend_entries"] if e.startswith("TMD=")]) == 4
    assert curves["clipped_text"] == []
    assert all(p["edge_peaks"] == 0 for p in curves["panels"])
    # the options change DAF by 30 % (fuzzy): the curves are apart, no "within" note
    assert all(p["note"] == "" for p in curves["panels"])


def test_coinciding_curves_are_said_to_coincide(tmp_path):
    coords = {"speed": np.linspace(10.0, 200.0, 12), "tmd": np.array(["none", "paper"])}
    figs = run_report(build_store(tmp_path / "s.zarr", coords), tmp_path / "r", "--var", "daf")
    (panel,) = figs["curves_daf"]["panels"]
    assert panel["lines"] == 2 and panel["note"] == "2 curves within 1 % of each other"
    assert all(fig["clipped_text"] == [] for fig in figs.values())


def test_peak_at_range_end_is_flagged_and_limit_drawn(default_report):
    _, figs = default_report
    acc = figs["curves_midspan_acc_max"]
    assert all(p["edge_peaks"] == 4 for p in acc["panels"])  # rises to the last speed
    assert any("range end" in e for e in acc["legend_entries"])
    assert all(p["limit"] for p in acc["panels"])  # --limit 3.5 is for deck acceleration
    assert acc["panels"][0]["ylabel"] == "a_deck,max [m/s^2]"
    assert not figs["curves_daf"]["panels"][0]["limit"]


def test_default_maps_and_change_maps(default_report):
    _, figs = default_report
    assert {"map_daf_speed_n_modes", "map_daf_tmd_controller", "envelope_daf",
            "convergence_daf", "reduction_daf_controller_fuzzy_vs_passive",
            "reduction_daf_tmd_paper_vs_none"} <= set(figs)
    # no speed x option map (two rows nobody can tell apart): options are curves and panels
    assert not any(k.startswith(("map_daf_speed_tmd", "map_daf_speed_controller")) for k in figs)
    speed_map = figs["map_daf_speed_n_modes"]
    assert len(speed_map["panels"]) == 4  # one per tmd x controller: nothing hidden in a max
    assert all(p["critical_ticks"] for p in speed_map["panels"])
    assert speed_map["panels"][0]["ylabel"] == "n_modes"
    cat = figs["map_daf_tmd_controller"]["panels"][0]
    assert len(cat["cell_values"]) == 4
    assert any("(baseline)" in t for t in cat["cell_values"])
    assert any("-1.00 %" in t for t in cat["cell_values"])  # tmd=paper: 1 % lower
    lo, hi = cat["clim"]
    assert lo == pytest.approx(-hi) and hi == pytest.approx(100 * (1 - 0.99 * 0.7), rel=1e-6)
    assert "change from" in figs["map_daf_tmd_controller"]["colorbars"][0]["label"]
    red = figs["reduction_daf_tmd_paper_vs_none"]
    lo, hi = red["panels"][0]["clim"]
    # the change is -1 % everywhere: limits are the 1 % floor, centred on 0, not +-max
    assert (lo, hi) == pytest.approx((-1.0, 1.0))
    assert red["colorbars"][0]["label"] == "change [%]" and red["colorbars"][0]["extend"] == "both"
    assert "reduction" not in red["panels"][0]["title"].lower()
    assert "negative = paper lower" in red["panels"][0]["title"]
    for name, fig in figs.items():
        assert fig["clipped_text"] == [], name


def test_formats_and_index(tmp_path):
    store = build_store(tmp_path / "s.zarr", {"speed": np.linspace(10.0, 200.0, 12),
                                              "tmd": np.array(["none", "paper"])})
    out = tmp_path / "r"
    figs = run_report(store, out, "--var", "daf", "--format", "png,svg,pdf")
    assert len(figs) == 3  # curves, envelope, change tmd=paper vs none
    for name, fig in figs.items():
        assert fig["files"] == [f"{name}.png", f"{name}.svg", f"{name}.pdf"]
    name = next(iter(figs))
    assert (out / f"{name}.pdf").read_bytes()[:5] == b"%PDF-"
    assert b"<svg" in (out / f"{name}.svg").read_bytes()[:2000]
    page = (out / "index.html").read_text()
    assert page.count("<img ") == len(figs) and page.count("<figcaption>") == len(figs)
    assert "Figure 1." in page and 'src="curves_daf.png"' in page


def test_seventeen_position_sweep_uses_an_envelope(tmp_path):
    coords = {"speed": np.linspace(10.0, 200.0, 16), "span_fraction": np.linspace(0.1, 0.9, 17),
              "controller": np.array(["passive", "fuzzy"])}
    store = build_store(tmp_path / "pos.zarr", coords)
    figs = run_report(store, tmp_path / "r", "--var", "daf")
    (panel,) = figs["curves_daf"]["panels"]
    assert panel["bands"] == 1 and 1 <= panel["lines"] <= 3  # 34 curves: range + highlights
    entries = figs["curves_daf"]["legend_entries"]
    assert "range over 34 curves" in entries
    assert any(e.startswith("highest peak: x_TMD / L=0.1") for e in entries)
    assert any(e.startswith("lowest peak: x_TMD / L=0.5") for e in entries)
    smap = figs["map_daf_speed_span_fraction"]
    assert len(smap["panels"]) == 2 and smap["panels"][0]["ylabel"] == "x_TMD / L [-]"
    assert figs["curves_daf"]["clipped_text"] == []


def test_length_one_dim(tmp_path):
    coords = {"speed": np.linspace(10.0, 200.0, 16), "n_modes": np.array([8]),
              "tmd": np.array(["none", "paper"]), "controller": np.array(["passive"])}
    store = build_store(tmp_path / "one.zarr", coords)
    figs = run_report(store, tmp_path / "r", "--var", "daf")
    curves = figs["curves_daf"]
    (panel,) = curves["panels"]
    assert panel["lines"] == 2 and panel["ylabel"] == "DAF [-]"
    assert "n_modes=8" in curves["suptitle"] and "controller=passive" in curves["suptitle"]
    assert len(panel["critical_ticks"]) >= 4  # modes up to 8 in the range
    assert not any(k.startswith("map_daf_speed_n_modes") for k in figs)  # nothing to map
    assert not any(k.startswith("convergence") for k in figs)


def test_partial_store_marks_pending_and_failed(tmp_path):
    shape = tuple(c.size for c in DEFAULT.values())
    status = np.ones(shape, "i1")
    status[-6:, -1, -1, -1] = 0  # the sweep stopped: 6 speeds of one combination pending
    status[3, 0, 0, 0] = 2  # one failed scenario
    store = build_store(tmp_path / "partial.zarr", DEFAULT, status=status)
    out = tmp_path / "r"
    figs = run_report(store, out, "--var", "daf")
    panels = figs["curves_daf"]["panels"]
    assert panels[0]["failed"] == 1 and panels[0]["pending"] == 1
    assert panels[3]["pending"] == 6 and panels[3]["failed"] == 0
    assert panels[1]["pending"] == 0
    assert "pending or failed" in figs["curves_daf"]["legend_entries"]
    assert figs["map_daf_speed_n_modes"]["panels"][3]["pending"] == 1
    summary = (out / "summary.md").read_text()
    assert "- coverage: 384 scenarios, 377 done, 1 failed, 6 pending; 14 of 16 combinations " \
        "complete" in summary
    assert "## Coverage" in summary
    assert "| 8 | paper | fuzzy | 18 | 0 | 6 | 24 |" in summary
    assert "18/24 (6 pending)" in summary and "23/24 (1 failed)" in summary


def test_output_is_all_or_nothing(tmp_path, monkeypatch, capsys):
    store = build_store(tmp_path / "s.zarr", {"speed": np.linspace(10.0, 200.0, 12),
                                              "tmd": np.array(["none", "paper"])})
    out = tmp_path / "r"
    run_report(store, out, "--var", "daf")
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(vbi.analysis.report, "plot_reduction_map", broken)
    with pytest.raises(SystemExit) as info:
        report.main([str(store), "--out", str(out), "--var", "daf", "body_acc_max"])
    assert info.value.code == 2 and "disk full" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r", "s.zarr"]  # no temp folder


def test_huge_axis_value_fails_before_writing(tmp_path, capsys):
    store = build_store(tmp_path / "m.zarr", {"speed": np.linspace(10.0, 200.0, 8),
                                              "mass": np.array([1.0e4, 1.0e308])})
    out = tmp_path / "r"
    with pytest.raises(SystemExit) as info:
        report.main([str(store), "--out", str(out)])
    err = capsys.readouterr().err
    assert info.value.code == 2 and err.count("\n") == 1
    assert "'mass'" in err and "1e+308" in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["m.zarr"]


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--var", "daf", "--limit", "3.5"], "midspan_acc_max is not reported"),
        (["--limit", "daf=abc"], "--limit expects"),
        (["--format", "png,gif"], "choose from png, svg, pdf"),
    ],
)
def test_bad_limit_and_format(tmp_path, capsys, args, match):
    store = build_store(tmp_path / "s.zarr", {"speed": np.linspace(10.0, 200.0, 8)})
    with pytest.raises(SystemExit) as info:
        report.main([str(store), "--out", str(tmp_path / "r"), *args])
    err = capsys.readouterr().err
    assert info.value.code == 2 and match in err and err.count("\n") == 1
    assert not (tmp_path / "r").exists()


def test_change_limits_are_robust():
    from vbi.analysis.mapplots import change_limits

    rng = np.random.default_rng(1)
    noise = 0.07 * rng.uniform(-1, 1, 400)
    assert change_limits(noise) == 1.0  # +-0.07 % noise does not fill the scale
    spread = np.concatenate([20 * rng.uniform(-1, 1, 400), [-300.0]])
    assert 18.0 < change_limits(spread) < 20.0  # one -300 % cell does not wash it out
    assert change_limits(np.array([np.nan])) == 1.0
