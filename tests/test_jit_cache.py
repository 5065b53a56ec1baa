"""vbi.jit_cache: after a jitted callee's module changes, its cached callers compile afresh.

numba keys a cached function on its own file only, so a caller cached before its callee's
module changed keeps running the old callee. A two-module package in a temporary
directory (``b.g`` cached, calling ``a.f``) is run in fresh processes: with
:func:`vbi.jit_cache.refresh` before the call, an edit of ``a.py`` alone reaches ``g``;
so does an edit of a plain module whose constant ``g`` uses; unchanged sources keep the
cache (nothing removed, nothing recompiled); vbi's jitted modules and the modules they
import are the ones it watches.
"""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

from vbi import jit_cache

CALLEE = """
from numba import njit


@njit(cache=True)
def f():
    return {value}
"""
CALLER = """
from numba import njit

from pk.a import f
from pk.c import OFFSET


@njit(cache=True)
def g():
    return f() + OFFSET
"""
RUN = """
import sys
from pathlib import Path
from vbi.jit_cache import refresh
removed = refresh(Path(sys.argv[1]) / "pk") if sys.argv[2] == "1" else 0
from pk.b import g
print(removed, g())
"""


def _package(root: Path, value: int, offset: int = 0) -> None:
    pk = root / "pk"
    pk.mkdir(exist_ok=True)
    (pk / "__init__.py").write_text("")
    (pk / "c.py").write_text(f"OFFSET = {offset}\n")  # not jitted: numba freezes the value
    (pk / "a.py").write_text(textwrap.dedent(CALLEE.format(value=value)))
    (pk / "b.py").write_text(textwrap.dedent(CALLER))


def _call(root: Path, refresh: bool) -> tuple[int, int]:
    """(cache files removed, g()) in a fresh process."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), *sys.path])}
    env.pop("NUMBA_CACHE_DIR", None)  # the package's own __pycache__
    done = subprocess.run([sys.executable, "-c", RUN, str(root), "1" if refresh else "0"],
                          capture_output=True, text=True, env=env, timeout=300, check=True)
    removed, value = done.stdout.split()
    return int(removed), int(value)


def test_an_edited_callee_reaches_its_cached_caller(tmp_path):
    _package(tmp_path, 1)
    assert _call(tmp_path, True)[1] == 1
    cached = sorted((tmp_path / "pk" / "__pycache__").glob("b.g-*.nbi"))
    assert cached, "g was not cached"
    _package(tmp_path, 2)  # the callee's module only
    removed, value = _call(tmp_path, True)
    assert value == 2
    assert removed >= 2  # at least g's and f's index


def test_an_edited_constant_reaches_the_cached_function(tmp_path):
    _package(tmp_path, 1, offset=10)
    assert _call(tmp_path, True)[1] == 11
    _package(tmp_path, 1, offset=20)
    assert _call(tmp_path, True)[1] == 21


def test_unchanged_sources_keep_the_cache(tmp_path):
    _package(tmp_path, 3)
    assert _call(tmp_path, True) == (0, 3)  # nothing cached yet: nothing to remove
    files = sorted(p.name for p in (tmp_path / "pk" / "__pycache__").glob("*.nb[ic]"))
    assert _call(tmp_path, True) == (0, 3)
    assert sorted(p.name for p in (tmp_path / "pk" / "__pycache__").glob("*.nb[ic]")) == files
    assert (tmp_path / "pk" / "__pycache__" / jit_cache.STAMP).read_text().strip() == \
        jit_cache.sources_digest(jit_cache.watched_sources(tmp_path / "pk"), tmp_path / "pk")


def test_vbi_watches_its_jitted_modules():
    names = {p.relative_to(jit_cache.PACKAGE).as_posix() for p in jit_cache.jit_sources()}
    assert {"road.py", "engine/kernel.py", "engine/rough.py", "engine/ride.py",
            "engine/moving_force.py"} <= names
    watched = {p.relative_to(jit_cache.PACKAGE).as_posix() for p in jit_cache.watched_sources()}
    assert names < watched
    assert {"control/base.py", "vehicle.py", "errors.py"} <= watched  # the kernel's imports
    assert "config.py" not in names and "engine/batch.py" not in names
    assert not {"cli/sweep.py", "sweep/grid.py", "cli/report.py"} & watched


def test_the_digest_follows_every_byte(tmp_path):
    _package(tmp_path, 4)
    sources = jit_cache.jit_sources(tmp_path / "pk")
    assert [p.name for p in sources] == ["a.py", "b.py"]
    assert [p.name for p in jit_cache.watched_sources(tmp_path / "pk")] == ["a.py", "b.py", "c.py"]
    before = jit_cache.sources_digest(sources, tmp_path / "pk")
    (tmp_path / "pk" / "b.py").write_text(CALLER + " ")
    assert jit_cache.sources_digest(sources, tmp_path / "pk") != before
