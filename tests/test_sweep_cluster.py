"""Clusters: a real `dask scheduler` and two `dask worker` processes on 127.0.0.1 run a
`cluster=address` sweep to completion with the same numbers as a direct run_batch, also
when one worker is killed (-9) mid-sweep (its tasks are resubmitted); an unreachable
scheduler is a one-line error that writes nothing; `cluster=slurm` / `cluster=pbs` give
sensible dask-jobqueue job scripts without a batch system; a local cluster without a
dashboard serves nothing on :8787.

Batch workers that survive real schedulers (issue 12): the job script preloads
vbi.sweep.preload, exports single-threaded BLAS before the worker starts, passes any
dask-jobqueue keyword through (worker_extra_args, job_directives_skip, shebang) and refuses
unknown ones, gives workers a --lifetime that must end before the walltime; local workers
run with one BLAS thread; the dashboard URL is printed when one is asked for, and with the
dashboard off no "Port 8787 is already in use" appears, locally or for slurm; the
documented end-to-end SLURM example (docs/sweep.md) gives exactly the script checked here.
A fake `sbatch` that runs the generated job script in the background (no batch system)
carries a whole sweep whose workers retire at their lifetime and are replaced by adaptive
scaling (slow: `pytest -m slow tests/test_sweep_cluster.py`)."""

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


# ---------------------------------------------------------------------------------------
# batch workers that survive real schedulers
def _script(cfg):
    cluster = jobqueue_cluster(cfg)
    try:
        return cluster.job_script()
    finally:
        cluster.close()


def _worker_line(script):
    return next(line for line in script.splitlines() if "dask_worker" in line)


def test_batch_workers_preload_and_run_single_threaded_blas():
    for kind in ("slurm", "pbs"):
        script = _script({**SLURM, "kind": kind, "job_extra_directives": []})
        lines = script.splitlines()
        worker = _worker_line(script)
        assert "--preload vbi.sweep.preload" in worker, worker
        for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
            assert lines.index(f"export {name}=1") < lines.index(worker), script


def test_any_jobqueue_keyword_passes_through_and_unknown_ones_are_refused():
    from vbi.errors import ConfigError

    script = _script({**SLURM, "worker_extra_args": ["--resources", "vbi=1"],
                      "job_directives_skip": ["--mem"], "shebang": "#!/usr/bin/bash"})
    worker = _worker_line(script)
    assert "--resources vbi=1" in worker and "--preload vbi.sweep.preload" in worker
    assert "#SBATCH --mem" not in script and script.startswith("#!/usr/bin/bash\n")
    with pytest.raises(ConfigError) as err:
        check({**SLURM, "worker_extra_argz": ["x"]})
    assert err.value.key == "cluster.worker_extra_argz"
    with pytest.raises(ConfigError) as err:
        check({**SLURM, "n_workers": 3})  # vbi sets it (from jobs)
    assert err.value.key == "cluster.n_workers"


def test_worker_lifetime_ends_before_the_walltime():
    from vbi.errors import ConfigError

    worker = _worker_line(_script({**SLURM, "lifetime": "110m", "lifetime_stagger": "4m"}))
    assert "--lifetime 110m --lifetime-stagger 4m" in worker, worker
    for lifetime, stagger in (("118m", "4m"), ("2h", None), ("7300s", None)):
        with pytest.raises(ConfigError) as err:
            check({**SLURM, "lifetime": lifetime, "lifetime_stagger": stagger})
        assert err.value.key == "cluster.lifetime" and "walltime" in str(err.value)
    with pytest.raises(ConfigError) as err:
        check({**SLURM, "lifetime": "soon"})
    assert err.value.key == "cluster.lifetime"
    with pytest.raises(ConfigError) as err:
        check({**SLURM, "adapt": {"minimum_jobs": 4, "maximum_jobs": 2}})
    assert err.value.key == "cluster.adapt.maximum_jobs"


def test_no_port_8787_warning_without_a_dashboard(caplog):
    """With port 8787 taken (another user's dashboard), a sweep without a dashboard must not
    print distributed's "Port 8787 is already in use" (slurm used dask's default :8787)."""
    import logging
    import socket
    import warnings

    from vbi.sweep.cluster import client_for, dashboard_link

    holder = socket.socket()
    try:
        holder.bind(("", 8787))
        holder.listen()
    except OSError:
        pass  # already taken by someone else: just as good
    try:
        with warnings.catch_warnings(record=True) as seen, caplog.at_level(logging.WARNING):
            warnings.simplefilter("always")
            _script(SLURM)
            with client_for({"kind": "local", "n_workers": 1,
                             "dashboard_address": None}) as client:
                assert dashboard_link(client, {"kind": "local"}) is None
                blas = client.run(lambda: {k: os.environ.get(k) for k in (
                    "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")})
        text = caplog.text + "".join(str(w.message) for w in seen)
        assert "8787" not in text and "already in use" not in text, text
        assert all(v == "1" for env in blas.values() for v in env.values()), blas
    finally:
        holder.close()


def test_the_dashboard_url_is_printed_when_one_is_on(tmp_path, capsys):
    from vbi.cli.sweep import main

    # vbi-sweep's main() in this process, its local cluster real (one worker process)
    assert main(["sweep=smoke", "sweep.axes.vehicle.speed=[60]", "sweep.axes.bridge.n_modes=[1]",
                 "sweep.axes.tmd=[none]", "sweep.progress=false", "cluster.n_workers=1",
                 "cluster.dashboard_address=127.0.0.1:0",
                 f"store.path={tmp_path / 'd.zarr'}"]) == 0
    err = capsys.readouterr().err
    line = next(x for x in err.splitlines() if x.startswith("vbi-sweep: dashboard "))
    assert line.startswith("vbi-sweep: dashboard http://127.0.0.1:") and line.endswith(
        "/status"), line


#: The end-to-end example of docs/sweep.md ("Clusters"), as overrides.
DOC_EXAMPLE = ["cluster=slurm", "cluster.jobs=4", "cluster.cores=8", "cluster.processes=8",
               "cluster.memory=16GB", "cluster.walltime=02:00:00", "cluster.queue=short",
               "cluster.account=myproj", "cluster.lifetime=110m", "cluster.lifetime_stagger=4m",
               "cluster.adapt={minimum_jobs:0,maximum_jobs:4}",
               "cluster.job_script_prologue=[source /shared/vbi/.venv/bin/activate]",
               "store.path=/shared/results/sweep.zarr"]
#: What docs/sweep.md shows as its generated job script (the lines that do not vary).
DOC_SCRIPT = """#!/usr/bin/env bash

#SBATCH -J vbi-sweep
#SBATCH -p short
#SBATCH -A myproj
#SBATCH -n 1
#SBATCH --cpus-per-task=8
#SBATCH --mem=15G
#SBATCH -t 02:00:00
export OMP_NUM_THREADS=1
export MKL_NUM_THREADS=1
export OPENBLAS_NUM_THREADS=1
source /shared/vbi/.venv/bin/activate
"""


def test_the_documented_slurm_example_gives_the_documented_job_script():
    from vbi.sweep.compose import compose_plan

    docs = (Path(__file__).resolve().parents[1] / "docs" / "sweep.md").read_text()
    for override in DOC_EXAMPLE:
        assert override in docs, override
    _, config = compose_plan(["sweep=smoke", *DOC_EXAMPLE])
    cfg = check(config["cluster"])
    script = _script(cfg)
    assert script.startswith(DOC_SCRIPT), script
    worker = _worker_line(script)
    assert worker.startswith(sys.executable)
    assert "--nthreads 1" in worker and "--nworkers 8" in worker
    tail = ("--nanny --death-timeout 60 --preload vbi.sweep.preload --lifetime 110m "
            "--lifetime-stagger 4m")
    assert worker.endswith(tail), worker
    assert DOC_SCRIPT.strip() in docs and tail in docs


FAKE_SBATCH = """#!/usr/bin/env bash
# a fake sbatch: run the job script in the background here, as SLURM would on a node
n=$(ls "$FAKE_SLURM_DIR"/job-*.sh 2>/dev/null | wc -l)
cp "$1" "$FAKE_SLURM_DIR/job-$n.sh"
setsid bash "$FAKE_SLURM_DIR/job-$n.sh" > "$FAKE_SLURM_DIR/job-$n.log" 2>&1 < /dev/null &
echo "Submitted batch job $!"
"""
FAKE_SCANCEL = """#!/usr/bin/env bash
for job in "$@"; do kill -TERM -- "-$job" 2>/dev/null; done
exit 0
"""


@pytest.mark.slow
def test_a_fake_slurm_run_survives_workers_retiring_at_their_lifetime(tmp_path, request):
    """The generated job script run for real (a fake sbatch): workers with a 6 s lifetime
    retire mid-sweep, adaptive scaling submits new jobs, the sweep completes."""
    if "slow" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("a fake SLURM run is slow: run it with -m slow")
    bindir = tmp_path / "bin"
    bindir.mkdir()
    for name, text in (("sbatch", FAKE_SBATCH), ("scancel", FAKE_SCANCEL)):
        (bindir / name).write_text(text)
        (bindir / name).chmod(0o755)
    jobs = tmp_path / "jobs"
    jobs.mkdir()
    env = {**os.environ, "PATH": f"{bindir}:{os.environ['PATH']}", "FAKE_SLURM_DIR": str(jobs)}
    store = tmp_path / "s.zarr"
    out = subprocess.run([str(BIN / "vbi-sweep"), *AXES, "cluster=slurm", "cluster.cores=1",
                          "cluster.processes=1", "cluster.memory=2GB", "cluster.lifetime=6s",
                          "cluster.adapt={minimum_jobs:1,maximum_jobs:1}",
                          "cluster.wait_timeout=120", f"store.path={store}"],
                         env=env, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    ds = xr.open_zarr(store)
    assert (ds["status"].values == 1).all()
    expected = _expected(AXES)
    for name in PEAKS:
        np.testing.assert_allclose(ds[name].values, expected[name], rtol=1e-12, err_msg=name)
    scripts = sorted(jobs.glob("job-*.sh"))
    assert len(scripts) >= 2, "no worker retired: the sweep was shorter than the lifetime"
    assert "--lifetime 6s" in scripts[0].read_text()
