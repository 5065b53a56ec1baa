"""Where a store lives: a local directory or an fsspec URL (``memory://``, ``s3://``, ``gs://``).

:func:`locate` turns ``store.path`` into a :class:`Location`, or refuses it in one line
(:class:`vbi.errors.ConfigError`) before any work: an unknown or chained protocol, a
protocol whose fsspec package is not installed, a store at a bucket's root, or
``memory://`` where worker processes could not see it. ``file://`` URLs are local paths.

A location reads and writes single keys of the store (and the lock file beside it) and
gives the Zarr store objects the sweep writes through. Credentials and endpoints come from
the filesystem's own configuration (for S3 the ``AWS_*`` variables, ``~/.aws``, or
fsspec's config files), never from the sweep config, which is copied into the store.

Exclusive create (the lock, see :mod:`vbi.sweep.lock`) is ``O_CREAT | O_EXCL`` on a local
disk and fsspec's ``pipe_file(mode="create")`` elsewhere: a conditional put with
``If-None-Match: *`` on S3 (AWS, and servers that implement it, such as moto), gcsfs's own
create on Google Cloud Storage, a check-and-create in one process for ``memory://``. A
filesystem package without its own create mode is refused (:func:`locate`).

Asynchronous Zarr calls (a task's concurrent writes, the chunk checks) run on one event
loop per process in a daemon thread (:func:`run_async`); the synchronous Zarr API (xarray,
status reads) uses Zarr's own. Both reach an object store through the process's one fsspec
filesystem, so its connections are reused from task to task.
"""

from __future__ import annotations

import asyncio
import contextlib
import datetime as _dt
import os
import threading
import time
from collections.abc import Coroutine, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vbi.errors import ConfigError

#: Object-store protocols (fsspec name -> the package that implements it).
REMOTE = {"s3": "s3fs", "s3a": "s3fs", "gs": "gcsfs", "gcs": "gcsfs"}
#: Every protocol a store may use (``file`` means a local path).
PROTOCOLS = ("file", "memory", *REMOTE)


@dataclass(frozen=True)
class Location:
    """A store's place: ``protocol`` (``file`` for a local path), ``root`` (the path inside
    the filesystem, no protocol) and ``url`` (as given, ``file://`` dropped).

    Parameters
    ----------
    url : the store's URL or local path
    protocol : ``file``, ``memory``, ``s3``, ``s3a``, ``gs`` or ``gcs``
    root : the store's path inside its filesystem
    """

    url: str
    protocol: str
    root: str

    @property
    def local(self) -> bool:
        """Whether the store is a local directory."""
        return self.protocol == "file"

    @property
    def fs(self) -> Any:
        """The (synchronous, cached) fsspec filesystem of a non-local store."""
        import fsspec

        if self.protocol in REMOTE:  # other processes write the store: no stale listings
            return fsspec.filesystem(self.protocol, use_listings_cache=False)
        return fsspec.filesystem(self.protocol)

    def key(self, name: str) -> str:
        """The filesystem path of the store key ``name``."""
        return f"{self.root}/{name}" if name else self.root

    def sibling(self, name: str) -> str:
        """The filesystem path of ``name`` beside the store (same folder or prefix)."""
        return f"{self.root.rsplit('/', 1)[0]}/{name}"

    def name(self) -> str:
        """The store's last path component (``x.zarr`` for ``s3://bucket/x.zarr``)."""
        return self.root.rstrip("/").rsplit("/", 1)[-1]

    def display(self, path: str) -> str:
        """A filesystem path as a URL a user can paste."""
        return path if self.local else f"{self.protocol}://{path.lstrip('/')}"

    # -- single keys -----------------------------------------------------------------------
    def exists(self) -> bool:
        """Whether anything is at the store's path."""
        if self.local:
            return Path(self.root).exists()
        fs = self.fs
        return fs.exists(self.root) and (not fs.isdir(self.root) or bool(fs.ls(self.root)))

    def isdir(self, name: str) -> bool:
        """Whether the key prefix ``name`` holds anything (an array's folder)."""
        if self.local:
            return Path(self.key(name)).is_dir()
        return self.fs.isdir(self.key(name))

    def read(self, name: str) -> bytes | None:
        """The bytes of key ``name``; None if it is absent (or unreadable)."""
        return read_path(self, self.key(name))

    def read_many(self, names: Iterable[str]) -> dict[str, bytes | None]:
        """Several keys at once (concurrently on object stores)."""
        names = list(names)
        if self.local or not names:
            return {n: self.read(n) for n in names}
        found = self.fs.cat([self.key(n) for n in names], on_error="omit")
        return {n: found.get(self.key(n)) for n in names}

    def write(self, name: str, data: bytes) -> None:
        """Replace key ``name`` (atomically on a local disk: a temporary file renamed)."""
        if self.local:
            target = Path(self.key(name))
            target.parent.mkdir(parents=True, exist_ok=True)
            tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
            tmp.write_bytes(data)
            tmp.replace(target)
        else:
            self.fs.pipe_file(self.key(name), data)

    def delete(self, names: Iterable[str]) -> None:
        """Delete keys (absent ones are fine; one batch request on object stores)."""
        paths = [self.key(name) for name in names]
        if self.local or len(paths) < 2:
            for path in paths:
                delete_path(self, path)
        elif paths:
            with contextlib.suppress(FileNotFoundError):
                self.fs.rm(paths)

    def list(self, prefix: str) -> list[str]:
        """Store keys (relative to the store) under ``prefix``."""
        if self.local:
            folder = Path(self.key(prefix))
            return sorted(str(p.relative_to(self.root)) for p in folder.rglob("*")
                          if p.is_file()) if folder.is_dir() else []
        base = self.key(prefix)
        fs = self.fs
        if not fs.isdir(base):
            return []
        strip = len(self.root.rstrip("/")) + 1
        return sorted(p[strip:] for p in fs.find(base))

    # -- Zarr ------------------------------------------------------------------------------
    def zarr_store(self, read_only: bool = False) -> Any:
        """A store for Zarr's and xarray's synchronous API (a path string when local)."""
        if self.local:
            return self.root
        return self._fsspec_store(read_only)

    async def async_store(self, read_only: bool = False) -> Any:
        """A Zarr store for :func:`run_async` coroutines."""
        import zarr.storage

        if self.local:
            return zarr.storage.LocalStore(self.root, read_only=read_only)
        return self._fsspec_store(read_only)

    def _fsspec_store(self, read_only: bool) -> Any:
        # the process's one (synchronous, cached) filesystem behind an async wrapper: usable
        # from any event loop, Zarr's or ours, with one connection pool that fsspec closes
        # at exit (an asynchronous instance per loop would leave "Unclosed client session")
        from fsspec.implementations.asyn_wrapper import AsyncFileSystemWrapper
        from zarr.storage import FsspecStore

        return FsspecStore(AsyncFileSystemWrapper(self.fs, asynchronous=True), path=self.root,
                           read_only=read_only)


def read_path(location: Location, path: str) -> bytes | None:
    """The bytes at filesystem path ``path`` of the location's filesystem; None if absent."""
    try:
        if location.local:
            return Path(path).read_bytes()
        return location.fs.cat_file(path)
    except (OSError, ValueError):
        return None


def delete_path(location: Location, path: str) -> None:
    """Delete one file (absent is fine)."""
    try:
        if location.local:
            Path(path).unlink()
        else:
            location.fs.rm_file(path)
    except FileNotFoundError:
        pass


def create_path(location: Location, path: str, data: bytes) -> bool:
    """Atomically create ``path`` holding ``data``; False if it exists already."""
    if location.local:
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        return True
    try:
        location.fs.pipe_file(path, data, mode="create")
    except FileExistsError:
        return False
    except OSError as exc:  # s3fs reports a failed If-None-Match as a 412 PermissionError/OSError
        if "precondition" in str(exc).lower() or "412" in str(exc):
            return False
        raise
    return True


def age(location: Location, path: str) -> float:
    """Seconds since ``path`` was last modified (FileNotFoundError if absent)."""
    if location.local:
        modified = Path(path).stat().st_mtime
    else:
        stamp = location.fs.modified(path)
        if stamp.tzinfo is None:  # fsspec's memory filesystem: naive UTC
            stamp = stamp.replace(tzinfo=_dt.UTC)
        modified = stamp.timestamp()
    return max(0.0, time.time() - modified)


def locate(path: str | os.PathLike, workers_in_process: bool = True) -> Location:
    """The location of ``store.path``; refuses what cannot be handled (one line).

    Parameters
    ----------
    path : a local path, ``file://...``, ``memory://...``, ``s3://bucket/key``,
        ``gs://bucket/key``
    workers_in_process : whether the tasks run in this process (``memory://`` is visible
        only there: a sweep whose workers are other processes is refused)

    Raises
    ------
    ConfigError
        Naming ``store.path`` and the value: an unsupported or chained protocol, a missing
        fsspec package, a store at a bucket's root, or ``memory://`` with worker processes.
    """
    text = os.fspath(path)
    if "::" in text:
        raise ConfigError("store.path", text, "chained fsspec URLs are not supported; give "
                          "the store's own URL (e.g. s3://bucket/sweep.zarr)")
    protocol, sep, rest = text.partition("://")
    if not sep:
        return Location(url=text, protocol="file", root=text)
    protocol = protocol.lower()
    if protocol == "file":
        local = rest if rest.startswith("/") else "/" + rest
        return Location(url=local, protocol="file", root=local)
    if protocol not in PROTOCOLS:
        raise ConfigError("store.path", text, f"protocol {protocol}:// is not supported (a "
                          f"local path or one of {', '.join(p + '://' for p in PROTOCOLS)})")
    if protocol in REMOTE:
        package = REMOTE[protocol]
        try:
            __import__(package)
        except ImportError:
            raise ConfigError("store.path", text, f"{protocol}:// needs the {package} package "
                              f"(pip install {package})") from None
        if not _has_exclusive_create(protocol):
            raise ConfigError("store.path", text, f"this {package} has no exclusive create "
                              "(pipe_file mode='create'), which the store's lock needs; "
                              f"upgrade it (pip install -U {package})")
    root = rest.strip("/")
    if protocol == "memory":
        if not workers_in_process:
            raise ConfigError("store.path", text, "memory:// lives in one process and the "
                              "workers of this cluster are other processes; use it only with "
                              "an in-process client (tests), or a local path")
        root = "/" + root
    elif "/" not in root:
        raise ConfigError("store.path", text, "give a key inside the bucket, e.g. "
                          f"{protocol}://{root or 'bucket'}/sweep.zarr (the lock lives beside "
                          "the store)")
    return Location(url=f"{protocol}://{root.lstrip('/')}", protocol=protocol, root=root)


def _has_exclusive_create(protocol: str) -> bool:
    """Whether the protocol's filesystem implements ``pipe_file(mode="create")`` itself
    (fsspec's generic fallback checks, then writes: not atomic)."""
    import inspect

    import fsspec

    cls = fsspec.get_filesystem_class(protocol)
    method = getattr(cls, "_pipe_file", None) or getattr(cls, "pipe_file", None)
    try:
        return method is not None and "mode" in inspect.signature(method).parameters and \
            method.__qualname__.split(".")[0] == cls.__name__
    except (TypeError, ValueError):
        return False


# ---------------------------------------------------------------------------------------
# one event loop per process for asynchronous Zarr calls
_LOOP: asyncio.AbstractEventLoop | None = None
_LOOP_PID: int | None = None
_LOOP_LOCK = threading.Lock()


def _loop() -> asyncio.AbstractEventLoop:
    global _LOOP, _LOOP_PID
    with _LOOP_LOCK:
        if _LOOP is None or _LOOP_PID != os.getpid():
            loop = asyncio.new_event_loop()
            threading.Thread(target=loop.run_forever, name="vbi-store-io", daemon=True).start()
            _LOOP, _LOOP_PID = loop, os.getpid()
        return _LOOP


def run_async(coroutine: Coroutine[Any, Any, Any]) -> Any:
    """Run a coroutine on this process's store event loop and return its result.

    Safe from any thread, also one whose own loop is running (a notebook).
    """
    return asyncio.run_coroutine_threadsafe(coroutine, _loop()).result()

