"""Force laws for the suspension actuator, as frozen validated specifications.

The actuator acts between body and contact point: +U on the body, -U on the deck.
Each active law has a saturation ``force_limit`` [N] and an optional first-order lag
``time_constant`` [s] (tau U' = U_cmd - U). The feedback signal is either the
suspension deflection r = y - w_c (the paper: e = 0 - r) or the body displacement
(e = -y); de/dt comes from the state, never from finite differences.
"""

from __future__ import annotations

from dataclasses import dataclass

from vbi.errors import ConfigError, check_number

SIGNALS = ("suspension", "body")


def _gain(key: str, value: object) -> float:
    return check_number(key, value, strict=False)


def _positive(key: str, value: object) -> float:
    return check_number(key, value)


def _signal(value: object) -> str:
    if value not in SIGNALS:
        raise ConfigError("controller.signal", value, f"must be one of {list(SIGNALS)}")
    return str(value)


@dataclass(frozen=True)
class Passive:
    """No actuator: U = 0."""

    kind = "passive"


@dataclass(frozen=True)
class _Active:
    force_limit: float = 2000.0
    time_constant: float = 0.0

    def _validate_common(self) -> None:
        object.__setattr__(self, "force_limit", _gain("controller.force_limit", self.force_limit))
        object.__setattr__(
            self, "time_constant", _gain("controller.time_constant", self.time_constant)
        )


@dataclass(frozen=True)
class Skyhook(_Active):
    """Skyhook damper U = -c_sky dy/dt [N], with c_sky = ``sky_damping`` [N s/m]."""

    sky_damping: float = 5000.0
    kind = "skyhook"

    def __post_init__(self) -> None:
        self._validate_common()
        object.__setattr__(self, "sky_damping", _gain("controller.sky_damping", self.sky_damping))


@dataclass(frozen=True)
class PD(_Active):
    """PD law U = kp e + kd de/dt on the chosen signal; kp [N/m], kd [N s/m]."""

    kp: float = 20000.0
    kd: float = 2000.0
    signal: str = "suspension"
    kind = "pd"

    def __post_init__(self) -> None:
        self._validate_common()
        object.__setattr__(self, "kp", _gain("controller.kp", self.kp))
        object.__setattr__(self, "kd", _gain("controller.kd", self.kd))
        object.__setattr__(self, "signal", _signal(self.signal))
