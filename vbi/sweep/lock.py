"""One writer per store: an advisory lock beside the store, taken before the template.

The lock is a small JSON file ``.<name>.lock`` next to the store (``results/.sweep.zarr.lock``
for ``results/sweep.zarr``), created with an atomic exclusive create (``O_CREAT|O_EXCL``;
on an object store the same primitive is a conditional put, "create if absent"). It names
its owner (host, pid, the process's start time, when the sweep started) and a random
token. It lives outside the store so that it exists before the template is written and
survives ``store.mode=overwrite`` replacing the store.

A lock is **stale**, and is taken over, when

- its owner ran on this host and that process is gone (no such pid, or a pid reused by a
  process that started later than the owner), or
- its owner ran on another host and its heartbeat (the file's modification time, which the
  owner refreshes every :data:`HEARTBEAT` seconds) is older than ``stale_after`` seconds, or
- it cannot be parsed and is older than :data:`PARTIAL_AGE` (an owner killed while writing it).

A takeover is itself serialised by a second exclusive marker ``.<name>.lock.takeover``, and
the stale lock is only removed if it still holds the token that was judged stale, so two
processes taking over the same stale lock cannot both win.

On an object store (``s3://bucket/x.zarr``: the lock is ``s3://bucket/.x.zarr.lock``) the
exclusive create is a conditional put (:func:`vbi.sweep.location.create_path`), the
heartbeat rewrites the lock (its modification time is the object's), after checking that it
still holds this owner's token; between that check and the rewrite (milliseconds) a takeover
can only happen if this owner's heartbeat was already ``stale_after`` old. An object store
has no rename, so there is no temporary template to clean up (see :mod:`vbi.sweep.store`).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import shutil
import socket
import threading
import time
import uuid
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from vbi.errors import ConfigError
from vbi.sweep.location import Location, age, create_path, delete_path, locate, read_path

#: Seconds between heartbeats of a live owner.
HEARTBEAT = 30.0
#: Default age [s] of a heartbeat after which an owner on another host counts as dead.
STALE_AFTER = 600.0
#: Age [s] after which an unreadable lock (or takeover marker) counts as abandoned.
PARTIAL_AGE = 30.0


class StoreLocked(ConfigError):
    """Another sweep holds the store's lock."""


@dataclass(frozen=True)
class Owner:
    """Who holds a lock."""

    host: str
    pid: int
    process_start: float | None  # the process's start time (epoch s), against pid reuse
    started: str  # when the lock was taken, ISO 8601 UTC
    token: str

    def describe(self) -> str:
        return f"host {self.host}, pid {self.pid}, since {self.started}"


def lock_path(store_path: str | os.PathLike) -> Path | str:
    """The lock file of the store at ``store_path`` (a Path, or a URL on an object store)."""
    where = locate(store_path)
    if where.local:
        path = Path(where.root).absolute()
        return path.parent / f".{path.name}.lock"
    return where.display(_lock_key(where))


def _lock_key(where: Location) -> str:
    if where.local:
        return str(lock_path(where.root))
    return where.sibling(f".{where.name()}.lock")


def _process_start(pid: int) -> float | None:
    try:
        import psutil

        return float(psutil.Process(pid).create_time())
    except Exception:  # no psutil, no such process, or no permission
        return None


def _me() -> Owner:
    return Owner(host=socket.gethostname(), pid=os.getpid(), process_start=_process_start(os.getpid()),
                 started=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
                 token=uuid.uuid4().hex)


def read_owner(path: Path | str, where: Location | None = None) -> Owner | None:
    """The owner recorded in a lock file; None if it is unreadable.

    Parameters
    ----------
    path : the lock file (a path of ``where``'s filesystem; a local path by default)
    where : the store's location (for a lock on an object store)
    """
    raw = read_path(where or locate(os.fspath(path)), os.fspath(path))
    try:
        data = json.loads(raw)
        return Owner(**{k: data[k] for k in Owner.__dataclass_fields__})
    except (ValueError, KeyError, TypeError):
        return None


def _alive(owner: Owner) -> bool:
    """Whether the owner's process (on this host) still runs."""
    try:
        os.kill(owner.pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # someone else's process: it exists
    start = _process_start(owner.pid)
    if owner.process_start is not None and start is not None:
        return abs(start - owner.process_start) < 1.0  # else the pid was reused
    return True


def stale_reason(owner: Owner | None, age: float, stale_after: float = STALE_AFTER) -> str | None:
    """Why a lock with this owner and heartbeat age [s] is stale; None while it is live."""
    if owner is None:
        return f"unreadable and {age:.0f} s old" if age > PARTIAL_AGE else None
    if owner.host == socket.gethostname():
        return None if _alive(owner) else f"pid {owner.pid} is gone"
    if age > stale_after:
        return f"no heartbeat from {owner.host} for {age:.0f} s (> {stale_after:g} s)"
    return None


def _owner_bytes(owner: Owner) -> bytes:
    return json.dumps(asdict(owner)).encode()


class StoreLock:
    """The lock of one store, held by this process between :meth:`acquire` and :meth:`release`.

    Parameters
    ----------
    store_path : the store's path
    stale_after : heartbeat age [s] after which an owner on another host counts as dead
    heartbeat : seconds between this owner's heartbeats
    """

    def __init__(self, store_path: str | os.PathLike, stale_after: float = STALE_AFTER,
                 heartbeat: float = HEARTBEAT) -> None:
        self.where = locate(store_path)
        self.store = Path(self.where.root).absolute() if self.where.local else self.where.url
        self.path = lock_path(store_path)  # for messages (and tests)
        self._key = _lock_key(self.where)
        self.stale_after = stale_after
        self.heartbeat = heartbeat
        self.owner: Owner | None = None
        self.taken_over: str | None = None  # why the previous lock was stale, if one was
        self.restored: Path | None = None  # a store put back from an interrupted overwrite
        self._created_dirs: list[Path] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- acquire / release -----------------------------------------------------------------
    def acquire(self) -> StoreLock:
        """Take the lock (taking over a stale one) and clean up after a dead owner.

        Raises
        ------
        StoreLocked
            Another live sweep holds it (the message names the owner).
        """
        if self.where.local:
            parent = self.path.parent
            while not parent.exists():
                self._created_dirs.append(parent)
                parent = parent.parent
            self.path.parent.mkdir(parents=True, exist_ok=True)
        me = _me()
        for _ in range(5):
            if create_path(self.where, self._key, _owner_bytes(me)):
                self.owner = me
                self._cleanup()
                self._start_heartbeat()
                return self
            try:
                owner, held = read_owner(self._key, self.where), age(self.where, self._key)
            except FileNotFoundError:
                continue  # released meanwhile: try again
            reason = stale_reason(owner, held, self.stale_after)
            if reason is None:
                who = owner.describe() if owner is not None else "a sweep that is starting"
                self._remove_created_dirs()
                raise StoreLocked("store.path", str(self.store),
                                  f"is locked by another sweep ({who}); wait for it to end, "
                                  f"or remove {self.path} if that sweep is dead")
            self._take_over(owner, reason)
        self._remove_created_dirs()
        raise StoreLocked("store.path", str(self.store),
                          f"could not take the lock {self.path} (contended); try again")

    def _take_over(self, owner: Owner | None, reason: str) -> None:
        marker = self._key + ".takeover"
        if not create_path(self.where, marker, _owner_bytes(_me())):
            with contextlib.suppress(FileNotFoundError):
                if age(self.where, marker) > PARTIAL_AGE:  # a takeover that died half way
                    delete_path(self.where, marker)
            time.sleep(0.05)
            return
        try:
            current = read_owner(self._key, self.where)
            same = (current is None and owner is None) or (
                current is not None and owner is not None and current.token == owner.token)
            if same:
                delete_path(self.where, self._key)
                self.taken_over = reason
        finally:
            delete_path(self.where, marker)

    def release(self) -> None:
        """Give the lock up (only if it is still ours); idempotent."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None
        if self.owner is not None:
            current = read_owner(self._key, self.where)
            if current is not None and current.token == self.owner.token:
                delete_path(self.where, self._key)
            self.owner = None
        if self.where.local and not self.store.exists():
            self._remove_created_dirs()

    def _remove_created_dirs(self) -> None:
        for directory in self._created_dirs:  # innermost first, only while empty
            with contextlib.suppress(OSError):
                directory.rmdir()
        self._created_dirs = []

    def __enter__(self) -> StoreLock:
        return self.acquire()

    def __exit__(self, *exc: Any) -> None:
        self.release()

    # -- heartbeat -------------------------------------------------------------------------
    def _start_heartbeat(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._beat, name="vbi-store-lock", daemon=True)
        self._thread.start()

    def _beat(self) -> None:
        while not self._stop.wait(self.heartbeat):
            with contextlib.suppress(OSError):
                if self.where.local:
                    os.utime(self.path)
                    continue
                current = read_owner(self._key, self.where)
                if self.owner is not None and current is not None and \
                        current.token == self.owner.token:
                    self.where.fs.pipe_file(self._key, _owner_bytes(self.owner))

    # -- leftovers of a dead owner -------------------------------------------------------
    def _cleanup(self) -> None:
        """Remove a dead writer's temporary templates; restore an interrupted overwrite.

        Only the lock holder writes ``.<name>.tmp-PID`` / ``.<name>.old-PID`` beside the
        store, so once we hold the lock any of them is a dead owner's. An ``.old`` copy
        with no store in place means an overwrite died between its two renames: the old
        store is put back (the overwrite, if asked for again, redoes it).
        """
        if not self.where.local:
            return
        name = self.store.name
        for leftover in sorted(self.store.parent.glob(f".{name}.old-*")):
            if not self.store.exists():
                leftover.rename(self.store)
                self.restored = leftover
            else:
                shutil.rmtree(leftover, ignore_errors=True)
        for leftover in self.store.parent.glob(f".{name}.tmp-*"):
            shutil.rmtree(leftover, ignore_errors=True)


@contextlib.contextmanager
def store_lock(store_path: str | os.PathLike, stale_after: float = STALE_AFTER
               ) -> Iterator[StoreLock]:
    """``with store_lock(path):`` hold the store's lock for the block."""
    lock = StoreLock(store_path, stale_after)
    lock.acquire()
    try:
        yield lock
    finally:
        lock.release()
