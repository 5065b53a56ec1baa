"""The linear force laws: passive (no actuator), skyhook and PD.

Each is one frozen dataclass implementing :class:`vbi.control.base.Controller`; its
defaults are read from its YAML option (``vbi/conf/controller/<kind>.yaml``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from vbi.control.base import SIGNALS, Active, Controller, gain, law_defaults

__all__ = ["PD", "SIGNALS", "Passive", "Skyhook"]

_SKYHOOK = law_defaults("skyhook")
_PD = law_defaults("pd")


@dataclass(frozen=True)
class Passive(Controller):
    """No actuator: U = 0."""

    kind: ClassVar[str] = "passive"
    active: ClassVar[bool] = False

    def command(self, r: ArrayLike, rd: ArrayLike, y: ArrayLike, yd: ArrayLike) -> ArrayLike:
        """U = 0 [N], shaped like ``r``.

        Parameters
        ----------
        r : suspension deflection [m] (unused)
        rd : its rate [m/s] (unused)
        y : body displacement [m] (unused)
        yd : body velocity [m/s] (unused)
        """
        return np.zeros_like(np.asarray(r, dtype=float))


@dataclass(frozen=True)
class Skyhook(Active):
    """Skyhook damper U = -c_sky dy/dt, saturated, with an optional first-order lag.

    Parameters
    ----------
    force_limit : saturation [N]
    time_constant : actuator lag [s] (0 = none)
    sky_damping : c_sky [N s/m]
    """

    force_limit: float = _SKYHOOK["force_limit"]
    time_constant: float = _SKYHOOK["time_constant"]
    sky_damping: float = _SKYHOOK["sky_damping"]
    kind: ClassVar[str] = "skyhook"
    #: skyhook feeds back the body's absolute velocity
    signal: ClassVar[str] = "body"
    ROW: ClassVar[tuple[str, ...]] = ("sky_damping",)

    def __post_init__(self) -> None:
        self._validate_common()
        object.__setattr__(self, "sky_damping", gain("controller.sky_damping", self.sky_damping))

    def signal_gains(self, where: str = "max") -> tuple[float, float]:
        """(0, c_sky): damping on the body.

        Parameters
        ----------
        where : ``"max"`` or ``"origin"`` (the same for a linear law)
        """
        return 0.0, self.sky_damping

    def _law(self, e: np.ndarray, de: np.ndarray, yd: np.ndarray) -> np.ndarray:
        return -self.sky_damping * yd


@dataclass(frozen=True)
class PD(Active):
    """PD law U = kp e + kd de/dt on the chosen signal, saturated.

    Parameters
    ----------
    force_limit : saturation [N]
    time_constant : actuator lag [s] (0 = none)
    kp : proportional gain [N/m]
    kd : derivative gain [N s/m]
    signal : ``suspension`` (e = -(y - w_c)) or ``body`` (e = -y)
    """

    force_limit: float = _PD["force_limit"]
    time_constant: float = _PD["time_constant"]
    kp: float = _PD["kp"]
    kd: float = _PD["kd"]
    signal: str = _PD["signal"]
    kind: ClassVar[str] = "pd"
    ROW: ClassVar[tuple[str, ...]] = ("kp", "kd")

    def __post_init__(self) -> None:
        self._validate_common()
        object.__setattr__(self, "kp", gain("controller.kp", self.kp))
        object.__setattr__(self, "kd", gain("controller.kd", self.kd))

    def signal_gains(self, where: str = "max") -> tuple[float, float]:
        """(kp, kd) on the law's signal.

        Parameters
        ----------
        where : ``"max"`` or ``"origin"`` (the same for a linear law)
        """
        return self.kp, self.kd

    def _law(self, e: np.ndarray, de: np.ndarray, yd: np.ndarray) -> np.ndarray:
        return self.kp * e + self.kd * de
