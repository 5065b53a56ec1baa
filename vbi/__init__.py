"""vbi: vehicle-bridge interaction at scale."""

__version__ = "0.1.0"

from vbi.errors import ConfigError  # noqa: E402
from vbi.simulate import simulate  # noqa: E402

__all__ = ["ConfigError", "__version__", "simulate"]
