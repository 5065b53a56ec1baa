"""Axis values from the config: lists, scalars and range strings.

A leaf of ``sweep.axes`` is a list (``[60, 90]``), a scalar (one value) or a range
string (``'linspace(10,200,96)'``, ``'range(1,9)'``, ``'geomspace(1e3,1e5,5)'``).
Range strings are parsed here, never evaluated.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from vbi.errors import ConfigError

RANGE_FUNCTIONS = ("linspace", "range", "geomspace")
RANGE_RE = re.compile(r"^\s*(?P<func>[A-Za-z_]\w*)\s*\((?P<args>[^()]*)\)\s*$")
_INT_RE = re.compile(r"^[+-]?\d+$")
_CALL_START = re.compile(r"^\s*(%s)\s*\(" % "|".join(RANGE_FUNCTIONS))  # noqa: UP031

Scalar = bool | int | float | str


class AxisValues(Sequence):
    """The values of a range-string axis, held as one numpy array (8 bytes a value).

    Indexing and iteration give plain Python scalars (``float``/``int``), exactly the
    values ``np.linspace``/``np.geomspace``/``range`` give, so a 10^7-value axis costs
    80 MB instead of a tuple of Python floats (~3.5 GB with its list and set).

    Parameters
    ----------
    array : 1-d float64 or int64 array of distinct values
    """

    __slots__ = ("_array",)

    def __init__(self, array: np.ndarray) -> None:
        self._array = np.asarray(array)
        self._array.setflags(write=False)

    def __len__(self) -> int:
        return int(self._array.shape[0])

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return self._array[index].tolist()
        return self._array[index].item()

    def __iter__(self) -> Any:
        for start in range(0, len(self), 65536):
            yield from self._array[start:start + 65536].tolist()

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        return self._array if dtype is None else self._array.astype(dtype)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, AxisValues):
            return bool(np.array_equal(self._array, other._array))
        if isinstance(other, Sequence):
            return len(other) == len(self) and list(self) == list(other)
        return NotImplemented

    def __hash__(self) -> int:
        return hash((len(self), self._array[:1].tobytes(), self._array[-1:].tobytes()))

    def __repr__(self) -> str:
        return f"AxisValues({describe(self)})"

    @property
    def array(self) -> np.ndarray:
        """The values as a read-only numpy array."""
        return self._array

    @property
    def numeric(self) -> bool:
        """Always True: range strings give numbers."""
        return True


def is_range_string(value: object) -> bool:
    """True if ``value`` looks like ``name(...)`` with a supported range function."""
    if not isinstance(value, str):
        return False
    match = RANGE_RE.match(value)
    return bool(match) and match.group("func") in RANGE_FUNCTIONS


def _looks_like_call(text: str) -> bool:
    """``name(...)`` or the start of one: parsed as a range string (and errors if bad)."""
    return bool(RANGE_RE.match(text)) or bool(_CALL_START.match(text))


def _number(key: str, text: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(key, spec, f"{text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise ConfigError(key, spec, f"{text.strip()!r} is not a finite number")
    return value


def _integer(key: str, text: str, spec: str, what: str) -> int:
    if not _INT_RE.match(text.strip()):
        raise ConfigError(key, spec, f"{what} must be an integer, got {text.strip()!r}")
    return int(text)


def parse_range(key: str, spec: str) -> AxisValues:
    """Values of a range string.

    Parameters
    ----------
    key : dotted config key, for messages (``sweep.axes.vehicle.speed``)
    spec : ``linspace(start, stop, num)`` (both ends included, as numpy),
        ``range(start, stop[, step])`` (integers, stop excluded, as Python) or
        ``geomspace(start, stop, num)`` (geometric, both ends included)

    Returns
    -------
    AxisValues of float (linspace, geomspace) or int (range)

    Raises
    ------
    ConfigError
        For an unknown function, a wrong number of arguments or a bad argument.
    """
    match = RANGE_RE.match(spec)
    if not match:
        raise ConfigError(key, spec, "bad range string; use 'linspace(a,b,n)', "
                          "'range(a,b[,step])' or 'geomspace(a,b,n)'")
    func, args = match.group("func"), [a for a in match.group("args").split(",")]
    if func not in RANGE_FUNCTIONS:
        raise ConfigError(key, spec, f"unknown range function {func!r}; use one of "
                          f"{', '.join(RANGE_FUNCTIONS)}")
    if func == "range":
        if len(args) not in (2, 3):
            raise ConfigError(key, spec, "range takes 2 or 3 integers: range(start, stop[, step])")
        ints = [_integer(key, a, spec, "every range argument") for a in args]
        if len(ints) == 3 and ints[2] == 0:
            raise ConfigError(key, spec, "range step must not be 0")
        try:
            return AxisValues(np.arange(*ints, dtype=np.int64))
        except (OverflowError, ValueError):
            raise ConfigError(key, spec, "range arguments must fit in 64-bit integers") from None
    if len(args) != 3:
        raise ConfigError(key, spec, f"{func} takes 3 arguments: {func}(start, stop, num)")
    start, stop = _number(key, args[0], spec), _number(key, args[1], spec)
    num = _integer(key, args[2], spec, "num")
    if num < 1:
        raise ConfigError(key, spec, f"num must be >= 1, got {num}")
    if func == "geomspace":
        if start == 0 or stop == 0 or (start < 0) != (stop < 0):
            raise ConfigError(key, spec, "geomspace needs start and stop of one sign, not 0")
        values = np.geomspace(start, stop, num)
    else:
        values = np.linspace(start, stop, num)
    return AxisValues(values.astype(np.float64))


def value_count(raw: object) -> int:
    """How many values an axis spec has, without building them (1 if it does not parse:
    :func:`parse_values` reports that)."""
    if isinstance(raw, str) and _looks_like_call(raw):
        match = RANGE_RE.match(raw)
        args = match.group("args").split(",") if match else []
        try:
            if match and match.group("func") == "range" and len(args) in (2, 3):
                return len(range(*(int(a) for a in args)))
            if len(args) == 3:
                return max(1, int(args[2]))
        except ValueError:
            pass
        return 1
    if isinstance(raw, Sequence) and not isinstance(raw, str):
        return len(raw)
    return 1


def _scalar(key: str, value: object, raw: object) -> Scalar:
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool | int | float | str):
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(key, raw, f"axis value {value!r} is not finite")
        return value
    raise ConfigError(key, raw, "an axis value must be a number, a string or a boolean "
                      f"(got {type(value).__name__}); a leaf axis is a list or a range string")


def parse_values(key: str, raw: object) -> Sequence[Scalar]:
    """The values of one axis.

    Parameters
    ----------
    key : dotted key of the axis for messages (``sweep.axes.vehicle.speed``)
    raw : a list/tuple of scalars, a range string, or one scalar

    Returns
    -------
    list of plain Python scalars (:class:`AxisValues` for a range string), at least one,
    no duplicates

    Raises
    ------
    ConfigError
        Empty axis, duplicate values, mixed strings and numbers, nested values or a
        bad range string.
    """
    if isinstance(raw, str) and _looks_like_call(raw):
        values = parse_range(key, raw)
        if not len(values):
            raise ConfigError(key, raw, "empty axis: give at least one value")
        equal = np.flatnonzero(np.diff(values.array) == 0)
        if equal.size:
            raise ConfigError(key, raw, f"duplicate value {values[int(equal[0])]!r}: axis "
                              "values must be distinct")
        return values
    if isinstance(raw, Sequence) and not isinstance(raw, str):
        values = [_scalar(key, v, list(raw)) for v in raw]
    else:
        values = [_scalar(key, raw, raw)]
    if not values:
        raise ConfigError(key, raw, "empty axis: give at least one value")
    kinds = {"str" if isinstance(v, str) else "bool" if isinstance(v, bool) else "number"
             for v in values}
    if len(kinds) > 1:
        raise ConfigError(key, raw, f"mixed value types ({', '.join(sorted(kinds))}) in one axis")
    seen: set = set()
    for v in values:
        marker = (type(v) is bool, v)
        if marker in seen:
            raise ConfigError(key, raw, f"duplicate value {v!r}: axis values must be distinct")
        seen.add(marker)
    return values


def coordinate_array(values: Sequence[Scalar]) -> np.ndarray:
    """Values as a coordinate array: int64, float64, bool or object (strings)."""
    if isinstance(values, AxisValues):
        return values.array
    if all(isinstance(v, str) for v in values):
        return np.array(list(values), dtype=object)
    if all(isinstance(v, bool) for v in values):
        return np.array(list(values), dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return np.array(list(values), dtype=np.int64)
    return np.array([float(v) for v in values], dtype=np.float64)


def describe(values: Sequence[Any], spec: object = None) -> str:
    """Short text of an axis for messages: its range string or a few values."""
    if isinstance(spec, str) and is_range_string(spec):
        return spec.replace(" ", "")
    items = values
    if len(items) <= 6:
        return "[" + ", ".join(map(_fmt, items)) + "]"
    return (f"[{_fmt(items[0])}, {_fmt(items[1])}, ..., {_fmt(items[-1])}] "
            f"({len(items)} values)")


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.10g}"
    return str(value)
