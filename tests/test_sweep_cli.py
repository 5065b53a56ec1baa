"""The `vbi-sweep` command: the README's main command (the default sweep) runs to completion
in a fresh directory and prints the summary; bad config of every kind (unknown key, bad
value, empty axis, missing axis path, bad range string, unknown group option, Hydra's own
errors, a mismatching store) exits 2 with one line on stderr, no traceback, and writes
nothing; overrides of sweep.axes need no `+` and no extra quoting. Config from anywhere
(issue 12, "Why" bullet 3): a user's --config-dir options work on the command line and as
axis values, a user's sweep YAML runs, -cn/--info/--cfg job work, ${hydra:...} resolves,
and -m, --shell-completion, --cfg hydra|all, -cp, hydra.* settings and unresolvable
interpolations are refused in one line with exit 2."""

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


def test_default_sweep_runs_to_completion(workdir, capsys):
    """`vbi-sweep` with no arguments, as the README says, in an empty directory (its main()
    in this process: the console script itself is run in test_bad_config_in_a_real_process
    and tests/test_install.py)."""
    assert main([]) == 0
    out = capsys.readouterr()
    lines = out.out.splitlines()
    assert lines[0] == "vbi-sweep: 1536 scenarios: 1536 done, 0 failed, 0 pending"
    assert "scenarios/s" in lines[1] and lines[2] == "vbi-sweep: store results/sweep.zarr"
    assert "Traceback" not in out.err
    ds = xr.open_zarr(workdir / "results" / "sweep.zarr", consolidated=True)
    assert ds["daf"].dims == ("speed", "n_modes", "tmd", "controller")
    assert (ds["status"].values == 1).all()
    assert np.isfinite(ds["daf"].values).all()
    assert not (workdir / "outputs").exists()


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
    # road (vbi.road): class, approach, seed, band, resolution
    (["road=iso8608", "road.class=Z"], "road.class='Z'"),
    (["road=iso8608", "road.approach=-10"], "road.approach=-10.0"),
    (["road=iso8608", "road.seed=-3"], "road.seed=-3"),
    (["road=iso8608", "road.band=[3.0,0.1]"], "road.band=[3.0, 0.1]"),
    (["road=iso8608", "sweep.axes.road.seed=[0,1.5]"], "road.seed=1.5"),
    (["road=iso8608", "road.points_per_wavelength=2"], "road.points_per_wavelength=2"),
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


def test_a_mismatching_store_is_refused_untouched(workdir, capsys, in_process_cluster):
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


def test_overwrite_with_an_unreachable_cluster_keeps_the_store(workdir, capsys,
                                                              in_process_cluster):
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


# ---------------------------------------------------------------------------------------
# config from anywhere (issue 12, "Why" bullet 3): --config-dir, Hydra's flags, hydra.*
MY_LAYOUT = """name: my_layout
devices:
  - {span_fraction: 0.4, mass: 5.0e3, stiffness: 8762.54, damping: 100.0}
"""
MY_SWEEP = """axes:
  vehicle:
    speed: linspace(30,120,4)
  tmd: [none, my_layout]
chunk_size: 4
progress: false
"""
MY_PRIMARY = """defaults:
  - config
  - _self_
bridge:
  damping: 2000.0
"""


@pytest.fixture
def my_conf(workdir):
    conf = workdir / "my_conf"
    (conf / "tmd").mkdir(parents=True)
    (conf / "sweep").mkdir()
    (conf / "tmd" / "my_layout.yaml").write_text(MY_LAYOUT)
    (conf / "sweep" / "my_sweep.yaml").write_text(MY_SWEEP)
    (conf / "mine.yaml").write_text(MY_PRIMARY)
    return conf


def test_a_users_option_on_the_command_line_and_as_an_axis_value(my_conf, capsys):
    assert main(["--config-dir", "my_conf", "sweep=smoke", "sweep.axes.tmd=[none,my_layout]",
                 "--dry-run"]) == 0
    assert "40 scenarios on (speed=10, n_modes=2 (structural), tmd=2" in capsys.readouterr().out
    assert main(["-cd", "my_conf", "tmd=my_layout", "--cfg", "job"]) == 0
    assert "span_fraction: 0.4" in capsys.readouterr().out
    assert main(["--config-dir=my_conf", "-cn", "mine", "--cfg"]) == 0
    assert "  damping: 2000.0\n" in capsys.readouterr().out
    assert listing(my_conf.parent) == listing(my_conf.parent / ".")  # nothing but my_conf
    assert not (my_conf.parent / "results").exists()


def test_a_users_sweep_yaml_in_their_own_folder_runs(my_conf, capsys, in_process_cluster):
    """The README's example: a sweep file in the user's folder, the package untouched."""
    assert main(["-cd", "my_conf", "sweep=my_sweep", "store.path=my.zarr"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == \
        "vbi-sweep: 8 scenarios: 8 done, 0 failed, 0 pending"
    ds = xr.open_zarr(my_conf.parent / "my.zarr", consolidated=True)
    assert list(ds["tmd"].values) == ["none", "my_layout"] and (ds["status"] == 1).all()
    assert np.isfinite(ds["daf"].values).all()


def test_info_shows_the_search_path_and_the_users_options(my_conf, capsys):
    assert main(["-cd", "my_conf", "--info"]) == 0
    out = capsys.readouterr().out
    assert "  main: pkg://vbi.conf\n" in out
    assert f"  command-line: file://{my_conf}\n" in out
    assert "  tmd: mtmd_mode1, my_layout, none, paper" in out


def test_hydra_runtime_choices_resolve(workdir, capsys):
    assert main(["sweep=smoke", "store.path=res/${hydra:runtime.choices.sweep}.zarr",
                 "--dry-run"]) == 0
    assert "vbi-sweep: store res/smoke.zarr (mode resume)" in capsys.readouterr().out


def test_the_old_searchpath_override_still_works(my_conf, capsys):
    assert main(["hydra.searchpath=[file://my_conf]", "sweep=my_sweep", "--dry-run"]) == 0
    assert "8 scenarios on (speed=4, tmd=2 (structural))" in capsys.readouterr().out


REFUSED = [
    (["-m", "vehicle.speed=60,90,120"], "-m/--multirun: vbi-sweep sweeps by itself, into one "
     "store: give the values as axes, e.g. vbi-sweep sweep.axes.vehicle.speed=[60,90,120]"),
    (["--multirun"], "-m/--multirun"),
    (["--shell-completion", "install=bash"], "--shell-completion: shell completion is not"),
    (["--cfg", "hydra"], "--cfg hydra: vbi-sweep composes with Hydra's compose API"),
    (["--cfg", "all"], "--cfg all: vbi-sweep composes"),
    (["--cfg=nope"], "--cfg nope: must be one of job, hydra, all"),
    (["-cp", "somewhere"], "-cp: the primary config tree is the package's"),
    (["-cd", "no_such_dir"], "--config-dir no_such_dir: not a directory"),
    (["-cd"], "-cd: needs a value"),
    (["-cn", "nope"], "--config-name nope: Cannot find primary config 'nope'"),
    (["hydra.verbose=true"], "hydra.verbose=true: vbi-sweep does not configure logging"),
    (["hydra.run.dir=out"], "hydra.run.dir=out: vbi-sweep writes no Hydra run directory"),
    (["hydra.job.name=x"], "hydra.job.name=x: vbi-sweep composes its config with Hydra"),
    (["store.path=${nope}"], "store.path: cannot resolve its interpolation: Interpolation "
     "key 'nope' not found"),
    (["store.path=${hydra:nope}"], "store.path=None: must be a non-empty path"),
]


@pytest.mark.parametrize(("args", "expected"), REFUSED, ids=[" ".join(a) for a, _ in REFUSED])
def test_hydra_flags_are_refused_in_one_line(workdir, capsys, args, expected):
    with pytest.raises(SystemExit) as exit_:
        main(["sweep=smoke", *args])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"vbi-sweep: error: {expected}") and err.count("\n") == 1, err
    assert listing(workdir) == []


def test_version_and_the_command_list(capsys):
    import vbi
    from vbi.__main__ import main as vbi_main

    assert vbi_main(["--version"]) == 0 and main(["--version"]) == 0
    assert capsys.readouterr().out == f"vbi {vbi.__version__}\n" * 2
    assert vbi_main([]) == 0
    out = capsys.readouterr().out
    assert all(f"vbi-{name}" in out for name in ("sweep", "report", "reproduce", "tune"))
    assert vbi_main(["nope"]) == 2
    assert vbi_main(["sweep", "--version"]) == 0  # vbi COMMAND = vbi-COMMAND
