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


def machine() -> str:
    """The CPU and the code numba generates for it, for a benchmark's first line: the
    lanes (vbi.engine.lanes) are SIMD across seeds, so their ratios to the scalar smooth
    kernel depend on the vector width (AVX-512 against AVX2: docs/roughness.md, Cost).
    NUMBA_CPU_NAME / NUMBA_CPU_FEATURES, when set, are what numba compiles for; the model is
    vbi.jit_target's choice (importing vbi makes it)."""
    import os
    import platform

    from llvmlite import binding
    from numba.core import config

    from vbi import jit_target

    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as info:
            model = next((line.split(":", 1)[1].strip() for line in info
                          if line.startswith("model name")), model)
    except OSError:
        pass
    host = binding.get_host_cpu_name()
    features = config.CPU_FEATURES or binding.get_host_cpu_features().flatten()
    enabled = {f[1:] for f in features.split(",") if f.startswith("+")}
    widest = next((isa for isa in ("avx512f", "avx2", "sse4.2") if isa in enabled), "none")
    return (f"machine: {model}, {os.cpu_count()} cores; numba compiles for "
            f"{jit_target.tuned_for()} "
            f"(host {host}), widest vectors {widest}")
