"""The fuzzy controller as a force law: physical scaling around the normalised surface.

    U = force_scale * S(clip(e / error_scale), clip(de / rate_scale)),  |U| <= force_limit

S is the Mamdani surface of :mod:`vbi.control.fuzzy` (built with scikit-fuzzy, evaluated
through its tabulated form). e = -(y - w_c) for ``signal: suspension`` (the paper) or
e = -y for ``signal: body``; de is its rate from the state.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from vbi.control.base import Active, gain, law_defaults, positive
from vbi.control.fuzzy import FuzzyMembership, FuzzySurface, surface_max_slopes, tabulate
from vbi.errors import ConfigError

# Defaults (vbi/conf/controller/fuzzy.yaml) from the paper's case at 90 m/s (passive run,
# docs/control.md): peak suspension stroke 3.4 mm (5.3 mm at worst over 10-200 m/s), peak
# stroke rate 25 mm/s, body displacement 3.7 mm, body velocity 20 mm/s. The universes'
# edges sit at about 2-3x those, so the controller works inside its rule base and
# saturates gracefully.
_FUZZY = law_defaults("fuzzy")


@functools.lru_cache(maxsize=16)
def _max_slopes(membership: FuzzyMembership) -> tuple[float, float]:
    return surface_max_slopes(tabulate(membership))


@functools.lru_cache(maxsize=16)
def _origin_slopes(membership: FuzzyMembership) -> tuple[float, float]:
    surface = tabulate(membership)
    h = 0.05
    s_e = float(surface.evaluate(h, 0.0) - surface.evaluate(-h, 0.0)) / (2 * h)
    s_r = float(surface.evaluate(0.0, h) - surface.evaluate(0.0, -h)) / (2 * h)
    return abs(s_e), abs(s_r)


@dataclass(frozen=True)
class Fuzzy(Active):
    """The paper's Mamdani controller (Table 2) with physical input/output gains.

    Parameters
    ----------
    signal : ``suspension`` (e = -(y - w_c)) or ``body`` (e = -y)
    error_scale : |e| [m] mapped to the edge of the normalised error universe
    rate_scale : |de/dt| [m/s] mapped to the edge of the rate universe
    force_scale : force [N] at the edge of the output universe
    force_limit : actuator saturation [N]
    time_constant : first-order actuator lag [s] (0 = none)
    membership : triangular MFs on the normalised universes
    """

    force_limit: float = _FUZZY["force_limit"]
    time_constant: float = _FUZZY["time_constant"]
    signal: str = _FUZZY["signal"]
    error_scale: float = _FUZZY["error_scale"]
    rate_scale: float = _FUZZY["rate_scale"]
    force_scale: float = _FUZZY["force_scale"]
    membership: FuzzyMembership = field(default_factory=FuzzyMembership)
    kind: ClassVar[str] = "fuzzy"
    ROW: ClassVar[tuple[str, ...]] = ("inverse_error_scale", "inverse_rate_scale", "force_scale")

    def __post_init__(self) -> None:
        self._validate_common()
        for name in ("error_scale", "rate_scale"):
            object.__setattr__(self, name, positive(f"controller.{name}", getattr(self, name)))
        object.__setattr__(self, "force_scale", gain("controller.force_scale", self.force_scale))

    @classmethod
    def from_config(cls, params: Mapping[str, object]) -> Fuzzy:
        """Build from a resolved ``controller`` section (without ``kind``/``name``).

        Parameters
        ----------
        params : the law's parameters by name; ``membership`` as a mapping of MF triples
        """
        params = dict(params)
        membership = params.pop("membership", None) or {}
        if not isinstance(membership, Mapping):
            raise ConfigError("controller.membership", membership, "must be a mapping")
        return cls(**params, membership=FuzzyMembership.from_mapping(membership))

    def surface(self) -> FuzzySurface:
        """The tabulated normalised surface (cached)."""
        return tabulate(self.membership)

    def surface_table(self) -> np.ndarray:
        """The table the engine interpolates, on the uniform grid over [-1, 1]^2."""
        return self.surface().table

    def signal_gains(self, where: str = "max") -> tuple[float, float]:
        """Local stiffness [N/m] and damping [N s/m] of the law on its signal.

        Parameters
        ----------
        where : ``"max"`` for the largest anywhere on the surface (which sets the
            engine's step) or ``"origin"`` for its small-signal linearisation at e = de = 0
        """
        s_e, s_r = _max_slopes(self.membership) if where == "max" else _origin_slopes(
            self.membership
        )
        return self.force_scale * s_e / self.error_scale, self.force_scale * s_r / self.rate_scale

    @property
    def inverse_error_scale(self) -> float:
        """1 / error_scale [1/m]: the kernel multiplies in its loop."""
        return 1.0 / self.error_scale

    @property
    def inverse_rate_scale(self) -> float:
        """1 / rate_scale [s/m]."""
        return 1.0 / self.rate_scale

    def lookup_table(self) -> np.ndarray:
        """The normalised surface the kernel interpolates (:meth:`surface_table`)."""
        return self.surface_table()

    def structure(self) -> tuple:
        """Kind and membership: one surface table per batch."""
        return (self.kind, self.membership)

    def _law(self, e: np.ndarray, de: np.ndarray, yd: np.ndarray) -> np.ndarray:
        return self.force(e, de)

    def force(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """Saturated actuator force [N] (numpy reference).

        Parameters
        ----------
        e : error [m]
        de : its rate [m/s]
        """
        if type(e) is type(de) is np.float64:  # one point (Controller.command's scalars)
            u = self.force_scale * self.surface().evaluate(e / self.error_scale,
                                                           de / self.rate_scale)
            if math.isfinite(u):
                return np.float64(min(max(u, -self.force_limit), self.force_limit))
        u = self.force_scale * self.surface().evaluate(np.asarray(e) / self.error_scale,
                                                       np.asarray(de) / self.rate_scale)
        return np.clip(u, -self.force_limit, self.force_limit)
