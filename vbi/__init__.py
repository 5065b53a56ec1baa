"""vbi: vehicle-bridge interaction at scale."""

__version__ = "0.1.0"

from vbi import jit_cache, jit_target

try:  # before numba builds its code generator (jit_cache's locators build it)
    jit_target.choose()
except (ImportError, AttributeError) as error:  # numba's API moved: its own choice stands
    import warnings

    warnings.warn(f"vbi could not choose numba's CPU model ({error})", stacklevel=2)

try:  # before any jitted function loads from numba's cache
    jit_cache.refresh()
except (ImportError, AttributeError, OSError) as error:  # numba's API moved; unreadable
    import warnings

    warnings.warn(f"vbi could not check numba's cache against its sources ({error}); after "
                  "changing vbi's sources, clear vbi's __pycache__/*.nbi", stacklevel=2)

from vbi.errors import ConfigError
from vbi.simulate import simulate

__all__ = ["ConfigError", "__version__", "simulate"]
