"""Errors raised by vbi; every one names the offending key and value."""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration value is missing, unknown or outside its physical range.

    Raised before any work starts. ``key`` is the dotted config path
    (``bridge.length``), ``value`` the offending value.
    """

    def __init__(self, key: str, value: object, reason: str) -> None:
        self.key = key
        self.value = value
        self.reason = reason
        super().__init__(f"{key}={value!r}: {reason}")
