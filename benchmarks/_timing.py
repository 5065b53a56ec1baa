"""Timing helper shared by the benchmarks (run them as scripts: ``python benchmarks/x.py``,
which puts this folder on the import path)."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_of(fn: Callable[[], object], repeat: int = 5) -> float:
    """Best wall time of ``repeat`` calls of ``fn`` [s] (the least disturbed by other load).

    Parameters
    ----------
    fn : the call to time, without arguments
    repeat : how many times to call it
    """
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)
