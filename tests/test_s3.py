"""Sweeps into an S3 bucket, on a local moto S3 server started by the fixture below with

    moto_server -H 127.0.0.1 -p PORT

(credentials and endpoint from the usual AWS variables, as a user's would be). Validates
that the lock file's exclusive create is a real conditional put on S3 (a second create of
the same key fails, a second sweep on a locked store is refused naming the owner), and that
a `vbi-sweep` into the bucket killed with kill -9 midway and rerun ends identical, variable
for variable and chunk record for chunk record (sizes and BLAKE2b hashes of every chunk
file), to an uninterrupted run into a local directory, leaving no lock behind.

Skipped, with the reason, only where moto or s3fs is not installed (outside CI; in CI,
where `.ci/run` installs the test extra, their absence fails).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import psutil
import pytest
import xarray as xr
import yaml

SWEEP = Path(sys.executable).with_name("vbi-sweep")
MOTO = Path(sys.executable).with_name("moto_server")
ARGS = ["sweep=smoke", "sweep.axes.vehicle.speed=linspace(10,30,12)", "sweep.axes.bridge.n_modes=[2]",
        "sweep.axes.tmd=[none,paper]", "sweep.chunk_size=3", "sweep.progress=false",
        "cluster.n_workers=1"]
N_CHUNKS = 8  # 12 speeds x 2 layouts (structural), 3 scenarios a chunk
BUCKET = "vbi-test"


def _missing() -> str | None:
    for module in ("moto", "s3fs"):
        try:
            __import__(module)
        except ImportError:
            return f"{module} is not installed (pip install -e '.[test]' installs it)"
    if not MOTO.exists():
        return f"no {MOTO} (moto[server] is not installed)"
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def s3(tmp_path_factory):
    """A moto S3 server with one bucket; the AWS variables point at it while the module runs."""
    reason = _missing()
    if reason:
        if os.environ.get("CI"):
            pytest.fail(reason)
        pytest.skip(reason)
    port = _free_port()
    log = tmp_path_factory.mktemp("moto") / "moto.log"
    with open(log, "wb") as out:
        server = subprocess.Popen([str(MOTO), "-H", "127.0.0.1", "-p", str(port)],
                                  stdout=out, stderr=subprocess.STDOUT)
    endpoint = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while True:
        try:
            urllib.request.urlopen(endpoint, timeout=1).close()
            break
        except OSError:
            if time.monotonic() > deadline or server.poll() is not None:
                server.kill()
                pytest.fail(f"moto_server did not start: {log.read_text()[-500:]}")
            time.sleep(0.2)
    env = {"AWS_ACCESS_KEY_ID": "testing", "AWS_SECRET_ACCESS_KEY": "testing",
           "AWS_DEFAULT_REGION": "us-east-1", "AWS_ENDPOINT_URL": endpoint}
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    import s3fs

    s3fs.S3FileSystem.clear_instance_cache()
    fs = s3fs.S3FileSystem()
    fs.mkdir(BUCKET)
    try:
        yield fs
    finally:
        s3fs.S3FileSystem.clear_instance_cache()
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        server.terminate()
        server.wait(timeout=30)


def test_conditional_put_is_exclusive_on_s3(s3):
    from vbi.sweep.location import create_path, locate

    where = locate(f"s3://{BUCKET}/excl/x.zarr")
    key = where.sibling("marker")
    assert create_path(where, key, b"first")
    assert not create_path(where, key, b"second")
    assert s3.cat_file(key) == b"first"


def test_second_sweep_on_a_locked_bucket_store_is_refused(s3):
    from vbi.sweep.lock import StoreLock, StoreLocked, lock_path

    url = f"s3://{BUCKET}/locked/x.zarr"
    assert lock_path(url) == f"s3://{BUCKET}/locked/.x.zarr.lock"
    with StoreLock(url):
        assert s3.exists(f"{BUCKET}/locked/.x.zarr.lock")
        with pytest.raises(StoreLocked, match=rf"pid {os.getpid()}"):
            StoreLock(url).acquire()
    assert not s3.exists(f"{BUCKET}/locked/.x.zarr.lock")


def _records(listing: dict[str, bytes]) -> dict[str, dict]:
    return {k.rsplit("/", 1)[-1]: json.loads(v) for k, v in listing.items()}


def _local_records(path: Path) -> dict[str, dict]:
    return _records({p.name: p.read_bytes() for p in (path / ".vbi" / "chunks").iterdir()})


def _s3_records(fs, prefix: str) -> dict[str, dict]:
    keys = fs.find(f"{prefix}/.vbi/chunks")
    return _records(fs.cat(keys))


def _run(store: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([str(SWEEP), *ARGS, f"store.path={store}"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def test_kill_9_midway_into_s3_then_rerun_equals_a_local_run(s3, tmp_path, monkeypatch, capsys,
                                                           in_process_cluster):
    # the clean run and the rerun through vbi-sweep's main() in this process (tasks in an
    # in-process client, tests/conftest.py): only the killed run needs to be a process
    from vbi.cli.sweep import main

    monkeypatch.chdir(tmp_path)
    local = tmp_path / "local.zarr"
    assert main([*ARGS, f"store.path={local}"]) == 0

    url, prefix = f"s3://{BUCKET}/runs/s.zarr", f"{BUCKET}/runs/s.zarr"
    killed = _run(url, cwd=tmp_path)
    seen, deadline = 0, time.monotonic() + 300
    while killed.poll() is None and time.monotonic() < deadline:
        with contextlib.suppress(FileNotFoundError):
            seen = len(s3.find(f"{prefix}/.vbi/chunks"))
        if seen >= 2:
            break
        time.sleep(0.05)
    assert killed.poll() is None, f"the run ended before it could be killed ({seen} chunks)"
    children = psutil.Process(killed.pid).children(recursive=True)
    os.kill(killed.pid, signal.SIGKILL)
    killed.wait()
    psutil.wait_procs(children, timeout=30)
    s3.invalidate_cache()
    left = len(s3.find(f"{prefix}/.vbi/chunks"))
    assert 2 <= left < N_CHUNKS, left  # killed midway: some chunks done, not all
    assert s3.exists(f"{BUCKET}/runs/.s.zarr.lock")  # a kill leaves its lock

    capsys.readouterr()
    assert main([*ARGS, f"store.path={url}"]) == 0
    out, err = capsys.readouterr()
    assert "took over a stale lock" in err and "Traceback" not in err
    assert f"{N_CHUNKS - left} chunks ({left} already done)" in out
    s3.invalidate_cache()
    assert not s3.exists(f"{BUCKET}/runs/.s.zarr.lock")

    from vbi.analysis import open_store

    ours, theirs = open_store(url, hashes=True), xr.open_zarr(local)
    assert sorted(ours.variables) == sorted(theirs.variables)
    for name in theirs.variables:
        np.testing.assert_array_equal(ours[name].values, theirs[name].values, err_msg=name)
    assert (ours["status"].values == 1).all()
    def attrs(ds):  # all but when and from which tree state it was made, and store.path
        out = {k: v for k, v in ds.attrs.items() if k not in ("created", "git_revision")}
        out["config"] = yaml.safe_load(out["config"])
        out["config"]["store"].pop("path")
        return out

    assert attrs(ours) == attrs(theirs)
    assert _s3_records(s3, prefix) == _local_records(local)
    assert not (tmp_path / "s3:").exists()  # (it used to be a local folder named s3:)
    shutil.rmtree(local)
