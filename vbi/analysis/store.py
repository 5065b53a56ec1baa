"""Open a sweep store for analysis, with one-line errors for anything that is not one."""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from pathlib import Path

import xarray as xr


class StoreError(ValueError):
    """The path is not a readable Zarr store, or the store lacks a needed variable."""


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _open(path: Path) -> xr.Dataset:
    with warnings.catch_warnings():
        # zarr 3 warns about consolidated metadata and string dtypes on every read;
        # neither is actionable for someone reading a store.
        warnings.filterwarnings("ignore", module=r"zarr(\.|$)")
        warnings.filterwarnings("ignore", message=r".*[Cc]onsolidated metadata.*")
        try:
            return xr.open_zarr(path, consolidated=True)
        except (OSError, ValueError, KeyError, TypeError):
            return xr.open_zarr(path, consolidated=False)


def open_store(path: str | Path, variables: Iterable[str] = ()) -> xr.Dataset:
    """Open a sweep store (a Zarr directory) lazily.

    Parameters
    ----------
    path : str or Path
        The store's directory.
    variables : iterable of str, optional
        Variables that must be present (data variables or coordinates).

    Returns
    -------
    xarray.Dataset
        Dask-backed; nothing is loaded until a value is needed.

    Raises
    ------
    StoreError
        One line naming the path if it does not exist, is not a Zarr store, holds no
        data variables, or lacks any of ``variables`` (listing what it has).
    """
    path = Path(path)
    if not path.exists():
        raise StoreError(f"{path}: no such file or directory")
    if not path.is_dir():
        raise StoreError(f"{path}: not a Zarr store (a store is a directory)")
    try:
        ds = _open(path)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise StoreError(f"{path}: not a Zarr store ({_first_line(exc)})") from None
    if not ds.data_vars:
        raise StoreError(f"{path}: the store holds no data variables")
    missing = [v for v in variables if v not in ds.variables]
    if missing:
        have = ", ".join(sorted(map(str, ds.data_vars)))
        raise StoreError(f"{path}: missing variable(s) {', '.join(missing)}; the store has: {have}")
    return ds
