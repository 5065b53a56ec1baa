"""The sweep's Zarr store: template, compatibility check, region writes, status.

This module is the only one that writes the store. Layout (see docs/sweep.md):

- one dimension per axis (``speed``, ``n_modes``, ``tmd``, ``controller``, ...) with
  its coordinate, plus ``mode`` (1..max n_modes), ``tmd_index`` (0..largest layout - 1)
  and, with histories, ``time``;
- per scenario: the peaks of :data:`vbi.results.PEAKS`, ``tmd_stroke_max(..., tmd_index)``,
  the devices as simulated (:data:`vbi.results.TMD_CONSTANTS`: ``tmd_mass``,
  ``tmd_stiffness``, ``tmd_damping`` on ``tmd_index``, resolved from any tuning rule)
  and ``status`` (int8, 0 pending / 1 done / 2 failed); with histories the series of
  :data:`vbi.results.HISTORIES` on ``time`` (Zarr shards of one task's region, inner
  chunks of one scenario, so reading one history is one small read), and, when a
  vehicle of the grid has more than one body, axle or suspension, those of
  :data:`vbi.results.VEHICLE_HISTORIES` on (``time``, ``body`` | ``axle`` |
  ``suspension``) (:func:`part_series`);
- ``frequency``, ``critical_speed_paper``, ``critical_speed_resonance`` on ``mode`` and
  any swept bridge dims they depend on; ``tmd_span_fraction`` on ``tmd_index``.

The template is written with ``compute=False`` into a temporary directory that is
then renamed into place, so a store at ``store.path`` always has complete metadata.
Each task writes whole chunks of its own region (plain Zarr writes into the template's
arrays, which is what ``to_zarr(region=..., mode="r+")`` does, without its per-call cost),
``status`` last, then a record of what it wrote (below); no two tasks ever write one chunk.

Integrity (stores with the root attribute ``integrity``): after its writes each task
records, under ``.vbi/chunks/<chunk>.json`` inside the store, the size and BLAKE2b hash of
every chunk file it wrote (``null`` for a chunk left unwritten because it holds only fill
values). :func:`verify_chunks` checks finished chunks against these records (sizes, or
hashes too) and :func:`check_metadata` checks every metadata file against the template.
The keys go through Zarr's store API, so the records work on any Zarr store.

Where (:mod:`vbi.sweep.location`): ``path`` is a local directory or an fsspec URL
(``memory://``, ``s3://``, ``gs://``). A local template is written into a temporary
directory and renamed into place; on an object store (no rename) the template is built in
memory and copied key by key: the attributes' copy first, the root ``zarr.json`` last, so an
interrupted copy is a store with missing metadata, which a resume rebuilds from the
template like any damaged metadata (:func:`check_metadata`). An overwrite deletes the old
keys the other way round (root ``zarr.json`` first, the attributes' copy last).
"""

from __future__ import annotations

import asyncio
import datetime as _dt
import hashlib
import itertools
import json
import os
import shutil
import subprocess
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
import zarr
import zarr.api.asynchronous as zarr_async
from zarr.buffer import default_buffer_prototype
from zarr.buffer.cpu import Buffer

from vbi.config import SOLVER_LIMITS, resolve
from vbi.engine.moving_force import band_label
from vbi.errors import ConfigError
from vbi.model import Bridge
from vbi.results import (
    BODY_PEAKS,
    ENVELOPES,
    HISTORIES,
    MODAL,
    PEAKS,
    POINT_PEAKS,
    STATUS_ATTRS,
    STATUS_PENDING,
    TMD_CONSTANTS,
    TMD_PEAKS,
    VEHICLE_HISTORIES,
    attrs,
)
from vbi.sweep.grid import Grid
from vbi.sweep.location import Location, locate, run_async

if TYPE_CHECKING:  # xarray and dask.array load lazily: workers only write with zarr
    import xarray as xr

SERIES = tuple(name for name in HISTORIES if name != "tmd_disp")


def part_series(grid: Grid) -> dict[str, int]:
    """The per-part histories a grid's store holds (name: size of its body / axle /
    suspension dim); empty unless some vehicle has more than one body, axle or
    suspension and histories are on.

    Parameters
    ----------
    grid : the sweep's grid
    """
    if not (grid.histories and grid.n_axle):
        return {}
    sizes = {"body": grid.n_body, "axle": grid.n_axle, "suspension": grid.n_suspension}
    return {name: sizes[dim] for name, (dim, *_) in VEHICLE_HISTORIES.items() if sizes[dim]}
MODAL_NAMES = tuple(MODAL)
SWEPT = "<swept>"
#: Root attribute of stores whose tasks record their chunks (value: the record format).
INTEGRITY = "chunk-records-1"
#: Store key prefix of the per-chunk records.
RECORDS = ".vbi/chunks"
#: Store key of the copy of the root attributes.
ATTRIBUTES = ".vbi/attributes.json"


# ---------------------------------------------------------------------------------------
# spec and fingerprint
def _values_hash(values: Sequence[Any]) -> str:
    text = json.dumps([repr(v) for v in values])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def sweep_spec(grid: Grid, history_dt: float | None = None) -> dict[str, Any]:
    """What the results depend on: physics, axes, history axis (not cluster or store).

    Swept keys of the base config are replaced by ``<swept>``, so their (unused) base
    values do not count.
    """
    physics = resolve(grid.base)
    physics["output"]["history_dt"] = history_dt
    if physics["output"].get("acceleration_band") is None:
        # every mode, the definition before the key existed: older stores keep their
        # fingerprint
        physics["output"].pop("acceleration_band", None)
    if physics["output"].get("vehicle_window") == "run":
        # the vehicle's peaks over the run, as before the key existed
        physics["output"].pop("vehicle_window", None)
    for key in SOLVER_LIMITS:  # they bound the work, not the results
        physics["solver"].pop(key, None)
    axes = {}
    for axis in grid.axes:
        if axis.group:
            physics[axis.path[0]] = SWEPT
            options = {str(o): resolve({axis.path[0]: dict(axis.options[o])})[axis.path[0]]
                       for o in axis.values}
        else:
            node = physics
            for key in axis.path[:-1]:
                node = node[key]
            if isinstance(node, dict):  # (not inside a section a group axis replaced)
                node[axis.path[-1]] = SWEPT
            options = None
        entry: dict[str, Any] = {"dim": axis.dim, "values": axis.describe(),
                                 "values_sha": _values_hash(axis.values)}
        if options is not None:
            entry["options"] = options
        axes[axis.key] = entry
    out: dict[str, Any] = {"physics": physics, "axes": axes}
    if grid.histories:
        out["time"] = {"step": grid.time_step, "n": grid.n_time}
    return out


def fingerprint(spec: Mapping[str, Any]) -> str:
    """A short hash of a spec."""
    text = json.dumps(spec, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _flatten(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, Mapping):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(_flatten(value, f"{prefix}.{key}" if prefix else str(key)))
        return out
    if isinstance(node, list):
        out = {}
        for i, value in enumerate(node):
            out.update(_flatten(value, f"{prefix}.{i}"))
        return out if out else {prefix: []}
    return {prefix: node}


def describe_difference(old: Mapping[str, Any], new: Mapping[str, Any], limit: int = 4) -> str:
    """``key: old -> new; ...`` for the keys that differ between two specs."""
    a, b = _flatten(_readable(old)), _flatten(_readable(new))
    diffs = [k for k in sorted(set(a) | set(b), key=lambda k: (not k.startswith("sweep.axes"), k))
             if a.get(k, "<absent>") != b.get(k, "<absent>")]
    parts, shown = [], set()
    for key in diffs:
        name, _, detail = key.partition(" (")
        if name in shown:
            continue
        shown.add(name)
        if detail.startswith("values") and a.get(name) == b.get(name):
            parts.append(f"{name}: the values differ")
        elif detail.startswith("options"):
            where = detail.split(").", 1)[-1]
            parts.append(f"{name} option {where}: {a.get(key, '<absent>')} -> "
                         f"{b.get(key, '<absent>')}")
        else:
            parts.append(f"{name}: {a.get(name, '<absent>')} -> {b.get(name, '<absent>')}")
    if len(parts) > limit:
        parts = [*parts[:limit], f"and {len(parts) - limit} more"]
    return "; ".join(parts) or "the fingerprints differ"


def _readable(s: Mapping[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in s.items() if k not in ("axes", "physics")}
    out.update(s.get("physics", {}))
    for key, entry in s.get("axes", {}).items():
        out[f"sweep.axes.{key}"] = entry.get("values")
        out[f"sweep.axes.{key} (values)"] = entry.get("values_sha")
        if "options" in entry:
            out[f"sweep.axes.{key} (options)"] = entry["options"]
    return out


def git_revision() -> str | None:
    """The commit of the vbi source tree, if it is a git checkout."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    rev = out.stdout.strip()
    if out.returncode != 0 or not rev:
        return None
    dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--", "."],
                           capture_output=True, text=True, timeout=5, check=False)
    return rev + ("-dirty" if dirty.stdout.strip() else "")


# ---------------------------------------------------------------------------------------
# template
def _sweep_coords(grid: Grid) -> dict[str, Any]:
    coords: dict[str, Any] = {a.dim: (a.dim, a.coordinate(), a.attrs()) for a in grid.axes}
    coords["mode"] = ("mode", np.arange(1, grid.n_modes + 1), attrs("mode"))
    if grid.n_tmd:
        coords["tmd_index"] = ("tmd_index", np.arange(grid.n_tmd), attrs("tmd_index"))
    coords["point"] = ("point", np.array(grid.points, dtype=float), attrs("point"))
    if grid.n_body:
        coords["body"] = ("body", np.arange(grid.n_body), attrs("body"))
    for dim, size in (("axle", grid.n_axle), ("suspension", grid.n_suspension)):
        if size:
            coords[dim] = (dim, np.arange(size), attrs(dim))
    if grid.histories:
        coords["time"] = ("time", np.arange(grid.n_time) * grid.time_step, attrs("time"))
    return coords


def _points(grid: Grid, dims: Sequence[int]) -> list[tuple[tuple[int, ...], list[int]]]:
    """(index along ``dims``, full grid index with the other axes at 0) pairs."""
    out = []
    for sub in itertools.product(*(range(grid.axes[k].size) for k in dims)):
        index = [0] * len(grid.axes)
        for k, i in zip(dims, sub, strict=True):
            index[k] = i
        out.append((sub, index))
    return out


def _modal_variables(grid: Grid) -> dict[str, Any]:
    """frequency and critical speeds on the swept bridge dims (not n_modes) and mode."""
    dims = [k for k, a in enumerate(grid.axes)
            if not a.group and a.path[0] == "bridge" and a.path[-1] != "n_modes"]
    shape = [grid.axes[k].size for k in dims] + [grid.n_modes]
    arrays = {name: np.full(shape, np.nan) for name in MODAL_NAMES}
    for sub, index in _points(grid, dims):
        section = resolve(grid.point_config(index))["bridge"]
        bridge = Bridge(**{**section, "n_modes": grid.n_modes})
        arrays["frequency"][sub] = bridge.frequencies
        arrays["critical_speed_paper"][sub] = bridge.critical_speeds_paper
        arrays["critical_speed_resonance"][sub] = bridge.critical_speeds_resonance
    names = (*[grid.axes[k].dim for k in dims], "mode")
    return {name: (names, arrays[name], attrs(name)) for name in MODAL_NAMES}


def _tmd_span_fraction(grid: Grid) -> dict[str, Any]:
    if not grid.n_tmd:
        return {}
    dims = [k for k, a in enumerate(grid.axes) if a.path[0] == "tmd"]
    shape = [grid.axes[k].size for k in dims] + [grid.n_tmd]
    values = np.full(shape, np.nan)
    for sub, index in _points(grid, dims):
        devices = resolve(grid.point_config(index))["tmd"]["devices"]
        values[sub][: len(devices)] = [float(d["span_fraction"]) for d in devices]
    names = (*[grid.axes[k].dim for k in dims], "tmd_index")
    return {"tmd_span_fraction": (names, values, {"units": "1", "long_name":
                                                  "TMD position x / L (NaN: no such TMD)"})}


def template(grid: Grid, root_attrs: Mapping[str, Any]) -> tuple[xr.Dataset, dict[str, Any]]:
    """The store's Dataset (lazy per-scenario variables) and its Zarr encoding."""
    import dask.array as da
    import xarray as xr

    dims, chunks, shape = grid.dims, grid.chunks, grid.shape
    ds = xr.Dataset(coords=_sweep_coords(grid))
    ds = ds.assign_coords(_tmd_span_fraction(grid))
    for name, var in _modal_variables(grid).items():
        ds[name] = var
    encoding: dict[str, dict[str, Any]] = {}

    def lazy(name: str, extra: Sequence[tuple[str, int]], dtype: Any = float, fill: Any = np.nan,
             inner: Sequence[int] | None = None) -> None:
        full_shape = (*shape, *(n for _, n in extra))
        task_chunks = (*chunks, *(n for _, n in extra))
        data = da.full(full_shape, fill, dtype=dtype, chunks=task_chunks)
        ds[name] = ((*dims, *(d for d, _ in extra)), data,
                    STATUS_ATTRS if name == "status" else attrs(name, grid.vehicle_window))
        enc: dict[str, Any] = {"chunks": tuple(inner) if inner else task_chunks}
        if inner:
            enc["shards"] = task_chunks
        if name == "status":
            enc["fill_value"] = fill
        else:
            enc["_FillValue"] = fill
        encoding[name] = enc

    for name in (*PEAKS, *ENVELOPES):
        lazy(name, ())
    for name in POINT_PEAKS:
        lazy(name, (("point", len(grid.points)),))
    if grid.n_body:
        for name in BODY_PEAKS:
            lazy(name, (("body", grid.n_body),))
    if grid.n_tmd:
        for name in (*TMD_PEAKS, *TMD_CONSTANTS):
            lazy(name, (("tmd_index", grid.n_tmd),))
    if grid.histories:
        ones = (1,) * len(dims)
        for name in SERIES:
            lazy(name, (("time", grid.n_time),), inner=(*ones, grid.n_time))
        if grid.n_tmd:
            lazy("tmd_disp", (("tmd_index", grid.n_tmd), ("time", grid.n_time)),
                 inner=(*ones, grid.n_tmd, grid.n_time))
        for name, size in part_series(grid).items():
            dim = VEHICLE_HISTORIES[name][0]
            lazy(name, (("time", grid.n_time), (dim, size)), inner=(*ones, grid.n_time, size))
    lazy("status", (), dtype=np.int8, fill=np.int8(STATUS_PENDING))
    ds.attrs.update(root_attrs)
    return ds, encoding


def root_attributes(config: Mapping[str, Any], spec: Mapping[str, Any]) -> dict[str, Any]:
    """Root attrs: resolved config (YAML), spec (JSON), fingerprint, version, revision."""
    from vbi import __version__

    out = {
        "title": "vbi sweep store",
        "config": yaml.safe_dump(dict(config), sort_keys=False),
        "fingerprint": fingerprint(spec),
        "sweep_spec": json.dumps(spec, sort_keys=True, default=repr),
        "vbi_version": __version__,
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "integrity": INTEGRITY,
        # the modes deck_acc_max sums (output.acceleration_band)
        "acceleration_band": band_label((config.get("output") or {}).get("acceleration_band")),
        # the window of the vehicle's peaks (output.vehicle_window)
        "vehicle_window": (config.get("output") or {}).get("vehicle_window") or "run",
    }
    rev = git_revision()
    if rev:
        out["git_revision"] = rev
    return out


def write_template(path: str | os.PathLike, ds: xr.Dataset, encoding: Mapping[str, Any]) -> None:
    """Write the template, replacing whatever store is at ``path``.

    Locally it is written next to ``path`` and renamed into place; on an object store it is
    copied from memory, root ``zarr.json`` last (see the module docstring).

    Parameters
    ----------
    path : the store's local path or URL
    ds : the template Dataset (:func:`template`)
    encoding : its Zarr encoding
    """
    where = locate(path)
    if not where.local:
        _copy_template(where, _template_keys(ds, encoding))
        return
    path = Path(where.root)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.tmp-{os.getpid()}"
    old = path.parent / f".{path.name}.old-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r".*[Cc]onsolidated metadata.*")
        ds.to_zarr(tmp, mode="w-", compute=False, consolidated=True, zarr_format=3,
                   encoding=dict(encoding))
    # a copy of the root attributes: a damaged root zarr.json can be rebuilt from it
    (tmp / ATTRIBUTES).parent.mkdir(parents=True, exist_ok=True)
    (tmp / ATTRIBUTES).write_bytes(_attributes_bytes(ds.attrs))
    if path.exists():
        path.rename(old)
    tmp.rename(path)
    shutil.rmtree(old, ignore_errors=True)


def _attributes_bytes(root_attrs: Mapping[str, Any]) -> bytes:
    return json.dumps(dict(root_attrs), default=repr).encode()


def _copy_template(where: Location, keys: Mapping[str, bytes]) -> None:
    """Replace an object store's keys by the template's, in an order that a kill at any
    moment leaves either a recognisable (damaged, then repaired) sweep store or nothing."""
    old = set(where.list(""))
    where.delete([k for k in ("zarr.json",) if k in old])
    where.delete(sorted(old - {"zarr.json", ATTRIBUTES}))
    where.delete([k for k in (ATTRIBUTES,) if k in old])
    fs = where.fs
    fs.pipe_file(where.key(ATTRIBUTES), keys[ATTRIBUTES])
    metadata = {where.key(k): v for k, v in keys.items()
                if k.endswith("zarr.json") and k != "zarr.json"}
    fs.pipe(metadata)
    fs.pipe({where.key(k): v for k, v in keys.items()
             if not k.endswith("zarr.json") and k != ATTRIBUTES})
    fs.pipe_file(where.key("zarr.json"), keys["zarr.json"])


# ---------------------------------------------------------------------------------------
# existing stores
def read_attrs(path: str | os.PathLike) -> dict[str, Any] | None:
    """Root attributes of the store at ``path``, None if there is nothing there.

    Raises
    ------
    ConfigError
        If ``path`` exists but is not a vbi sweep store.
    """
    where = locate(path)
    if not where.exists():
        return None
    try:
        group = zarr.open_group(where.zarr_store(read_only=True), mode="r")
        found = dict(group.attrs)
    except Exception as exc:  # zarr raises several kinds for "not a group"
        copy = attributes_copy(path)
        if copy is not None:  # a sweep store whose root zarr.json is damaged
            return copy
        raise ConfigError("store.path", str(path), "exists and is not a Zarr store; move it "
                          f"away or choose another store.path ({type(exc).__name__})") from None
    if "fingerprint" not in found or "status" not in group:
        raise ConfigError("store.path", str(path), "is a Zarr store but not a vbi sweep store; "
                          "choose another store.path")
    return found


def root_attrs(path: str | os.PathLike) -> dict[str, Any] | None:
    """The root attributes of the Zarr group at ``path``; None if it is not a readable group.

    Parameters
    ----------
    path : the store's local path or URL
    """
    try:
        return dict(zarr.open_group(locate(path).zarr_store(read_only=True), mode="r").attrs)
    except Exception:  # zarr raises several kinds for "not a group"
        return None


def attributes_copy(path: str | os.PathLike) -> dict[str, Any] | None:
    """The copy of the root attributes a sweep store keeps (None if absent or unreadable).

    Parameters
    ----------
    path : the store's local path or URL
    """
    raw = locate(path).read(ATTRIBUTES)
    try:
        found = json.loads(raw) if raw is not None else None
    except ValueError:
        return None
    return found if isinstance(found, dict) and "fingerprint" in found else None


def check_compatible(path: str | os.PathLike, found: Mapping[str, Any],
                     spec: Mapping[str, Any]) -> None:
    """Refuse (ConfigError) if the store at ``path`` holds a different sweep."""
    if found.get("fingerprint") == fingerprint(spec):
        return
    try:
        old = json.loads(found.get("sweep_spec", "{}"))
    except json.JSONDecodeError:
        old = {}
    raise ConfigError("store.path", str(path),
                      f"holds a different sweep ({describe_difference(old, spec)}); use "
                      "store.mode=overwrite to replace it, or another store.path")


def missing_variables(path: str | os.PathLike, grid: Grid) -> list[str]:
    """Per-scenario variables this version writes that the store at ``path`` lacks (a
    store from an older vbi: e.g. no ``tmd_stiffness``)."""
    names = [*PEAKS, "status"]
    if grid.n_tmd:
        names += [*TMD_PEAKS, *TMD_CONSTANTS]
    where = locate(path)
    try:
        group = zarr.open_group(where.zarr_store(read_only=True), mode="r")
    except Exception:  # a damaged root zarr.json (check_metadata rebuilds it)
        group = {}
    # an array's folder counts too: its own zarr.json may be damaged (and then rebuilt)
    return [name for name in names if name not in group and not where.isdir(name)]


def store_chunks(path: str | os.PathLike) -> tuple[int, ...] | None:
    """Chunk sizes of ``status`` in an existing store (one chunk = one task); None if no
    metadata says (an object-store template copy killed before any: nothing ran yet)."""
    where = locate(path)
    try:
        array = zarr.open_group(where.zarr_store(read_only=True), mode="r")["status"]
        return tuple(int(c) for c in array.chunks)
    except Exception:  # damaged root metadata (check_metadata rebuilds it): status's own
        raw = where.read("status/zarr.json")
        try:
            meta = json.loads(raw) if raw is not None else None
            return tuple(int(c) for c in meta["chunk_grid"]["configuration"]["chunk_shape"])
        except (ValueError, KeyError, TypeError):
            return None


def read_status(path: str | os.PathLike) -> np.ndarray:
    """The whole ``status`` array (int8, one byte per scenario)."""
    group = zarr.open_group(locate(path).zarr_store(read_only=True), mode="r")
    return np.asarray(group["status"][...], dtype=np.int8)


def pending_chunks(grid: Grid, status: np.ndarray | None) -> list[int]:
    """Chunks with at least one pending scenario (all of them without a status)."""
    if status is None:
        return list(range(grid.n_chunks))
    return [c for c in range(grid.n_chunks) if not status[grid.chunk_region(c)].all()]


# ---------------------------------------------------------------------------------------
# region writes (on the workers)
def write_region(path: str | os.PathLike, grid: Grid, region: Sequence[slice],
                 arrays: Mapping[str, np.ndarray], status: np.ndarray,
                 chunk: int | None = None) -> None:
    """Write one task's region of every variable, then its ``status``, then its record.

    The region is a whole chunk (or shard) of each array, so these are plain Zarr writes
    into the template's arrays: no read-modify-write of a chunk another task owns. Values
    go in as xarray would encode them (floats as they are, NaN being their fill value).

    Parameters
    ----------
    arrays : variable name -> array of the region's shape (plus ``tmd_index`` and
        ``time`` where the variable has them)
    status : int8 array of the region's shape
    chunk : the chunk number; with it, the sizes and hashes of the files written are
        recorded under ``.vbi/chunks/<chunk>.json`` (after ``status``)
    """
    run_async(_write_region(locate(path), tuple(region), arrays,
                            np.asarray(status, dtype=np.int8), chunk))


async def _write_region(location: Location, where: tuple[slice, ...],
                        arrays: Mapping[str, np.ndarray], status: np.ndarray,
                        chunk: int | None = None) -> None:
    # the variables concurrently (one event-loop round trip instead of one per array:
    # about half the time), then status alone, so a chunk is marked done only once its
    # data are on disk; the record last, so a recorded chunk is a finished one
    # locally each array's own zarr.json (cheap); on an object store the root's consolidated
    # copy, one request instead of one per array (a resume checked both against the template)
    group = await zarr_async.open_group(store=await location.async_store(), mode="r+",
                                        use_consolidated=not location.local)
    targets: dict[str, Any] = {}

    async def put(name: str, values: np.ndarray) -> None:
        target = targets[name] = await group.getitem(name)
        if target.ndim != values.ndim:
            raise ValueError(f"{name}: region data has {values.ndim} dims, the store "
                             f"{target.ndim}")
        await target.setitem(where + (slice(None),) * (values.ndim - len(where)), values)

    # every write settles before an error propagates (a retried task must not race
    # with its own leftovers)
    results = await asyncio.gather(*(put(name, values) for name, values in arrays.items()),
                                   return_exceptions=True)
    for result in results:
        if isinstance(result, BaseException):
            raise result
    await put("status", status)
    if chunk is not None:
        await _record(group.store_path.store, targets, where, chunk)


# ---------------------------------------------------------------------------------------
# integrity: per-chunk records, verification, metadata against the template
def _digest(data: bytes) -> str:
    return hashlib.blake2b(data, digest_size=16).hexdigest()


def record_key(chunk: int) -> str:
    """Store key of chunk ``chunk``'s record."""
    return f"{RECORDS}/{chunk}.json"


def _chunk_file(array: Any, where: tuple[slice, ...]) -> str:
    """Store key of the chunk (or shard) file of ``array`` that starts at ``where``."""
    shape = array.metadata.chunk_grid.chunk_shape
    coords = tuple(w.start // c for w, c in zip(where, shape, strict=False))
    coords += (0,) * (len(shape) - len(coords))  # tmd_index and time are never split
    return f"{array.path}/{array.metadata.encode_chunk_key(coords)}"


async def _record(zstore: Any, targets: Mapping[str, Any], where: tuple[slice, ...],
                  chunk: int) -> None:
    proto = default_buffer_prototype()

    async def entry(key: str) -> tuple[str, list | None]:
        data = await zstore.get(key, prototype=proto)
        if data is None:  # all fill values: Zarr writes no file
            return key, None
        raw = data.to_bytes()
        return key, [len(raw), _digest(raw)]

    keys = [_chunk_file(target, where) for target in targets.values()]
    files = dict(await asyncio.gather(*(entry(k) for k in keys)))
    text = json.dumps({"chunk": chunk, "files": files}, sort_keys=True)
    await zstore.set(record_key(chunk), Buffer.from_bytes(text.encode()))


def has_records(found: Mapping[str, Any] | None) -> bool:
    """Whether a store (its root attrs) records its chunks."""
    return bool(found) and found.get("integrity") == INTEGRITY


async def _check_chunk(zstore: Any, chunk: int, hashes: bool) -> str | None:
    proto = default_buffer_prototype()
    raw = await zstore.get(record_key(chunk), prototype=proto)
    if raw is None:
        return f"no record {record_key(chunk)}"
    try:
        files = json.loads(raw.to_bytes())["files"]
    except (ValueError, KeyError, TypeError):
        return f"unreadable record {record_key(chunk)}"
    for key, expected in sorted(files.items()):
        if hashes:
            data = await zstore.get(key, prototype=proto)
            size = None if data is None else len(data.to_bytes())
        else:
            try:
                size = await zstore.getsize(key)
            except FileNotFoundError:
                size = None
        if expected is None:
            if size is not None:
                return f"{key} exists but was not written"
            continue
        if size is None:
            return f"{key} is missing"
        if size != expected[0]:
            return f"{key} has {size} bytes, {expected[0]} written"
        if hashes and _digest(data.to_bytes()) != expected[1]:
            return f"{key} differs from what was written (hash)"
    return None


def verify_chunks(path: str | os.PathLike, chunks: Sequence[int], hashes: bool = False
                  ) -> dict[int, str]:
    """Check finished chunks against their records.

    Parameters
    ----------
    chunks : the chunk numbers to check (those the status marks finished)
    hashes : also hash every file (reads the chunks); sizes only otherwise

    Returns
    -------
    dict
        chunk -> what is wrong, for the damaged ones (missing, truncated or changed
        files, or no record).
    """
    where = locate(path)

    async def run() -> dict[int, str]:
        zstore = await where.async_store(read_only=True)
        reasons = await asyncio.gather(*(_check_chunk(zstore, c, hashes) for c in chunks))
        return {c: r for c, r in zip(chunks, reasons, strict=True) if r is not None}

    return run_async(run())


def recorded_chunks(path: str | os.PathLike) -> tuple[list[int], int]:
    """Chunk numbers that have a record, and the bytes their files hold in all."""
    where = locate(path)
    keys = [k for k in where.list(RECORDS) if k.endswith(".json") and k.count("/") == 2]
    chunks, total = [], 0
    for key, raw in where.read_many(keys).items():
        try:
            chunk = int(key.rsplit("/", 1)[-1].removesuffix(".json"))
            files = json.loads(raw)["files"]
            total += sum(v[0] for v in files.values() if v)
        except (ValueError, KeyError, TypeError):
            continue  # verify_chunks reports an unreadable record of a finished chunk
        chunks.append(chunk)
    return sorted(chunks), total


def metadata_problems(path: str | os.PathLike) -> list[str]:
    """Arrays whose own ``zarr.json`` is missing, unreadable or disagrees with the root's
    consolidated copy (which would hide it from readers and break writers)."""
    where = locate(path)
    try:
        meta = json.loads(where.read("zarr.json"))
        members = meta["consolidated_metadata"]["metadata"]
    except (ValueError, KeyError, TypeError):
        return ["zarr.json (unreadable or without consolidated metadata)"]
    found = where.read_many(f"{name}/zarr.json" for name in members)
    out = []
    for name, entry in sorted(members.items()):
        key = f"{name}/zarr.json"
        if found[key] is None:
            out.append(f"{key} (missing)")
            continue
        try:
            own = json.loads(found[key])
        except ValueError:
            out.append(f"{key} (unreadable)")
            continue
        if _layout(own) != _layout(entry):
            out.append(f"{key} (disagrees with the consolidated metadata)")
    return out


def forget_chunks(path: str | os.PathLike, chunks: Sequence[int]) -> None:
    """Delete the records of chunks about to be recomputed (a kill then leaves them unrecorded)."""
    locate(path).delete(record_key(chunk) for chunk in chunks)


def read_status_safely(path: str | os.PathLike, grid: Grid) -> tuple[np.ndarray, dict[int, str]]:
    """``status``, reading chunk by chunk where the whole read fails.

    Returns the status (unreadable chunks as pending) and chunk -> reason for those.
    """
    try:
        return read_status(path), {}
    except Exception:  # a damaged status chunk: find which
        pass
    array = zarr.open_group(locate(path).zarr_store(read_only=True), mode="r",
                            use_consolidated=False)["status"]
    status = np.zeros(grid.shape, dtype=np.int8)
    bad: dict[int, str] = {}
    for chunk in range(grid.n_chunks):
        region = grid.chunk_region(chunk)
        try:
            status[region] = array[region]
        except Exception as exc:
            key = _chunk_file(array, region)
            bad[chunk] = f"{key} is unreadable ({type(exc).__name__})"
    return status, bad


def _template_store(grid: Grid, root_attrs: Mapping[str, Any]) -> dict[str, bytes]:
    """Every key (metadata, coordinates, analytic variables) a fresh template writes."""
    return _template_keys(*template(grid, root_attrs))


def _template_keys(ds: xr.Dataset, encoding: Mapping[str, Any]) -> dict[str, bytes]:
    """The template's keys written into memory (with the attributes' copy)."""
    memory = zarr.storage.MemoryStore()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r".*[Cc]onsolidated metadata.*")
        ds.to_zarr(memory, mode="w-", compute=False, consolidated=True, zarr_format=3,
                   encoding=dict(encoding))

    async def items() -> dict[str, bytes]:
        proto = default_buffer_prototype()
        keys = [k async for k in memory.list()]
        values = await asyncio.gather(*(memory.get(k, prototype=proto) for k in keys))
        return {k: v.to_bytes() for k, v in zip(keys, values, strict=True)}

    out = run_async(items())
    out[ATTRIBUTES] = _attributes_bytes(ds.attrs)
    return out


#: Fields of an array's zarr.json that decide how its chunks are laid out and read.
_LAYOUT = ("shape", "data_type", "chunk_grid", "chunk_key_encoding", "fill_value",
           "dimension_names", "node_type")


def _layout(meta: Mapping[str, Any]) -> dict[str, Any]:
    out = {k: meta.get(k) for k in _LAYOUT}
    if meta.get("node_type") == "group":
        entries = (meta.get("consolidated_metadata") or {}).get("metadata") or {}
        out["members"] = {name: _layout(m) for name, m in entries.items()}
        out["attributes"] = meta.get("attributes")
    return out


def check_metadata(path: str | os.PathLike, grid: Grid, found: Mapping[str, Any],
                   repair: bool = True) -> list[str]:
    """Compare the store's metadata with the template's; rebuild what is missing or wrong.

    Every ``zarr.json`` (the root's consolidated copy included) must exist, parse and
    agree with the template's layout (shape, type, chunks, fill value, dims); the
    coordinates and analytic variables must hold the template's bytes. Compression
    settings and attributes other than the root's are not compared, so a store written
    by another zarr version is not rewritten.

    Parameters
    ----------
    found : the store's root attributes (the template is rebuilt with them)
    repair : write the template's version of each bad key (else only report)

    Returns
    -------
    list of str
        The keys found missing or wrong (and rebuilt if ``repair``).
    """
    expected = _template_store(grid, found)
    expected.pop(ATTRIBUTES)  # written once with the template; read only as a fallback
    where = locate(path)
    stored = where.read_many(expected)
    bad = []
    for key, data in sorted(expected.items()):
        have = stored[key]
        if have is None:
            bad.append(key)
            continue
        if key.endswith("zarr.json"):
            try:
                same = _layout(json.loads(have)) == _layout(json.loads(data))
            except (ValueError, TypeError, AttributeError):
                same = False
        else:
            same = have == data
        if not same:
            bad.append(key)
    if repair:  # the root zarr.json last (an object store's interrupted template)
        for key in sorted(bad, key=lambda k: k == "zarr.json"):
            where.write(key, expected[key])
    return bad
