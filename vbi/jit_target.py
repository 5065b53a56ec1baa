"""The CPU model numba tunes vbi's kernels for.

numba compiles for the host as LLVM names it (``llvmlite.binding.get_host_cpu_name()``),
with the host's instruction set. On an AMD Zen 5 host (``znver5``; numba 0.68, LLVM 22)
the smooth kernel was measured 1.2x-1.5x slower than the same instructions tuned for LLVM's
generic ``x86-64-v4`` (the AVX-512 level), which prefers 256-bit vectors: with the host's
own features, a smooth scenario of the paper's case took 0.68-0.82 of the time, a
rough-road scenario run as lanes 0.98-0.99 (``benchmarks/bench_tuning.py``;
docs/engine.md, "The CPU numba tunes for"). The results do not depend on the tuning
(numba asks for no fast-math, so LLVM does not reorder floating point operations): every
peak and final state of a mixed set of batches was bit-identical under both.

:func:`choose` runs when vbi is imported, before numba compiles anything. It sets
``numba.core.config.CPU_NAME`` for a host named in :data:`RETUNE`, and leaves numba's
choice alone when the environment sets ``NUMBA_CPU_NAME`` or ``NUMBA_CPU_FEATURES``
(numba's own switches), when ``VBI_CPU_TUNING=native``, or when this process has already
compiled with numba (its code generator is then built for the host; changing the name
afterwards would mislabel numba's cache).
"""

from __future__ import annotations

import os
from collections.abc import Mapping

#: host CPU (LLVM's name) -> the CPU model to tune for instead, with the host's features
RETUNE: dict[str, str] = {"znver5": "x86-64-v4"}
#: the environment variable that keeps numba's own choice (``native``; ``auto``, the
#: default, applies :data:`RETUNE`)
SWITCH = "VBI_CPU_TUNING"


def choose(environ: Mapping[str, str] | None = None) -> str | None:
    """Tune numba for :data:`RETUNE`'s model of this host, if it has one and nothing
    overrides it (module docstring).

    Returns the CPU name set, or None when numba's choice is kept.

    Parameters
    ----------
    environ : the environment to read (default ``os.environ``)
    """
    environ = os.environ if environ is None else environ
    switch = environ.get(SWITCH, "").strip().lower()
    if switch == "native":
        return None
    if switch not in ("", "auto"):
        import warnings

        warnings.warn(f"vbi: {SWITCH}={environ[SWITCH]!r} is not understood (native or auto); "
                      "using auto", stacklevel=3)
    if environ.get("NUMBA_CPU_NAME") or environ.get("NUMBA_CPU_FEATURES"):
        return None
    from llvmlite import binding
    from numba.core import config, registry

    tuned = RETUNE.get(binding.get_host_cpu_name())
    if tuned is None or config.CPU_NAME is not None:
        return None
    if "_toplevel_target_context" in vars(registry.cpu_target):
        return None  # numba's code generator exists: it was built for the host
    config.CPU_NAME = tuned  # the features stay the host's (numba reads them when unset)
    return tuned


def tuned_for() -> str:
    """The CPU model numba compiles for in this process (LLVM's name)."""
    from llvmlite import binding
    from numba.core import config

    return config.CPU_NAME or binding.get_host_cpu_name()
