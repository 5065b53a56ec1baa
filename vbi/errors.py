"""Errors raised by vbi; every one names the offending key and value."""

from __future__ import annotations

import math
import numbers
from collections.abc import Collection, Mapping


class ConfigError(ValueError):
    """A configuration value is missing, unknown or outside its physical range.

    Parameters
    ----------
    key : the dotted config path
    value : the offending value
    reason : what is wrong and what is accepted

    Raised before any work starts. ``key`` is the dotted config path
    (``bridge.length``), ``value`` the offending value.
    """

    def __init__(self, key: str, value: object, reason: str) -> None:
        self.key = key
        self.value = value
        self.reason = reason
        super().__init__(f"{key}={value!r}: {reason}")


def check_keys(prefix: str, mapping: Mapping, known: Collection[str],
               reason: str | None = None) -> None:
    """Refuse the first key of ``mapping`` not in ``known``, naming ``prefix.key`` and its
    value; ``reason`` defaults to "unknown key; known: [sorted keys]".

    Parameters
    ----------
    prefix : the section's dotted path (``tmd.devices[0]``)
    mapping : the given section
    known : its accepted keys
    reason : the message (None: the sorted known keys)
    """
    for key in mapping:
        if key not in known:
            raise ConfigError(f"{prefix}.{key}", mapping[key],
                              reason or f"unknown key; known: {sorted(known)}")


def check_number(key: str, value: object, *, minimum: float = 0.0, strict: bool = True,
                 allow_none: bool = False, unit: str = "") -> float | None:
    """A finite real number above ``minimum`` (``>=`` when not ``strict``), as float.

    Parameters
    ----------
    key : the dotted config path
    value : the given value
    minimum : the bound, in the value's unit
    strict : ``>`` when True, ``>=`` otherwise
    allow_none : whether None passes
    unit : text ending the message, e.g. ``" [s]"``

    Raises :class:`ConfigError` naming ``key`` and the value otherwise; with
    ``allow_none`` a None passes through. ``unit`` (e.g. ``" [s]"``) ends the message.
    """
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(key, value, "must be a number")
    number = float(value)
    if not math.isfinite(number) or (number <= minimum if strict else number < minimum):
        relation = ">" if strict else ">="
        null = "null or " if allow_none else ""
        raise ConfigError(key, number, f"must be {null}a finite number {relation} {minimum:g}{unit}")
    return number
