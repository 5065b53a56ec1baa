"""What a (possibly partial) store holds: done, failed and pending scenarios.

A sweep that is still running, or was killed, leaves pending scenarios (status 0);
a scenario whose integration diverged is failed (status 2). Both are NaN in every
analysis; this module says where they are so that figures and tables can mark them
instead of drawing through them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
import xarray as xr

from vbi.analysis._validate import coord_values, to_python
from vbi.results import STATUS, STATUS_DONE

STATUS_NAMES = {code: name for name, code in STATUS.items()}


def status_array(ds: xr.Dataset) -> xr.DataArray | None:
    """The loaded ``status`` variable, or None for a store without one.

    Parameters
    ----------
    ds : a sweep store (or a Dataset following the contract)
    """
    if "status" not in ds.variables:
        return None
    return ds["status"].load()


def coverage_table(ds: xr.Dataset, keep: Sequence[str]) -> pd.DataFrame:
    """Counts of done, failed and pending scenarios per combination of ``keep`` dims.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep store with a ``status`` variable.
    keep : sequence of str
        Dimensions that name a combination (e.g. every sweep dim except ``speed``);
        the counts are over the remaining ones.

    Returns
    -------
    pandas.DataFrame
        One row per combination: the ``keep`` labels, then ``done``, ``failed``,
        ``pending`` and ``total``. Empty if the store has no ``status``.
    """
    status = status_array(ds)
    if status is None:
        return pd.DataFrame()
    keep = [d for d in keep if d in status.dims]
    counted = [d for d in status.dims if d not in keep]
    counts = {}
    for code, name in STATUS_NAMES.items():
        hit = (status == code).astype(int)
        counts[name] = hit.sum(counted) if counted else hit
    rows = []
    labels = [coord_values(status, d) for d in keep]
    for index in np.ndindex(*(status.sizes[d] for d in keep)):
        where = {d: int(i) for d, i in zip(keep, index, strict=True)}
        row = {d: to_python(labels[k][index[k]]) for k, d in enumerate(keep)}
        for name in ("done", "failed", "pending"):
            row[name] = int(counts[name].isel(where).values)
        row["total"] = row["done"] + row["failed"] + row["pending"]
        rows.append(row)
    return pd.DataFrame(rows, columns=[*keep, "done", "failed", "pending", "total"])


def coverage_line(ds: xr.Dataset, keep: Sequence[str]) -> str:
    """One Markdown line: totals, and how many combinations are incomplete.

    Parameters
    ----------
    ds : the store
    keep : dims whose combinations are counted (the rest are summed over)
    """
    status = status_array(ds)
    if status is None:
        return "- scenarios: no `status` variable (a single result?)"
    values = np.asarray(status.values)
    total = {name: int(np.sum(values == code)) for code, name in STATUS_NAMES.items()}
    line = (
        f"- coverage: {values.size} scenarios, {total['done']} done, {total['failed']} failed, "
        f"{total['pending']} pending"
    )
    table = coverage_table(ds, keep)
    if keep and not table.empty:
        short = table[table["done"] < table["total"]]
        line += f"; {len(table) - len(short)} of {len(table)} combinations complete"
    return line


def incomplete(table: pd.DataFrame) -> pd.DataFrame:
    """The rows of a :func:`coverage_table` with a failed or pending scenario.

    Parameters
    ----------
    table : a :func:`coverage_table`
    """
    if table.empty:
        return table
    return table[table["done"] < table["total"]]


def done_mask(ds: xr.Dataset, like: xr.DataArray) -> xr.DataArray | None:
    """True where the scenario is done, broadcast to ``like``'s sweep dims (or None).

    Parameters
    ----------
    ds : the store
    like : the array whose sweep dims the mask takes
    """
    status = status_array(ds)
    if status is None:
        return None
    done = status == STATUS_DONE
    extra = [d for d in done.dims if d not in like.dims]
    if extra:  # the scenarios under one cell of ``like``: done only if all of them are
        done = done.all(extra)
    return done
