"""The interface every actuator law implements, and its shared validation.

A law is a frozen dataclass subclassing :class:`Controller`: its fields are its
parameters (defaults read from ``vbi/conf/controller/<kind>.yaml``, the one source),
``__post_init__`` validates them, and four methods tell the engine all it needs:
:meth:`Controller.parameter_row` (the kernel's parameter row), :meth:`Controller.gains`
(small-signal and largest local gains, which set the time step),
:meth:`Controller.command` (the force law in numpy, the reference integration's) and
:meth:`Controller.structure` (what scenarios of one batch must share). The laws are
registered in one place, :data:`vbi.control.LAWS`; docs/control.md shows how to add one.

The actuator acts between body and contact point: +U on the body, -U on the deck. An
active law saturates at ``force_limit`` [N] and may lag by ``time_constant`` [s]
(tau U' = U_cmd - U). Its feedback signal is the suspension deflection r = y - w_c (the
paper: e = -r) or the body displacement (e = -y); de/dt comes from the state.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from vbi.defaults import option
from vbi.errors import ConfigError, check_number

SIGNALS = ("suspension", "body")
#: columns of the kernel's parameter row shared by every active law; a law's own
#: parameters follow from LAW_COLUMN on (at most ROW_SIZE - LAW_COLUMN of them)
ROW_LIMIT, ROW_TAU, ROW_SIGNAL, LAW_COLUMN = 0, 1, 2, 3
ROW_SIZE = 8


def law_defaults(kind: str) -> dict[str, Any]:
    """A law's documented parameters, from its YAML option (without ``kind``, ``name``).

    Parameters
    ----------
    kind : the law's name, which is also its option under ``vbi/conf/controller``
    """
    return {k: v for k, v in option("controller", kind).items() if k not in ("kind", "name")}


def gain(key: str, value: object) -> float:
    """A finite number >= 0 as float; ConfigError naming ``key`` otherwise.

    Parameters
    ----------
    key : dotted config key for the message (``controller.kp``)
    value : the given value (a gain in its own unit)
    """
    return check_number(key, value, strict=False)


def positive(key: str, value: object) -> float:
    """A finite number > 0 as float; ConfigError naming ``key`` otherwise.

    Parameters
    ----------
    key : dotted config key for the message
    value : the given value
    """
    return check_number(key, value)


def signal(value: object) -> str:
    """The feedback signal's name, one of :data:`SIGNALS`.

    Parameters
    ----------
    value : the given ``controller.signal``
    """
    if value not in SIGNALS:
        raise ConfigError("controller.signal", value, f"must be one of {list(SIGNALS)}")
    return str(value)


@dataclass(frozen=True)
class Controller:
    """An actuator law (abstract): see the module docstring for the interface.

    Subclasses set ``kind`` (their config name) and implement the methods below; the
    passive law is the one with no actuator.
    """

    kind: ClassVar[str] = ""
    #: False for the passive law: no actuator force and no actuator state
    active: ClassVar[bool] = True
    #: the law's own numbers in its kernel row, in column order from LAW_COLUMN on
    #: (attribute names; the kernel reads them at :meth:`column`)
    ROW: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def column(cls, name: str) -> int:
        """The kernel row's column of one of the law's numbers (an entry of ``ROW``).

        Parameters
        ----------
        name : the attribute's name, e.g. ``"kp"``
        """
        return LAW_COLUMN + cls.ROW.index(name)

    @classmethod
    def defaults(cls) -> dict[str, Any]:
        """The law's documented parameters (its YAML option)."""
        return law_defaults(cls.kind)

    @classmethod
    def from_config(cls, params: Mapping[str, Any]) -> Controller:
        """The law from a resolved ``controller`` section without ``kind`` and ``name``.

        Parameters
        ----------
        params : the law's parameters by name (each in the unit its field documents)
        """
        return cls(**params)

    def parameter_row(self) -> np.ndarray:
        """The kernel's parameter row (ROW_SIZE floats, read-only; zeros for the passive
        law): the force limit, the lag and the signal (0 suspension, 1 body), then ``ROW``."""
        row = self.__dict__.get("_row_cache")  # a law is frozen: its row is computed once
        if row is None:
            row = np.zeros(ROW_SIZE)
            if self.active:
                row[ROW_LIMIT] = self.force_limit
                row[ROW_TAU] = self.time_constant
                row[ROW_SIGNAL] = 0.0 if getattr(self, "signal", "suspension") == "suspension" \
                    else 1.0
                row[LAW_COLUMN:LAW_COLUMN + len(self.ROW)] = [getattr(self, n) for n in self.ROW]
            row.flags.writeable = False
            self.__dict__["_row_cache"] = row
        return row

    def lookup_table(self) -> np.ndarray | None:
        """A table the kernel interpolates for this law (None: the law needs none)."""
        return None

    def gains(self, where: str = "max") -> tuple[float, float, float, float]:
        """Equivalent (suspension stiffness [N/m], suspension damping [N s/m], body
        stiffness [N/m], body damping [N s/m]) the law adds: its :meth:`signal_gains`
        placed on its signal; zeros without an actuator or when it saturates at 0.

        Parameters
        ----------
        where : ``"max"`` for its largest local gains (they set the stability bound and
            the accuracy step) or ``"origin"`` for its small-signal linearisation
        """
        cache = self.__dict__.setdefault("_gains_cache", {})  # a law is frozen: computed once
        if where not in cache:
            cache[where] = self._gains(where)
        return cache[where]

    def _gains(self, where: str) -> tuple[float, float, float, float]:
        if getattr(self, "force_limit", 0.0) == 0.0:
            return 0.0, 0.0, 0.0, 0.0  # no actuator, or one saturated at zero, adds nothing
        kp, kd = self.signal_gains(where)
        if getattr(self, "signal", "suspension") == "suspension":
            return kp, kd, 0.0, 0.0
        return 0.0, 0.0, kp, kd

    def signal_gains(self, where: str = "max") -> tuple[float, float]:
        """(stiffness [N/m], damping [N s/m]) of the law on its own signal.

        Parameters
        ----------
        where : ``"max"`` (largest local gains) or ``"origin"`` (small-signal)
        """
        raise NotImplementedError

    def command(self, r: ArrayLike, rd: ArrayLike, y: ArrayLike, yd: ArrayLike) -> ArrayLike:
        """Saturated force command U [N]: the numpy reference of the kernel's switch
        (scalars, or arrays of samples).

        Parameters
        ----------
        r : suspension deflection y - w_c [m]
        rd : its rate [m/s]
        y : body displacement [m]
        yd : body velocity [m/s]
        """
        on_suspension = getattr(self, "signal", "suspension") == "suspension"
        limit = self.force_limit  # a law without one (passive) overrides command
        if type(r) is type(rd) is type(y) is type(yd) is np.float64:
            # one point, the reference right-hand side's every call: in plain floats, as
            # numpy's per-call overhead was most of a law's cost (the same bits: np.clip is
            # maximum then minimum)
            u = self._law(-r, -rd, yd) if on_suspension else self._law(-y, -yd, yd)
            if math.isfinite(u):
                return np.float64(min(max(u, -limit), limit))
        e, de = (-np.asarray(r), -np.asarray(rd)) if on_suspension else (-np.asarray(y),
                                                                         -np.asarray(yd))
        return np.clip(self._law(e, de, np.asarray(yd)), -limit, limit)

    def _law(self, e: np.ndarray, de: np.ndarray, yd: np.ndarray) -> np.ndarray:
        """The force before saturation [N] from the error, its rate and the body velocity."""
        raise NotImplementedError

    def structure(self) -> tuple:
        """What the scenarios of one batch must share (the kernel compiles per kind)."""
        return (self.kind,)

    @property
    def lag(self) -> float:
        """The actuator's time constant [s] as integrated: 0 when no force can act."""
        return 0.0


@dataclass(frozen=True)
class Active(Controller):
    """Shared fields of the active laws.

    Parameters
    ----------
    force_limit : saturation |U| <= force_limit [N]
    time_constant : first-order actuator lag [s] (0 = none)
    """

    force_limit: float = 0.0
    time_constant: float = 0.0

    def _validate_common(self) -> None:
        object.__setattr__(self, "force_limit", gain("controller.force_limit", self.force_limit))
        object.__setattr__(self, "time_constant",
                           gain("controller.time_constant", self.time_constant))
        if "signal" in {f.name for f in fields(self)}:  # skyhook's is fixed (the body)
            object.__setattr__(self, "signal", signal(self.signal))

    @property
    def lag(self) -> float:
        """The actuator's time constant [s] as integrated: 0 when no force can act."""
        return self.time_constant if self.force_limit > 0 else 0.0
