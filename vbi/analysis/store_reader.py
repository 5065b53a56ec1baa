"""Open and read a finished sweep store for analysis, with one-line errors for anything
that is not one (the sweep layer's :mod:`vbi.sweep.store` writes it).

A store is a local directory or an fsspec URL (``file://``, ``memory://``, ``s3://``,
``gs://``); where it is, its layout and its records are the sweep layer's
(:mod:`vbi.sweep.location`, :mod:`vbi.sweep.store`): this module only asks it.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import xarray as xr

from vbi.errors import ConfigError


class StoreError(ValueError):
    """The path is not a readable Zarr store, or the store lacks a needed variable."""


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _open(path: Any) -> xr.Dataset:
    with warnings.catch_warnings():
        # zarr 3 warns about consolidated metadata and string dtypes on every read;
        # neither is actionable for someone reading a store.
        warnings.filterwarnings("ignore", module=r"zarr(\.|$)")
        warnings.filterwarnings("ignore", message=r".*[Cc]onsolidated metadata.*")
        try:
            return xr.open_zarr(path, consolidated=True)
        except (OSError, ValueError, KeyError, TypeError):
            return xr.open_zarr(path, consolidated=False)


#: ``verify="auto"`` hashes every recorded chunk up to this many bytes, checks sizes above.
AUTO_HASH_BYTES = 512 * 2**20


def verify(path: str | Path, hashes: bool | str = "auto") -> None:
    """Refuse a damaged sweep store: its metadata, and every recorded chunk.

    Stores written before the integrity records (no ``integrity`` root attribute) pass.

    Parameters
    ----------
    hashes : True hashes every recorded chunk file against its record, False checks
        their sizes only, ``"auto"`` hashes up to :data:`AUTO_HASH_BYTES` in all

    Raises
    ------
    StoreError
        One line naming the first damaged metadata file or chunk file.
    """
    from vbi.sweep import store

    repair = "rerun the vbi-sweep command that wrote it to repair it"
    found = store.root_attrs(path)
    if found is None:  # not a group (then _open reports it), or a damaged sweep store
        if store.attributes_copy(path) is not None:
            raise StoreError(f"{path}: damaged metadata: zarr.json (unreadable); {repair}")
        return
    if not store.has_records(found):
        return
    problems = store.metadata_problems(path)
    if problems:
        raise StoreError(f"{path}: damaged metadata: {problems[0]}; {repair}")
    chunks, total = store.recorded_chunks(path)
    if hashes == "auto":
        hashes = total <= AUTO_HASH_BYTES
    damaged = store.verify_chunks(path, chunks, bool(hashes))
    if damaged:
        chunk, why = min(damaged.items())
        more = f" (and {len(damaged) - 1} more chunks)" if len(damaged) > 1 else ""
        raise StoreError(f"{path}: damaged chunk {chunk}: {why}{more}; {repair}")


def open_store(path: str | Path, variables: Iterable[str] = (), hashes: bool | str = "auto"
               ) -> xr.Dataset:
    """Open a sweep store (a Zarr directory) lazily, after checking it (:func:`verify`).

    Parameters
    ----------
    path : str or Path
        The store's directory or URL (``file://``, ``memory://``, ``s3://``, ``gs://``).
    variables : iterable of str, optional
        Variables that must be present (data variables or coordinates).
    hashes : bool or "auto"
        How chunks are checked against the store's records (see :func:`verify`).

    Returns
    -------
    xarray.Dataset
        Dask-backed; nothing is loaded until a value is needed.

    Raises
    ------
    StoreError
        One line naming the path if it does not exist, is not a Zarr store, holds no
        data variables, or lacks any of ``variables`` (listing what it has); one line
        naming the file if its metadata or a chunk is damaged.
    """
    from vbi.sweep.location import locate

    try:
        where = locate(path)
    except ConfigError as exc:
        raise StoreError(f"{path}: {exc.reason}") from None
    if not where.exists():
        raise StoreError(f"{path}: no such file or directory")
    if where.local and not Path(where.root).is_dir():
        raise StoreError(f"{path}: not a Zarr store (a store is a directory)")
    verify(path, hashes)
    try:
        ds = _open(where.zarr_store(read_only=True))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise StoreError(f"{path}: not a Zarr store ({_first_line(exc)})") from None
    if not ds.data_vars:
        raise StoreError(f"{path}: the store holds no data variables")
    missing = [v for v in variables if v not in ds.variables]
    if missing:
        have = ", ".join(sorted(map(str, ds.data_vars)))
        raise StoreError(f"{path}: missing variable(s) {', '.join(missing)}; the store has: {have}")
    return ds
