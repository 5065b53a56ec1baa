"""Dask clusters from the ``cluster`` config group: local, address, slurm, pbs.

The sweep layer is the only place that touches Dask; this module is the only one that
starts or connects to a cluster.

Batch workers (slurm, pbs) get what a real scheduler needs: ``--preload vbi.sweep.preload``
(the kernel loaded at worker start), single-threaded BLAS (:data:`THREAD_VARIABLES`
exported in the job script; one thread per worker process is the sweep's model), and,
with ``lifetime``, ``--lifetime``/``--lifetime-stagger`` so that workers retire before the
job's walltime kills them, with adaptive scaling (``adapt``, or as many jobs as ``jobs``)
submitting fresh jobs in their place; a retiring worker's task runs again elsewhere (a
chunk's writes are idempotent). Any other dask-jobqueue keyword passes through
(``+cluster.job_directives_skip=[...]``), checked against dask-jobqueue's own signature.
"""

from __future__ import annotations

import contextlib
import inspect
import logging
import re
from collections.abc import Iterator, Mapping
from typing import Any

from vbi.errors import ConfigError, check_keys

KEYS: dict[str, set[str]] = {
    "local": {"kind", "n_workers", "threads_per_worker", "memory_limit", "dashboard_address"},
    "address": {"kind", "address", "timeout"},
    "slurm": {"kind", "jobs", "cores", "processes", "memory", "walltime", "queue", "account",
              "interface", "local_directory", "log_directory", "job_extra_directives",
              "job_script_prologue", "wait_timeout", "dashboard_address", "worker_extra_args",
              "job_directives_skip", "lifetime", "lifetime_stagger", "adapt"},
}
KEYS["pbs"] = KEYS["slurm"] | {"resource_spec"}
#: Dask settings of cluster=local (see client_for)
LOCAL_QUIET = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}
#: cluster config keys that vbi handles itself (everything else of slurm/pbs goes to
#: dask-jobqueue as it is)
OWN_KEYS = {"kind", "jobs", "wait_timeout", "dashboard_address", "lifetime", "lifetime_stagger",
            "adapt"}
#: dask-jobqueue keywords vbi sets itself
RESERVED = {"n_workers", "job_cls", "loop", "asynchronous", "scheduler", "config_name"}
#: Exported in every batch job (and set for local workers): one BLAS/OpenMP thread per
#: worker process, as the sweep runs one single-threaded worker per core.
THREAD_VARIABLES = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
PRELOAD = "vbi.sweep.preload"


def check(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Validate a ``cluster`` section (known kind, known keys, sensible numbers)."""
    cfg = dict(cfg or {})
    kind = cfg.get("kind", "local")
    if kind not in KEYS:
        raise ConfigError("cluster.kind", kind, f"must be one of {sorted(KEYS)} "
                          "(choose with cluster=local|address|slurm|pbs)")
    known = KEYS[kind] | (jobqueue_keywords(kind) - RESERVED if kind in ("slurm", "pbs")
                          else set())
    check_keys("cluster", cfg, known, f"unknown key for cluster={kind}; known: "
               f"{sorted(KEYS[kind])} (and, for slurm/pbs, any dask-jobqueue keyword)")
    positive = {"local": ("n_workers", "threads_per_worker"), "address": (),
                "slurm": ("jobs", "cores", "processes"), "pbs": ("jobs", "cores", "processes")}
    for key in positive[kind]:
        value = cfg.get(key, 1)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ConfigError(f"cluster.{key}", value, "must be an integer >= 1")
    if kind == "address":
        address = cfg.get("address")
        if not isinstance(address, str) or not address.strip():
            raise ConfigError("cluster.address", address, "give the scheduler's address, e.g. "
                              "cluster.address=tcp://10.0.0.1:8786")
    if kind in ("slurm", "pbs") and cfg.get("processes", 1) > cfg.get("cores", 1):
        raise ConfigError("cluster.processes", cfg.get("processes"),
                          f"must be <= cluster.cores={cfg.get('cores')} (one thread per worker)")
    if kind in ("slurm", "pbs"):
        _check_lifetime(cfg)
        _check_adapt(cfg.get("adapt"))
    return {"kind": kind, **cfg}


def jobqueue_keywords(kind: str) -> set[str]:
    """Every keyword dask-jobqueue's cluster and job classes of ``kind`` accept.

    Parameters
    ----------
    kind : ``slurm`` or ``pbs``
    """
    import dask_jobqueue

    cluster = {"slurm": dask_jobqueue.SLURMCluster, "pbs": dask_jobqueue.PBSCluster}[kind]
    names: set[str] = set()
    for cls in (*cluster.__mro__, *cluster.job_cls.__mro__):
        init = cls.__dict__.get("__init__")
        if init is None:
            continue
        names |= {p.name for p in inspect.signature(init).parameters.values()
                  if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name != "self"}
    return names


def _seconds(key: str, value: Any) -> float:
    from dask.utils import parse_timedelta

    try:
        return float(parse_timedelta(str(value), default="s"))
    except (ValueError, KeyError, TypeError):
        raise ConfigError(key, value, "must be a duration, e.g. 55m, 3300s or 1h") from None


def walltime_seconds(text: Any) -> float | None:
    """A batch walltime ``[D-]HH:MM:SS`` in seconds; None for any other form (SLURM's
    shorter forms are ambiguous without knowing the system: not checked).

    Parameters
    ----------
    text : the walltime as the batch system takes it
    """
    match = re.fullmatch(r"(?:(\d+)-)?(\d+):(\d+):(\d+)", str(text).strip())
    if not match:
        return None
    days, hours, minutes, seconds = (int(g or 0) for g in match.groups())
    return 86400 * days + 3600 * hours + 60 * minutes + seconds


def _check_lifetime(cfg: Mapping[str, Any]) -> None:
    lifetime = cfg.get("lifetime")
    if lifetime is None:
        return
    life = _seconds("cluster.lifetime", lifetime)
    stagger = _seconds("cluster.lifetime_stagger", cfg.get("lifetime_stagger") or 0)
    wall = walltime_seconds(cfg.get("walltime"))
    if wall is not None and life + stagger >= wall:
        raise ConfigError("cluster.lifetime", lifetime,
                          f"with lifetime_stagger={cfg.get('lifetime_stagger')} it must end "
                          f"before the walltime {cfg.get('walltime')}, so that workers retire "
                          "before the batch system kills their job (e.g. 5 minutes less)")


def _check_adapt(adapt: Any) -> None:
    if adapt is None:
        return
    if not isinstance(adapt, Mapping):
        raise ConfigError("cluster.adapt", adapt, "give {minimum_jobs: N, maximum_jobs: M} "
                          "(or null for a fixed number of jobs)")
    check_keys("cluster.adapt", adapt, {"minimum_jobs", "maximum_jobs"})
    low, high = adapt.get("minimum_jobs", 0), adapt.get("maximum_jobs", 1)
    for key, value in (("minimum_jobs", low), ("maximum_jobs", high)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigError(f"cluster.adapt.{key}", value, "must be an integer >= 0")
    if high < max(low, 1):
        raise ConfigError("cluster.adapt.maximum_jobs", high,
                          f"must be >= 1 and >= cluster.adapt.minimum_jobs={low}")


def worker_args(cfg: Mapping[str, Any]) -> list[str]:
    """The batch workers' extra arguments: the preload, the lifetime, the user's own.

    Parameters
    ----------
    cfg : a checked slurm/pbs ``cluster`` section
    """
    args = [str(a) for a in cfg.get("worker_extra_args") or []]
    if PRELOAD not in args:
        args += ["--preload", PRELOAD]
    if cfg.get("lifetime") is not None:
        args += ["--lifetime", str(cfg["lifetime"])]
        if cfg.get("lifetime_stagger"):
            args += ["--lifetime-stagger", str(cfg["lifetime_stagger"])]
    return args


def start_jobs(cluster: Any, cfg: Mapping[str, Any]) -> None:
    """Submit the jobs: adaptive between ``adapt``'s bounds, else ``jobs`` of them (kept
    at that number, replacing retired ones, when workers have a ``lifetime``).

    Parameters
    ----------
    cluster : an unscaled dask-jobqueue cluster (:func:`jobqueue_cluster`)
    cfg : its checked ``cluster`` section
    """
    jobs = cfg.get("jobs", 1)
    adapt = cfg.get("adapt")
    if adapt is not None:
        cluster.adapt(minimum_jobs=adapt.get("minimum_jobs", 0),
                      maximum_jobs=adapt.get("maximum_jobs", 1))
    elif cfg.get("lifetime") is not None:
        cluster.adapt(minimum_jobs=jobs, maximum_jobs=jobs)
    else:
        cluster.scale(jobs=jobs)


def dashboard_link(client: Any, cfg: Mapping[str, Any]) -> str | None:
    """The dashboard's URL when the ``cluster`` section asks for one, else None.

    Parameters
    ----------
    client : the connected ``distributed.Client``
    cfg : the checked ``cluster`` section
    """
    if cfg.get("kind") == "address":
        try:
            has = "dashboard" in client.scheduler_info().get("services", {})
        except Exception:
            has = False
        return client.dashboard_link if has else None
    if cfg.get("dashboard_address") is None:
        return None
    return client.dashboard_link


def jobqueue_cluster(cfg: Mapping[str, Any]) -> Any:
    """An unscaled dask-jobqueue cluster (SLURMCluster or PBSCluster) from the config.

    Nothing is submitted until it is scaled; ``job_script()`` shows the batch script.
    """
    cfg = check(cfg)
    if cfg["kind"] == "slurm":
        from dask_jobqueue import SLURMCluster as Cluster
    elif cfg["kind"] == "pbs":
        from dask_jobqueue import PBSCluster as Cluster
    else:
        raise ConfigError("cluster.kind", cfg["kind"], "is not a batch-queue cluster")
    import dask

    kwargs = {k: v for k, v in cfg.items() if k not in OWN_KEYS and v not in (None, [], "")}
    for key in ("job_extra_directives", "job_directives_skip"):
        if key in kwargs:
            kwargs[key] = [str(v) for v in kwargs[key]]
    exports = [f"export {k}={v}" for k, v in THREAD_VARIABLES.items()]
    kwargs["job_script_prologue"] = [*exports, *(str(v) for v in
                                                 cfg.get("job_script_prologue") or [])]
    kwargs["worker_extra_args"] = worker_args(cfg)
    kwargs.setdefault("job_name", "vbi-sweep")
    kwargs.setdefault("cores", 1)
    kwargs.setdefault("memory", "4GB")
    scheduler = dict(kwargs.pop("scheduler_options", None) or {})
    settings: dict[str, Any] = {}
    if cfg.get("dashboard_address") is not None:
        scheduler["dashboard_address"] = str(cfg["dashboard_address"])
    else:  # no dashboard: nothing served, no "Port 8787 is already in use"
        scheduler.setdefault("dashboard_address", "127.0.0.1:0")
        settings["distributed.scheduler.http.routes"] = []
    with dask.config.set(settings):
        return Cluster(scheduler_options=scheduler, **kwargs)


@contextlib.contextmanager
def client_for(cfg: Mapping[str, Any]) -> Iterator[Any]:
    """A connected ``distributed.Client`` for the ``cluster`` config; closed on exit.

    Raises
    ------
    ConfigError
        Bad settings, or the scheduler cannot be reached / no worker arrives in time.
    """
    from distributed import Client, LocalCluster

    cfg = check(cfg)
    kind = cfg["kind"]
    cluster = None
    try:
        if kind == "local":
            import dask

            # Housekeeping that wakes every 10-100 ms (the workers' statistical profiler,
            # the event-loop tick watch, the nannies' memory polls in this process) takes
            # CPU from two busy one-thread workers on two cores; tasks last seconds.
            settings, scheduler = dict(LOCAL_QUIET), {}
            settings["distributed.nanny.pre-spawn-environ"] = {
                **dask.config.get("distributed.nanny.pre-spawn-environ", {}), **THREAD_VARIABLES}
            if cfg.get("dashboard_address") is None:
                # distributed's scheduler starts an HTTP server even without a dashboard,
                # on :8787 of every interface; "none" is: no routes, a free loopback port
                settings["distributed.scheduler.http.routes"] = []
                scheduler["dashboard_address"] = "127.0.0.1:0"
            with dask.config.set(settings):
                cluster = LocalCluster(
                    scheduler_kwargs=scheduler,
                    n_workers=cfg.get("n_workers", 2),
                    threads_per_worker=cfg.get("threads_per_worker", 1),
                    processes=True,
                    memory_limit=cfg.get("memory_limit", "auto"),
                    dashboard_address=cfg.get("dashboard_address"),
                    silence_logs=logging.ERROR,
                    preload=["vbi.sweep.preload"],  # workers load the kernel while starting
                )
            client = Client(cluster)
        elif kind == "address":
            try:
                client = Client(cfg["address"], timeout=cfg.get("timeout", 30))
            except (OSError, TimeoutError) as exc:
                raise ConfigError("cluster.address", cfg["address"],
                                  f"cannot connect to the scheduler: {exc}") from None
        else:
            cluster = jobqueue_cluster(cfg)
            start_jobs(cluster, cfg)
            client = Client(cluster)
            try:
                client.wait_for_workers(1, timeout=cfg.get("wait_timeout", 600))
            except TimeoutError:
                client.close()
                raise ConfigError("cluster.wait_timeout", cfg.get("wait_timeout", 600),
                                  f"no {kind} worker started in time (see "
                                  f"{cfg.get('log_directory') or 'the job logs'})") from None
        try:
            yield client
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()
