"""The `vbi-sweep` command: the README's main command (the default sweep) runs to completion
in a fresh directory and prints the summary; bad config of every kind (unknown key, bad
value, empty axis, missing axis path, bad range string, unknown group option, Hydra's own
errors, a mismatching store) exits 2 with one line on stderr, no traceback, and writes
nothing; overrides of sweep.axes need no `+` and no extra quoting."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from vbi.cli.sweep import main, rewrite_overrides

SWEEP = Path(sys.executable).with_name("vbi-sweep")


def listing(path: Path) -> list[str]:
    return sorted(str(p.relative_to(path)) for p in path.rglob("*"))


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_default_sweep_runs_to_completion(tmp_path):
    """`vbi-sweep` with no arguments, as the README says, in an empty directory."""
    out = subprocess.run([str(SWEEP)], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "vbi-sweep: 1536 scenarios: 1536 done, 0 failed, 0 pending"
    assert "scenarios/s" in lines[1] and lines[2] == "vbi-sweep: store results/sweep.zarr"
    assert "Traceback" not in out.stderr
    ds = xr.open_zarr(tmp_path / "results" / "sweep.zarr", consolidated=True)
    assert ds["daf"].dims == ("speed", "n_modes", "tmd", "controller")
    assert (ds["status"].values == 1).all()
    assert np.isfinite(ds["daf"].values).all()
    assert not (tmp_path / "outputs").exists()


@pytest.mark.parametrize(("args", "start"), [
    (["+foo=1"], "vbi-sweep: error: foo=1: unknown key"),
    (["tmd=nope"], "vbi-sweep: error: tmd=nope: In 'config': Could not find 'tmd/nope'"),
])
def test_bad_config_in_a_real_process(tmp_path, args, start):
    out = subprocess.run([str(SWEEP), *args], cwd=tmp_path, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2
    assert out.stderr.startswith(start) and out.stderr.count("\n") == 1, out.stderr
    assert out.stdout == "" and listing(tmp_path) == []


BAD = [
    (["+foo=1"], "foo=1: unknown key"),
    (["foo=1"], "foo=1: Could not override 'foo'"),
    (["bridge.lenght=1"], "bridge.lenght=1: Could not override"),
    (["bridge.length=-1"], "bridge.length=-1.0: must be a finite number > 0"),
    (["vehicle.model=bus"], "vehicle.model='bus': must be one of"),
    (["sweep.axes.vehicle.speed=[]"], "sweep.axes.vehicle.speed=[]: empty axis"),
    (["sweep.axes.vehicle.speed=[60,-1]"], "vehicle.speed=-1.0: must be a finite number > 0"),
    (["sweep.axes.vehicle.sped=[1,2]"], "sweep.axes.vehicle.sped=[1, 2]: vehicle.sped is not"),
    (["sweep.axes.brige.length=[1,2]"], "sweep.axes.brige={'length': [1, 2]}: brige is not"),
    (["sweep.axes.vehicle.speed=linspace(1,2)"], "linspace takes 3 arguments"),
    (["sweep.axes.vehicle.speed=range(1,x)"], "every range argument must be an integer"),
    (["sweep.axes.tmd=[none,nope]"], "sweep.axes.tmd='nope': no option 'nope' in conf/tmd"),
    (["sweep.axes.controller=[passive,fuzy]"], "no option 'fuzy' in conf/controller"),
    (["sweep.axes.bridge.damping=[1,2]", "sweep.axes.vehicle.damping=[1,2]"],
     "share the dimension 'damping'"),
    (["sweep.axes.vehicle.speed=[60,"], "sweep.axes.vehicle.speed=[60,:"),
    (["tmd=nope"], "tmd=nope: In 'config': Could not find 'tmd/nope'"),
    (["cluster=nope"], "cluster=nope: In 'config': Could not find 'cluster/nope'"),
    (["cluster=address"], "cluster.address=None: give the scheduler's address"),
    (["cluster.n_workers=0"], "cluster.n_workers=0: must be an integer >= 1"),
    (["store.mode=append"], "store.mode='append': must be one of"),
    (["sweep.chunk_size=0"], "sweep.chunk_size=0: must be an integer >= 1"),
    (["solver.dt=1.0"], "solver.dt=1.0: unstable"),
    (["output.histories=maybe"], "output.histories='maybe': must be true or false"),
    (["--bogus"], "--bogus: unknown option"),
    # road (vbi.road): class, approach, seed, band
    (["road=iso8608", "road.class=Z"], "road.class='Z'"),
    (["road=iso8608", "road.approach=-10"], "road.approach=-10.0"),
    (["road=iso8608", "road.seed=-3"], "road.seed=-3"),
    (["road=iso8608", "road.band=[3.0,0.1]"], "road.band=[3.0, 0.1]"),
    (["road=iso8608", "sweep.axes.road.seed=[0,1.5]"], "road.seed=1.5"),
    # values an axis replaces are still checked (they used to pass silently)
    (["vehicle.speed=abc"], "vehicle.speed='abc': must be a number"),
    (["controller=pd", "controller.kp=-1", "sweep.axes.controller=[passive]"],
     "controller.kp=-1.0: must be a finite number >= 0"),
    (["tmd.name=5"], "tmd.name=5: must be a string"),
    # work limits, before anything is built or written
    (["sweep.axes.vehicle.speed=linspace(1,2,100000000)"],
     "sweep.max_scenarios=1000000: the grid has 400,000,000 scenarios (vehicle.speed "
     "100,000,000 x bridge.n_modes 2 x tmd 2 x controller 1)"),
    (["sweep.axes.vehicle.speed=[1e-6]"], "solver.max_steps=10000000: a scenario needs"),
    (["solver.dt=1e-9"], "solver.max_steps=10000000: a scenario needs"),
    (["sweep.axes.bridge.n_modes=[10000]"], "20003-variable state"),
    (["sweep.max_scenarios=0"], "sweep.max_scenarios=0.0: must be a finite number >= 1"),
    (["solver.max_steps=-1"], "solver.max_steps=-1.0: must be a finite number >= 1"),
    (["store.lock_stale_after=0"], "store.lock_stale_after=0.0: must be a finite number > 0"),
]


@pytest.mark.parametrize(("args", "expected"), BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_config_is_one_line_and_writes_nothing(workdir, capsys, args, expected):
    with pytest.raises(SystemExit) as exit_:
        main(["sweep=smoke", *args])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("vbi-sweep: error: ") and err.count("\n") == 1, err
    assert expected in err, err
    assert listing(workdir) == []


def test_a_valid_value_an_axis_replaces_draws_a_warning(workdir, capsys):
    assert main(["sweep=smoke", "--dry-run", "vehicle.speed=50", "controller=pd"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == ["vbi-sweep: warning: vehicle.speed=50: the axis sweep.axes.vehicle.speed="
                   "linspace(20,200,10) replaces this value in every scenario",
                   "vbi-sweep: warning: controller=pd: the axis sweep.axes.controller=[passive] "
                   "replaces this value in every scenario"]
    assert listing(workdir) == []


def test_a_mismatching_store_is_refused_untouched(workdir, capsys):
    assert main(["sweep=smoke", "sweep.axes.vehicle.speed=[60,90]", "sweep.axes.tmd=[none]",
                 "sweep.axes.bridge.n_modes=[1]", "sweep.progress=false"]) == 0
    capsys.readouterr()
    store = workdir / "results" / "sweep.zarr"
    before = {p: p.stat().st_mtime_ns for p in store.rglob("*")}
    with pytest.raises(SystemExit) as exit_:
        main(["sweep=smoke", "sweep.axes.vehicle.speed=[60,120]", "sweep.axes.tmd=[none]",
              "sweep.axes.bridge.n_modes=[1]"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "holds a different sweep (sweep.axes.vehicle.speed: [60, 90] -> [60, 120])" in err
    assert {p: p.stat().st_mtime_ns for p in store.rglob("*")} == before


def test_overwrite_with_an_unreachable_cluster_keeps_the_store(workdir, capsys):
    # a new store's template is written while the cluster starts; an existing store is
    # replaced only once the cluster is up
    small = ["sweep=smoke", "sweep.axes.vehicle.speed=[60,90]", "sweep.axes.tmd=[none]",
             "sweep.axes.bridge.n_modes=[1]", "sweep.progress=false"]
    assert main(small) == 0
    capsys.readouterr()
    store = workdir / "results" / "sweep.zarr"
    before = {p: p.stat().st_mtime_ns for p in store.rglob("*")}
    with pytest.raises(SystemExit) as exit_:
        main([*small, "store.mode=overwrite", "cluster=address",
              "cluster.address=tcp://127.0.0.1:1", "cluster.timeout=2"])
    assert exit_.value.code == 2
    assert "cannot connect to the scheduler" in capsys.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in store.rglob("*")} == before
    assert [p.name for p in (workdir / "results").iterdir()] == ["sweep.zarr"]


def test_dry_run_and_cfg_write_nothing(workdir, capsys):
    assert main(["--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "1536 scenarios on (speed=96, n_modes=4 (structural), tmd=2 (structural), " \
           "controller=2 (structural))" in out
    assert main(["--cfg", "bridge.damping=2000"]) == 0
    out = capsys.readouterr().out
    assert "  damping: 2000\n" in out and "steps_per_period: 30.0" in out
    assert listing(workdir) == []


def test_help_lists_the_groups(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "tmd (mtmd_mode1, none, paper, paper_tuned, single_midspan, single_quarter, " \
           "tuned_midspan)" in out
    assert "sweep (default, paper, smoke)" in out


def test_span_fraction_axis_from_the_command_line(workdir, capsys):
    assert main(["tmd=single_midspan", "sweep.axes.tmd.devices.0.span_fraction=linspace(0.1,0.9,9)",
                 "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "(speed=96, n_modes=4 (structural), controller=2 (structural), span_fraction=9)" in out


@pytest.mark.parametrize(("given", "axes", "expected"), [
    (["sweep.axes.vehicle.speed=[60,90]"], {"vehicle": {"speed": "x"}},
     ["++sweep.axes.vehicle.speed=[60,90]"]),
    (["sweep.axes.bridge.length=linspace(50,150,3)"], {},
     ["++sweep.axes.bridge.length='linspace(50,150,3)'"]),
    (["sweep.axes.vehicle.speed='range(1,9)'"], {}, ["++sweep.axes.vehicle.speed='range(1,9)'"]),
    (["+sweep.axes.bridge.length=[1]"], {}, ["+sweep.axes.bridge.length=[1]"]),
    (["~sweep.axes.tmd"], {"tmd": ["none"]}, ["~sweep.axes.tmd"]),
    (["sweep.axes.tmd.devices.0.span_fraction=[0.2]"], {"tmd": ["none", "paper"]},
     ["~sweep.axes.tmd", "++sweep.axes.tmd.devices.0.span_fraction=[0.2]"]),
    (["~sweep.axes.tmd", "sweep.axes.tmd.devices.0.mass=[1.0]"], {"tmd": ["none"]},
     ["~sweep.axes.tmd", "++sweep.axes.tmd.devices.0.mass=[1.0]"]),
    (["bridge.length=linspace(1,2,3)"], {}, ["bridge.length=linspace(1,2,3)"]),
])
def test_axis_overrides_are_rewritten(given, axes, expected):
    assert rewrite_overrides(given, axes) == expected
