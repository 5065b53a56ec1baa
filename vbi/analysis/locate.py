"""Where the README's main job puts its store, found from any folder of the repository."""

from __future__ import annotations

import os
from pathlib import Path

#: The store the README's main job (``vbi-sweep``) writes, relative to the repository root.
DEFAULT_STORE = Path("results") / "sweep.zarr"


def repository_root(start: str | Path | None = None) -> Path | None:
    """The nearest folder at or above ``start`` (default: cwd) holding vbi's pyproject.toml.

    Parameters
    ----------
    start : folder to search from (None: the current directory)
    """
    here = Path.cwd() if start is None else Path(start)
    for folder in (here.resolve(), *here.resolve().parents):
        if (folder / "pyproject.toml").is_file() and (folder / "vbi").is_dir():
            return folder
    return None


def default_store(start: str | Path | None = None) -> Path:
    """``$VBI_STORE`` if set, else ``<repository root>/results/sweep.zarr``.

    Parameters
    ----------
    start : folder to search from (None: the current directory)

    So a notebook finds the main job's store whether it runs from the repository root
    or from ``notebooks/``; outside a checkout it falls back to ``results/sweep.zarr``
    relative to ``start``.
    """
    env = os.environ.get("VBI_STORE")
    if env:
        return Path(env)
    root = repository_root(start)
    base = root if root is not None else Path.cwd() if start is None else Path(start)
    return base / DEFAULT_STORE
