"""A one-line notice while numba compiles the kernel (one to a few minutes after an install).

Whether the compiled kernel is cached is read from numba's cache index of
:func:`vbi.engine.kernel.integrate_batch` (``__pycache__/kernel.integrate_batch-*.nbi``
next to the source, or numba's user-wide cache for a read-only install). That index is
numba's private API: if it cannot be read, the notice is printed on the first use in
each process instead. Only entries compiled for this process's CPU model count (numba
keys them by it; vbi.jit_target may choose another than the host's). A warm index for
another signature still compiles silently (rare: vbi calls the kernel with one
signature).
"""

from __future__ import annotations

import sys
from typing import TextIO

_shown = False


def kernel_cache_cold() -> bool | None:
    """True if the kernel is not in numba's cache (it will compile), False if it is,
    None if that cannot be told."""
    try:
        from numba.core.registry import cpu_target

        from vbi.engine import kernel

        index = kernel.integrate_batch._cache._cache_file._load_index()
        # an entry is keyed (signature, the code generator's CPU, the bytecode's hashes):
        # one compiled for another CPU model (vbi.jit_target) is not this process's
        target = cpu_target.target_context.codegen().magic_tuple()
        return not any(isinstance(key, tuple) and len(key) > 1 and key[1] == target
                       for key in index)
    except Exception:
        return None


def notify(prog: str = "vbi", stream: TextIO | None = None) -> bool:
    """Print the notice once per process if the kernel is about to compile.

    Parameters
    ----------
    prog : the prefix of the line (``vbi-sweep``)
    stream : where to print (default ``sys.stderr``)

    Returns
    -------
    bool
        True if the notice was printed now.
    """
    global _shown
    if _shown:
        return False
    cold = kernel_cache_cold()
    if cold is False:
        return False
    _shown = True
    what = ("compiling" if cold else "loading or compiling")
    print(f"{prog}: {what} the numba kernel (one to a few minutes on the first run after "
          "an install; cached afterwards)", file=stream or sys.stderr, flush=True)
    return True
