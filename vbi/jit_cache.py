"""numba's on-disk cache kept in step with vbi's sources.

numba keys a cached function on its own source file only: a jitted function that calls a
jitted function of another module keeps that callee's old machine code after the other
module changes (an editable install after ``git pull``, a developer's edit), and computes
silently with it; so does a constant imported from another module, which numba freezes
into the machine code. :func:`refresh`, run when vbi is imported, clears the cached
functions of vbi's jitted modules when any of the sources they are built from (the jitted
modules and every package module they import, transitively) has changed since the cache
was written (a digest of them is stamped next to each cache directory); they then compile
afresh.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
from collections.abc import Iterable
from pathlib import Path

#: the digest of the jitted modules' sources the cache in a directory was written with
STAMP = "vbi-jit-sources.sha256"
#: a module is jitted when its source holds one of these
MARKERS = (b"@njit", b"numba.njit", b"numba.jit", b"@jit(")
PACKAGE = Path(__file__).resolve().parent


def jit_sources(root: Path = PACKAGE) -> list[Path]:
    """The jitted modules under ``root`` (their source mentions a numba decorator), sorted.

    Parameters
    ----------
    root : a package directory
    """
    return sorted(p for p in Path(root).rglob("*.py")
                  if "__pycache__" not in p.parts and any(m in p.read_bytes() for m in MARKERS))


def watched_sources(root: Path = PACKAGE, jitted: list[Path] | None = None) -> list[Path]:
    """The jitted modules under ``root`` and the package's modules they import,
    transitively (absolute imports of the package ``root.name``), sorted.

    Parameters
    ----------
    root : a package directory
    jitted : its :func:`jit_sources`, if already read
    """
    root = Path(root)
    todo = list(jit_sources(root) if jitted is None else jitted)
    seen = set(todo)
    while todo:
        for module in _imported(todo.pop(), root):
            if module not in seen:
                seen.add(module)
                todo.append(module)
    return sorted(seen)


_FROM = re.compile(rb"^[ \t]*from[ \t]+([\w.]+)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)", re.M)
_IMPORT = re.compile(rb"^[ \t]*import[ \t]+([\w., \t]+)", re.M)


def _imported(source: Path, root: Path) -> set[Path]:
    """The modules of the package at ``root`` that ``source`` imports (absolute imports;
    read by pattern, not parsed: ast took 0.17 s for vbi's 20, this a few ms)."""
    names = []
    text = source.read_bytes()
    for module, imported in _FROM.findall(text):
        imported = re.sub(rb"#[^\n]*", b"", imported).strip(b"()")
        names += [module, *(module + b"." + n.split()[0] for n in imported.split(b",") if n.split())]
    for imported in _IMPORT.findall(text):
        names += [n.split()[0] for n in imported.split(b",") if n.split()]
    found = set()
    for name in names:
        parts = name.decode().split(".")
        if parts[0] != root.name:
            continue
        for candidate in (root.joinpath(*parts[1:]).with_suffix(".py"),
                          root.joinpath(*parts[1:], "__init__.py")):
            if candidate.is_file():
                found.add(candidate)
    return found


def sources_digest(paths: Iterable[Path], root: Path = PACKAGE) -> str:
    """SHA-256 over the modules' paths relative to ``root`` and their bytes.

    Parameters
    ----------
    paths : source files under root
    root : the package directory they are named relative to
    """
    digest = hashlib.sha256()
    for path in sorted(paths):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


@functools.cache
def package_digest() -> str:
    """The digest of vbi's own :func:`watched_sources`, read once per process: the sources
    of the code this process runs (vbi.engine.unrolled names its modules by it)."""
    return sources_digest(watched_sources())


def cache_dir(source: Path) -> Path | None:
    """Where numba caches the functions of ``source`` (its locators, in numba's order:
    NUMBA_CACHE_DIR, the ``__pycache__`` next to it, the user-wide cache), or None.

    Parameters
    ----------
    source : a module's source file
    """
    from numba.core import caching

    # CacheImpl in numba 0.68, _CacheImpl before
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    for locator_class in impl._locator_classes:
        locator = locator_class.from_function(_placeholder, str(source))
        if locator is not None:
            return Path(locator.get_cache_path())
    return None


def _placeholder():
    """A function for numba's locators, which read only its first line number."""


def refresh(root: Path = PACKAGE) -> int:
    """Clear numba's cached functions of the jitted modules under ``root`` wherever the
    stamp next to them differs from the digest of :func:`watched_sources`, then stamp it.

    Returns the number of cache files removed. A cache directory that cannot be written
    is left as it is (numba then falls back to another, or compiles in memory).

    Parameters
    ----------
    root : the package directory (vbi's own by default)
    """
    sources = jit_sources(root)
    digest = (package_digest() if Path(root) == PACKAGE
              else sources_digest(watched_sources(root, sources), root))
    by_dir: dict[Path, set[str]] = {}
    for source in sources:
        where = cache_dir(source)
        if where is not None:
            by_dir.setdefault(where, set()).add(source.stem)
    removed = 0
    for where, stems in by_dir.items():
        stamp = where / STAMP
        try:
            if stamp.exists() and stamp.read_text().strip() == digest:
                continue
            for stem in stems:  # numba's files: <module>.<qualname>-<line>.pyXY[.N].nbi/.nbc
                for pattern in (f"{stem}.*.nbi", f"{stem}.*.nbc"):
                    for cached in where.glob(pattern):
                        cached.unlink(missing_ok=True)
                        removed += 1
            partial = where / f"{STAMP}.{os.getpid()}"
            partial.write_text(digest + "\n")
            os.replace(partial, stamp)  # atomic: concurrent imports read one stamp or another
        except OSError:
            continue
    return removed
