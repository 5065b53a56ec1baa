"""Shared fixtures.

``in_process_cluster``: vbi-sweep's ``cluster=local`` (two worker processes, each starting
an interpreter and loading the kernel: seconds on a loaded machine) replaced by one
in-process Dask client (threads) for the tests whose subject is not the cluster but what a
small sweep writes or prints; the cluster itself is tested in tests/test_sweep_cluster.py,
and real worker processes in the sweeps of tests/test_sweep_resume.py,
tests/test_sweep_store.py, tests/test_notebook.py and tests/test_install.py. Other cluster
kinds (``cluster=address``, ...) still go to the real :func:`vbi.sweep.cluster.client_for`.
"""

from __future__ import annotations

import contextlib

import pytest


@pytest.fixture(scope="session")
def _threaded_client():
    """One in-process Dask client (a scheduler and a worker of two threads) for the session."""
    from distributed import Client

    with Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None,
                scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as client:
        yield client


@pytest.fixture
def in_process_cluster(_threaded_client, monkeypatch):
    """Make ``cluster=local`` use the session's in-process client (not closed after use).

    Parameters
    ----------
    _threaded_client : the session's ``distributed.Client``
    monkeypatch : pytest's, to replace :func:`vbi.sweep.cluster.client_for` for one test
    """
    from vbi.sweep import cluster

    real = cluster.client_for

    @contextlib.contextmanager
    def client_for(cfg):
        if cluster.check(cfg)["kind"] != "local":
            with real(cfg) as client:
                yield client
            return
        yield _threaded_client

    monkeypatch.setattr(cluster, "client_for", client_for)
    return _threaded_client
