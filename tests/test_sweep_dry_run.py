"""What ``vbi-sweep --dry-run`` tells the user, and that it stays cheap (issue 12, "Why"
bullet 6 and item 6; issue 15's leftover).

- ``--dry-run`` prints an estimated run time (a timed sample of random scenarios,
  :mod:`vbi.sweep.estimate`) and the store's uncompressed size, which equals the bytes
  of the store the sweep then writes;
- a dry run of 10^7 scenarios (``sweep.max_scenarios`` raised) answers with bounded
  memory: range axes are one numpy array (:class:`vbi.sweep.axes.AxisValues`, the same
  values and store fingerprint as the list they replace) and a long range axis is
  checked at a sample of its values plus a vectorized whole-number check, which still
  refuses a bad end or a fractional mode count;
- the compile notice is printed once per process, only when numba's cache is cold (a
  kernel cached for another CPU model counts as cold: numba compiles it again);
- the estimate's sample times each scenario in the batch a task runs it in: a passive car
  on a rough road with at least ``lanes.MIN_LANES`` seeds of its speed in its chunk
  (``lanes.MIN_LANES_GENERIC`` in a chunk too small for the unrolled fine grid) among
  those seeds (and a few more speeds of the chunk), as lanes; everything else alone; each
  scenario carries its chunk's share of its road table's build, timed apart.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from vbi import compile_notice
from vbi.cli.sweep import main
from vbi.engine import lanes, unrolled
from vbi.road import TABLE_CACHE
from vbi.sweep import estimate
from vbi.sweep.axes import AxisValues, parse_values
from vbi.sweep.estimate import Estimate, sample_batches, store_bytes, table_share, workers_of
from vbi.sweep.plan import build_plan, file_option_loader
from vbi.sweep.store import _values_hash


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_range_axes_are_numpy_backed_with_the_same_values_and_hash():
    for spec, expected in [("linspace(10,200,1001)", np.linspace(10, 200, 1001)),
                           ("geomspace(1e3,1e5,7)", np.geomspace(1e3, 1e5, 7)),
                           ("range(3,40,4)", list(range(3, 40, 4)))]:
        values = parse_values("k", spec)
        assert isinstance(values, AxisValues) and len(values) == len(expected)
        plain = [v.item() if isinstance(v, np.generic) else v for v in expected]
        assert list(values) == plain and {type(v) for v in values} == {type(plain[0])}
        assert values[-1] == plain[-1] and values[1:3] == plain[1:3]
        assert _values_hash(values) == _values_hash(plain)  # existing stores still resume


def test_dry_run_prints_an_estimate_and_the_store_size(workdir, capsys):
    assert main(["sweep=smoke", "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[2].startswith("vbi-sweep: estimated run time ")
    assert "on 2 workers" in lines[2] and "timed on 32 random scenarios" in lines[2]
    assert lines[3].startswith("vbi-sweep: estimated store size ")
    assert list(workdir.iterdir()) == []


def test_store_size_is_the_written_stores_bytes(tmp_path):
    import xarray as xr
    from distributed import Client, LocalCluster

    from vbi.sweep import resolved_config, run

    cfg = {"sweep": {"axes": {"vehicle": {"speed": "linspace(20,200,12)"},
                              "tmd": ["none", "paper"]}, "chunk_size": 6, "progress": False},
           "store": {"path": str(tmp_path / "s.zarr")}}
    plan = build_plan(cfg, file_option_loader())
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        run(plan, client, resolved_config(cfg))
    ds = xr.open_zarr(tmp_path / "s.zarr", consolidated=True)
    written = sum(v.nbytes for v in ds.variables.values())
    assert store_bytes(plan.grid) == pytest.approx(written, rel=0.05)


def test_workers_of_each_cluster_kind():
    assert workers_of({"kind": "local", "n_workers": 3, "threads_per_worker": 2}) == 6
    assert workers_of({"kind": "slurm", "jobs": 4, "processes": 8}) == 32
    assert workers_of({"kind": "address"}) == 1


def test_a_dry_run_of_ten_million_scenarios_has_bounded_memory(tmp_path):
    """On main this took 239 s and 1.4 GB (issue 15); the child reports its peak RSS.

    A small dry run first loads (or, on a cold numba cache, compiles: about 1 GB of LLVM
    for a minute, once per install) the kernels that the time estimate samples; the peak
    is then reset (Linux's /proc/self/clear_refs) so that it measures the 10^7 dry run."""
    code = ("import sys\nfrom vbi.cli.sweep import main\n"
            "args = sys.argv[1:]\n"
            "small = [a.replace('10000000)', '10)') for a in args]\n"
            "assert main(small) == 0\n"
            "open('/proc/self/clear_refs', 'w').write('5')\n"
            "rc = main(args)\n"
            "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0]\n"
            "print('peak', hwm.split()[1])\n"
            "sys.exit(rc)")
    args = ["sweep=smoke", "sweep.axes.vehicle.speed=linspace(10,200,10000000)",
            "sweep.axes.bridge.n_modes=[2]", "sweep.axes.tmd=[none]",
            "sweep.max_scenarios=1e7", "--dry-run"]
    out = subprocess.run([sys.executable, "-c", code, *args], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert any(line.startswith("vbi-sweep: 10000000 scenarios on (speed=10000000, ")
               for line in lines), out.stdout
    assert "estimated store size" in out.stdout
    peak_mb = int(lines[-1].split()[1]) / 1024
    assert peak_mb < 600, peak_mb  # 80 MB of speeds on top of the imports
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("args", "expected"), [
    (["sweep.axes.vehicle.speed=linspace(-10,200,100000)"], "vehicle.speed=-10.0: must be"),
    (["sweep.axes.vehicle.speed=linspace(10,200,100000)", "sweep.axes.bridge.n_modes="
      "linspace(1,4,100000)"], "bridge.n_modes=1.0: must be an integer"),
    (["sweep.axes.vehicle.speed=linspace(10,10,100000)"], "duplicate value 10.0"),
])
def test_a_long_axis_is_still_checked(workdir, capsys, args, expected):
    with pytest.raises(SystemExit) as exit_:
        main(["sweep=smoke", "sweep.max_scenarios=1e12", *args, "--dry-run"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("vbi-sweep: error: ") and err.count("\n") == 1, err
    assert expected in err, err


def test_the_compile_notice_only_when_the_cache_is_cold(monkeypatch, capsys):
    monkeypatch.setattr(compile_notice, "_shown", False)
    assert compile_notice.kernel_cache_cold() is False  # this suite has run the kernel
    assert not compile_notice.notify("vbi-sweep") and capsys.readouterr().err == ""
    monkeypatch.setattr(compile_notice, "kernel_cache_cold", lambda: True)
    assert compile_notice.notify("vbi-sweep")
    assert capsys.readouterr().err.startswith("vbi-sweep: compiling the numba kernel")
    assert not compile_notice.notify("vbi-sweep")  # once per process


def test_an_empty_numba_cache_is_seen_as_cold(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", "from vbi.compile_notice import "
                          "kernel_cache_cold; print(kernel_cache_cold())"],
                         env=env, capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "True", out.stderr


def test_a_kernel_cached_for_another_cpu_model_is_seen_as_cold():
    # numba keys its cache by the CPU model it tuned for (vbi.jit_target may pick one)
    assert compile_notice.kernel_cache_cold() is False  # this suite has run the kernel
    env = {**os.environ, "NUMBA_CPU_NAME": "haswell"}
    out = subprocess.run([sys.executable, "-c", "from vbi.compile_notice import "
                          "kernel_cache_cold; print(kernel_cache_cold())"],
                         env=env, capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "True", out.stderr


def _monte_carlo(seeds: str = "range(0,40)", controller: str = "passive", chunk=None,
                 speeds: int = 12):
    cfg = {"road": {"kind": "iso8608", "class": "C"},
           "sweep": {"axes": {"vehicle": {"speed": f"linspace(20,100,{speeds})"},
                              "road": {"seed": seeds}, "bridge": {"n_modes": [2]},
                              "tmd": ["none"], "controller": [controller]}}}
    if chunk is not None:
        cfg["sweep"]["chunk_size"] = chunk
    return build_plan(cfg, file_option_loader()).grid


def test_a_monte_carlo_point_is_timed_among_its_chunks_seeds():
    grid = _monte_carlo(chunk=160)  # 4 speeds x 40 seeds a chunk
    k = grid.dims.index("seed")
    assert grid.chunks[grid.dims.index("speed")] == 4 and grid.chunks[k] == 40
    batches = sample_batches(grid)
    points = estimate.sample_points(grid)
    assert [b[0] for b in batches] == points  # each batch is its own point's first
    for batch in batches:
        region = estimate._region_of(grid, batch[0])
        assert len(set(batch)) == len(batch) == 40 * estimate.LANE_ROWS
        assert {b[k] for b in batch} == set(region[k])  # the chunk's seeds
        for index in batch:
            assert all(i in r for i, r in zip(index, region, strict=True))  # in the chunk
            assert [i for d, i in enumerate(index) if d not in (0, k)] == \
                [i for d, i in enumerate(batch[0]) if d not in (0, k)]


@pytest.mark.parametrize("case", ["few seeds", "few seeds, large chunks", "fuzzy"])
def test_other_points_are_timed_alone(case):
    if case == "few seeds":  # chunks smaller than unrolled.BATCH: the generic path's rule
        grid = _monte_carlo(seeds=f"range(0,{lanes.MIN_LANES_GENERIC - 1})")
    elif case == "few seeds, large chunks":  # the unrolled path's rule
        grid = _monte_carlo(seeds=f"range(0,{lanes.MIN_LANES - 1})", chunk=10**4, speeds=60)
        assert math.prod(grid.chunks) >= unrolled.BATCH
    else:
        grid = _monte_carlo(controller="fuzzy")
    assert [len(b) for b in sample_batches(grid)] == [1] * estimate.SAMPLE


def test_a_small_chunks_seeds_make_lanes_from_fewer():
    grid = _monte_carlo(seeds=f"range(0,{lanes.MIN_LANES_GENERIC})")
    assert math.prod(grid.chunks) < unrolled.BATCH
    assert {len(b) for b in sample_batches(grid)} == {
        lanes.MIN_LANES_GENERIC * min(estimate.LANE_ROWS, grid.chunks[0])}


def test_a_scenarios_share_of_the_road_tables_is_its_chunks_or_its_workers():
    grid = _monte_carlo(chunk=160)  # 40 roads: each worker builds each once
    assert table_share(grid, (0, 0, 0, 0, 0)) == pytest.approx(40 / 480)
    assert table_share(grid, (0, 0, 0, 0, 0), workers=2) == pytest.approx(80 / 480)
    assert table_share(grid, (0, 0, 0, 0, 0), workers=4) == pytest.approx(40 / 160)  # chunk's
    many = _monte_carlo(seeds=f"range(0,{TABLE_CACHE + 1})", chunk=160)  # rebuilt per chunk
    k, v = many.dims.index("seed"), many.dims.index("speed")
    last = tuple(s - 1 for s in many.shape)  # the last chunk
    seeds = (TABLE_CACHE + 1) % many.chunks[k] or many.chunks[k]
    speeds = many.shape[v] % many.chunks[v] or many.chunks[v]
    assert 2 * (TABLE_CACHE + 1) / many.size < 1 / speeds  # the per-chunk rule is the larger
    assert table_share(many, last, workers=2) == pytest.approx(seeds / (seeds * speeds))
    smooth = build_plan({"sweep": {"axes": {"vehicle": {"speed": "linspace(20,100,12)"}}}},
                        file_option_loader()).grid
    assert table_share(smooth, (0,) * len(smooth.dims)) == pytest.approx(
        1 / math.prod(smooth.chunks))  # one road (smooth: it costs nothing)


def test_the_sample_runs_the_lane_batches_whole(monkeypatch):
    grid = _monte_carlo(chunk=160)
    calls = []
    monkeypatch.setattr("vbi.engine.run_batch", lambda batch, **kw: calls.append(len(batch)))
    per, warmup, in_lanes = estimate.time_sample(grid)
    size = 40 * estimate.LANE_ROWS
    assert in_lanes == estimate.SAMPLE and calls == [size] * (estimate.SAMPLE + 1)  # + warm-up
    assert per > 0  # the tables' builds, timed apart, though the engine did nothing here
    line = Estimate(per, 1.0, 2, 0.5, 32, warmup, 10, in_lanes).lines()[0]
    assert "timed on 32 random scenarios, 32 of them among their chunk's seeds as lanes" in line
