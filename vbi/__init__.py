"""vbi: vehicle-bridge interaction at scale."""

__version__ = "0.1.0"

from vbi.errors import ConfigError
from vbi.simulate import simulate

__all__ = ["ConfigError", "__version__", "simulate"]
