"""A regular install works outside the checkout (issue 12, "Why" bullet 1 and item 1).

A wheel is built from a copy of the sources (``pip wheel --no-deps``), installed into a
fresh venv outside the checkout, and its commands are run from an empty temporary
directory: the wheel ships the config tree (vbi/conf, found as ``pkg://vbi.conf``) and no
top-level ``pipelines`` package; ``vbi-sweep sweep=smoke --dry-run`` (on main:
"Primary config directory not found") and ``vbi-sweep sweep=smoke`` write the store
there, ``vbi-report`` reads it, ``vbi --version`` and ``python -m vbi`` answer.

Quick: the venv reuses this environment's installed dependencies through a ``.pth``
line (nothing is downloaded; the editable vbi of this environment is not activated by
it, which the test checks), and numba's cache of the checkout's kernel is copied next to
the installed kernel with the same source timestamps, so that the run does not spend a
minute compiling (if the copy does not match, numba just compiles: slower, not wrong).
"""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest

from vbi import jit_cache

ROOT = Path(__file__).resolve().parents[1]


def _run(args, cwd, env, timeout=600):
    return subprocess.run([str(a) for a in args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv bin directory, environment, the wheel, the numba cache files copied into it)
    of a fresh install of vbi."""
    base = tmp_path_factory.mktemp("install")
    source = base / "src"
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, source / name)
    shutil.copytree(ROOT / "vbi", source / "vbi",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PIP_NO_INPUT"] = "1"
    wheels = base / "wheels"
    out = _run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                "-q", "-w", wheels, source], base, env)
    assert out.returncode == 0, out.stderr
    (wheel,) = wheels.glob("vbi-*.whl")
    venv = base / "venv"
    out = _run([sys.executable, "-m", "venv", "--without-pip", venv], base, env)
    assert out.returncode == 0, out.stderr
    purelib = Path(sysconfig.get_path("purelib", vars={"base": str(venv),
                                                       "platbase": str(venv)}))
    out = _run([sys.executable, "-m", "pip", "--python", venv / "bin" / "python", "install",
                "--no-deps", "-q", wheel], base, env)
    assert out.returncode == 0, out.stderr
    # then this environment's dependencies, without its editable vbi (a plain path line:
    # the .pth files there, the editable finder's among them, are not processed)
    (purelib / "_vbi_test_deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    copied = _copy_numba_cache(ROOT / "vbi", purelib / "vbi")
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    return venv / "bin", env, wheel, copied


def _copy_numba_cache(checkout: Path, installed: Path) -> list[Path]:
    """numba's cache files of the checkout, beside the installed sources (same stamps);
    returns the compiled functions' files (.nbc) copied."""
    copied = []
    for cache in checkout.rglob("__pycache__"):
        files = [*cache.glob("*.nbi"), *cache.glob("*.nbc")]
        if not files:
            continue
        # without vbi's stamp of the sources the cache was built from, the installed
        # vbi's jit_cache.refresh() takes the copy for stale and clears it at import
        files += [p for p in [cache / jit_cache.STAMP] if p.exists()]
        target = installed / cache.parent.relative_to(checkout) / "__pycache__"
        target.mkdir(parents=True, exist_ok=True)
        for f in files:
            shutil.copy2(f, target / f.name)
            if f.suffix == ".nbc":
                copied.append(target / f.name)
        for src in cache.parent.glob("*.py"):
            dst = installed / src.relative_to(checkout)
            if dst.exists() and dst.read_bytes() == src.read_bytes():
                stat = src.stat()
                os.utime(dst, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    return copied


def test_the_wheel_ships_the_config_tree_and_no_pipelines_package(installed):
    _, _, wheel, _ = installed
    names = zipfile.ZipFile(wheel).namelist()
    assert "vbi/conf/config.yaml" in names and "vbi/conf/sweep/smoke.yaml" in names
    assert "vbi/conf/__init__.py" in names and "vbi/cli/sweep.py" in names
    tops = {n.split("/")[0] for n in names}
    assert tops == {"vbi", next(t for t in tops if t.endswith(".dist-info"))}, tops


def test_commands_answer_from_a_fresh_venv(installed, tmp_path):
    bin_dir, env, _, copied = installed
    out = _run([bin_dir / "python", "-c", "import vbi, vbi.conf; print(vbi.__file__)"],
               tmp_path, env)
    assert out.returncode == 0, out.stderr
    # the installed vbi kept the copied kernels (it checks them against its sources at
    # import; a copy it took for stale would be cleared and every command below compile)
    assert all(f.exists() for f in copied), [f.name for f in copied if not f.exists()]
    assert str(bin_dir.parent) in out.stdout and str(ROOT) not in out.stdout
    out = _run([bin_dir / "vbi", "--version"], tmp_path, env)
    assert out.returncode == 0 and out.stdout.startswith("vbi "), out.stderr
    out = _run([bin_dir / "python", "-m", "vbi"], tmp_path, env)
    assert out.returncode == 0 and "vbi-sweep" in out.stdout and "vbi-report" in out.stdout
    out = _run([bin_dir / "vbi-sweep", "--info"], tmp_path, env)
    assert out.returncode == 0, out.stderr
    assert "main: pkg://vbi.conf" in out.stdout and "sweep: default, paper, smoke" in out.stdout
    out = _run([bin_dir / "vbi-sweep", "sweep=smoke", "--dry-run"], tmp_path, env)
    assert out.returncode == 0, out.stderr
    assert "vbi-sweep: 40 scenarios on" in out.stdout and "estimated run time" in out.stdout
    assert list(tmp_path.iterdir()) == []


def test_sweep_and_report_from_a_fresh_venv(installed, tmp_path):
    import xarray as xr

    bin_dir, env, _, _ = installed
    # one worker process: the install is the subject, not the parallel run
    out = _run([bin_dir / "vbi-sweep", "sweep=smoke", "sweep.progress=false",
                "cluster.n_workers=1"], tmp_path, env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[0] == "vbi-sweep: 40 scenarios: 40 done, 0 failed, 0 pending"
    store = tmp_path / "results" / "sweep.zarr"
    ds = xr.open_zarr(store, consolidated=True)
    assert (ds["status"].values == 1).all() and np.isfinite(ds["daf"].values).all()
    assert ds["daf"].dims == ("speed", "n_modes", "tmd", "controller")
    out = _run([bin_dir / "vbi-report", store], tmp_path, env)
    assert out.returncode == 0, out.stderr
    report = tmp_path / "results" / "report" / "sweep"
    assert (report / "summary.md").is_file() and (report / "critical_speeds.csv").is_file()
    assert "40 scenarios" in (report / "summary.md").read_text() or \
        "40" in (report / "summary.md").read_text()
