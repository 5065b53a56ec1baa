"""Clusters: a real `dask scheduler` and two `dask worker` processes on 127.0.0.1 run a
`cluster=address` sweep to completion with the same numbers as a direct run_batch, also
when one worker is killed (-9) mid-sweep (its tasks are resubmitted); an unreachable
scheduler is a one-line error that writes nothing; `cluster=slurm` / `cluster=pbs` give
sensible dask-jobqueue job scripts without a batch system; a local cluster without a
dashboard serves nothing on :8787."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import zarr

from vbi.engine import run_batch
from vbi.results import PEAKS
from vbi.sweep import build_plan
from vbi.sweep.cluster import check, jobqueue_cluster
from vbi.sweep.plan import file_option_loader

BIN = Path(sys.executable).parent
AXES = ["sweep=smoke", "sweep.axes.vehicle.speed='linspace(10,200,24)'",
        "sweep.axes.bridge.n_modes=[1,8]", "sweep.axes.tmd=[paper]", "sweep.chunk_size=1",
        "sweep.progress=false"]


def _spawn(*args: str) -> subprocess.Popen:
    return subprocess.Popen([str(BIN / "dask"), *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """(address, [worker processes]) of a scheduler and two one-thread workers."""
    where = tmp_path_factory.mktemp("dask")
    file = where / "scheduler.json"
    procs = [_spawn("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                    "--scheduler-file", str(file))]
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        workers = [_spawn("worker", address, "--nthreads", "1", "--nworkers", "1", "--name",
                          f"w{i}", "--no-dashboard", "--local-directory", str(where / f"w{i}"))
                   for i in range(2)]
        procs += workers
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for proc in procs:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _expected(args):
    """The store's numbers from one run_batch per structure, in this process."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from vbi.cli.sweep import CONF_DIR, rewrite_overrides

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = OmegaConf.to_container(compose("config", overrides=rewrite_overrides(
            args, {"vehicle": {}, "bridge": {}, "tmd": [], "controller": []})), resolve=True)
    grid = build_plan(cfg, file_option_loader()).grid
    out = {name: np.full(grid.shape, np.nan) for name in PEAKS}
    for c in range(grid.n_chunks):
        region = grid.chunk_region(c)
        result = run_batch(grid.scenarios(region))
        for name in PEAKS:
            out[name][region] = result.peaks[name].reshape(out[name][region].shape)
    return out


def test_address_sweep_survives_a_killed_worker(scheduler, tmp_path):
    address, workers = scheduler
    path = tmp_path / "address.zarr"
    proc = subprocess.Popen([str(BIN / "vbi-sweep"), *AXES, "cluster=address",
                             f"cluster.address={address}", f"store.path={path}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            status = zarr.open_group(str(path), mode="r")["status"][...]
        except Exception:
            status = None
        if status is not None and np.count_nonzero(status) >= 6:
            break
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended before a worker could be killed: {proc.communicate()}")
        time.sleep(0.02)
    os.killpg(workers[0].pid, signal.SIGKILL)
    workers[0].wait()
    assert np.count_nonzero(status) < status.size, "worker killed too late"
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert "48 scenarios: 48 done, 0 failed, 0 pending" in out
    ds = xr.open_zarr(path, consolidated=True).load()
    assert (ds["status"].values == 1).all()
    expected = _expected(AXES)
    for name in PEAKS:
        np.testing.assert_array_equal(ds[name].values, expected[name], err_msg=name)


def test_unreachable_scheduler_is_one_line_and_writes_nothing(tmp_path):
    out = subprocess.run([str(BIN / "vbi-sweep"), "sweep=smoke", "cluster=address",
                          "cluster.address=tcp://127.0.0.1:1", "cluster.timeout=2"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert out.stderr.startswith("vbi-sweep: error: cluster.address='tcp://127.0.0.1:1': "
                                 "cannot connect") and out.stderr.count("\n") == 1, out.stderr
    assert list(tmp_path.iterdir()) == []


SLURM = {"kind": "slurm", "jobs": 4, "cores": 8, "processes": 8, "memory": "16GB",
         "walltime": "02:00:00", "queue": "short", "account": "vbi-project",
         "job_extra_directives": ["--qos=normal"], "local_directory": "$TMPDIR",
         "job_script_prologue": ["source /opt/vbi/.venv/bin/activate"],
         "dashboard_address": ":0"}


def test_slurm_job_script():
    cluster = jobqueue_cluster(SLURM)
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    for line in ("#SBATCH -J vbi-sweep", "#SBATCH -p short", "#SBATCH -A vbi-project",
                 "#SBATCH --cpus-per-task=8", "#SBATCH -t 02:00:00", "#SBATCH --qos=normal",
                 "source /opt/vbi/.venv/bin/activate"):
        assert line in script, script
    assert "#SBATCH --mem=" in script
    worker = next(line for line in script.splitlines() if "dask_worker" in line)
    assert worker.startswith(sys.executable)
    assert "--nthreads 1" in worker and "--nworkers 8" in worker and "--nanny" in worker
    assert "--local-directory $TMPDIR" in worker


def test_pbs_job_script():
    cfg = {**SLURM, "kind": "pbs", "queue": "workq", "resource_spec": "select=1:ncpus=8:mem=16GB",
           "job_extra_directives": []}
    cluster = jobqueue_cluster(cfg)
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    for line in ("#PBS -N vbi-sweep", "#PBS -q workq", "#PBS -A vbi-project",
                 "#PBS -l select=1:ncpus=8:mem=16GB", "#PBS -l walltime=02:00:00"):
        assert line in script, script
    assert "--nthreads 1" in script and "--nworkers 8" in script


@pytest.mark.parametrize(("cfg", "key"), [
    ({"kind": "slurm", "cores": 4, "processes": 8}, "cluster.processes"),
    ({"kind": "slurm", "jobs": 0}, "cluster.jobs"),
    ({"kind": "local", "queue": "x"}, "cluster.queue"),
    ({"kind": "address", "address": ""}, "cluster.address"),
    ({"kind": "kubernetes"}, "cluster.kind"),
])
def test_bad_cluster_settings(cfg, key):
    from vbi.errors import ConfigError

    with pytest.raises(ConfigError) as err:
        check(cfg)
    assert err.value.key == key


def test_worker_heartbeat_failure_is_a_warning_not_a_traceback():
    import io
    import logging

    from vbi.sweep.preload import _HeartbeatAsWarning

    log = logging.getLogger("test.vbi.heartbeat")
    out = io.StringIO()
    handler = logging.StreamHandler(out)
    handler.setLevel(logging.ERROR)  # what cluster=local's silence_logs keeps
    log.addHandler(handler)
    log.addFilter(_HeartbeatAsWarning())
    try:
        try:
            raise OSError("stream closed")
        except OSError:
            log.exception("Failed to communicate with scheduler during heartbeat.")
            log.exception("Some other worker error")
    finally:
        log.removeHandler(handler)
    assert "Failed to communicate" not in out.getvalue()
    assert out.getvalue().startswith("Some other worker error\nTraceback")


def test_a_local_cluster_without_dashboard_serves_nothing_on_8787():
    """dashboard_address: null means no dashboard: distributed's scheduler used to serve
    its HTTP routes on :8787 of every interface anyway."""
    import urllib.error
    import urllib.request

    from vbi.sweep.cluster import client_for

    with client_for({"kind": "local", "n_workers": 1, "dashboard_address": None}) as client:
        server = client.cluster.scheduler.http_server
        ports = {s.getsockname()[:2] for s in server._sockets.values()}
        assert all(host == "127.0.0.1" and port != 8787 for host, port in ports), ports
        for route in ("status", "health", "metrics"):
            with pytest.raises(urllib.error.HTTPError) as err:
                urllib.request.urlopen(f"http://127.0.0.1:{next(iter(ports))[1]}/{route}",
                                       timeout=5)
            assert err.value.code == 404
