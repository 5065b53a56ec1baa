"""Validated physical description: beam, vehicle, tuned mass dampers.

Frozen dataclasses, SI units, no knowledge of how they are integrated. The beam is
simply supported Euler-Bernoulli with sine modes phi_j(x) = sin(j pi x / L) and a
uniform viscous damping c_eq per metre of span (or a uniform modal damping ratio); z is
positive upward. The vehicle lives in :mod:`vbi.vehicle` (re-exported here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vbi.defaults import option, paper_case
from vbi.errors import ConfigError, check_number
from vbi.vehicle import FLAT_MODELS, GRAVITY, Axle, Body, Suspension, Vehicle, Wheel

__all__ = ["FLAT_MODELS", "GRAVITY", "TMD", "Axle", "Body", "Bridge", "Suspension", "Vehicle",
           "Wheel", "paper_tmds"]

#: the paper's bridge (vbi/conf/config.yaml): the dataclass defaults below read it
_PAPER_BRIDGE = paper_case()["bridge"]


@dataclass(frozen=True)
class Bridge:
    """Simply supported Euler-Bernoulli beam described by its first ``n_modes`` modes.

    Parameters
    ----------
    length : span L [m]
    youngs_modulus : E [Pa]
    second_moment : I [m^4]
    mass_per_length : mu [kg/m]
    damping : c_eq, viscous damping per metre of span [N s/m^2] (zeta_j ~ 1/j^2);
        None when ``damping_ratio`` is given
    n_modes : number of sine modes kept (>= 1)
    damping_ratio : uniform modal damping ratio zeta [-] (railway practice) instead of
        ``damping``; giving both is an error
    """

    length: float = _PAPER_BRIDGE["length"]
    youngs_modulus: float = _PAPER_BRIDGE["youngs_modulus"]
    second_moment: float = _PAPER_BRIDGE["second_moment"]
    mass_per_length: float = _PAPER_BRIDGE["mass_per_length"]
    damping: float | None = _PAPER_BRIDGE["damping"]
    n_modes: int = _PAPER_BRIDGE["n_modes"]
    damping_ratio: float | None = _PAPER_BRIDGE["damping_ratio"]

    def __post_init__(self) -> None:
        for name in ("length", "youngs_modulus", "second_moment", "mass_per_length"):
            object.__setattr__(self, name, check_number(f"bridge.{name}", getattr(self, name)))
        if self.damping is not None and self.damping_ratio is not None:
            raise ConfigError("bridge.damping_ratio", self.damping_ratio,
                              f"give either bridge.damping (c_eq, here {self.damping!r}) or "
                              "bridge.damping_ratio, not both (set bridge.damping=null)")
        if self.damping_ratio is not None:
            object.__setattr__(self, "damping_ratio", check_number(
                "bridge.damping_ratio", self.damping_ratio, strict=False))
        else:
            object.__setattr__(self, "damping", check_number("bridge.damping", self.damping,
                                                                    strict=False))
        n = self.n_modes
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ConfigError("bridge.n_modes", n, "must be an integer >= 1")
        object.__setattr__(self, "n_modes", int(n))

    @property
    def flexural_rigidity(self) -> float:
        """EI [N m^2]."""
        return self.youngs_modulus * self.second_moment

    @property
    def mode_numbers(self) -> np.ndarray:
        """j = 1..n_modes."""
        return np.arange(1, self.n_modes + 1)

    @property
    def angular_frequencies(self) -> np.ndarray:
        """omega_j = (j pi / L)^2 sqrt(EI / mu) [rad/s]."""
        j = self.mode_numbers
        return (j * np.pi / self.length) ** 2 * math.sqrt(self.flexural_rigidity / self.mass_per_length)

    @property
    def frequencies(self) -> np.ndarray:
        """f_j [Hz]."""
        return self.angular_frequencies / (2.0 * np.pi)

    @property
    def modal_mass(self) -> float:
        """N_j = mu L / 2 [kg], the same for every sine mode."""
        return self.mass_per_length * self.length / 2.0

    @property
    def modal_dampings(self) -> np.ndarray:
        """Modal damping c_j [N s/m]: c_eq L / 2 for every mode, or 2 zeta N_j omega_j."""
        if self.damping_ratio is not None:
            return 2.0 * self.damping_ratio * self.modal_mass * self.angular_frequencies
        return np.full(self.n_modes, self.damping * self.length / 2.0)

    @property
    def modal_damping(self) -> float:
        """c_eq L / 2 [N s/m] (c_eq damping only: the same for every sine mode)."""
        if self.damping_ratio is not None:
            raise AttributeError("modal_damping: the bridge has a damping ratio; use "
                                 "modal_dampings")
        return self.damping * self.length / 2.0

    @property
    def damping_ratios(self) -> np.ndarray:
        """zeta_j [-]: c_eq / (2 mu omega_j), or the uniform damping_ratio."""
        if self.damping_ratio is not None:
            return np.full(self.n_modes, self.damping_ratio)
        return self.damping / (2.0 * self.mass_per_length * self.angular_frequencies)

    @property
    def critical_speeds_paper(self) -> np.ndarray:
        """The paper's Eq. (5): v_cr,j = 2 f_j L [m/s] (crossing frequency pi v / L = omega_j)."""
        return 2.0 * self.frequencies * self.length

    @property
    def critical_speeds_resonance(self) -> np.ndarray:
        """Resonance of mode j under one moving load: v = 2 f_j L / j [m/s]."""
        return 2.0 * self.frequencies * self.length / self.mode_numbers

    def static_midspan_deflection(self, force: float) -> float:
        """P L^3 / (48 EI) [m] for a point force P [N] at mid-span (magnitude).

        Parameters
        ----------
        force : the point force P [N]
        """
        return force * self.length**3 / (48.0 * self.flexural_rigidity)

    def mode_shapes(self, x: np.ndarray | float) -> np.ndarray:
        """phi_j(x) for j = 1..n, shape (..., n_modes).

        Parameters
        ----------
        x : positions along the span [m]
        """
        x = np.asarray(x, dtype=float)[..., None]
        return np.sin(self.mode_numbers * np.pi * x / self.length)


def check_span_fraction(key: str, value: object) -> float:
    """A position x / L in [0, 1] as float; ConfigError naming ``key`` otherwise.

    Parameters
    ----------
    key : dotted config key for the message
    value : the given position x / L
    """
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer) or not (
        math.isfinite(float(value)) and 0.0 <= float(value) <= 1.0
    ):
        raise ConfigError(key, value, "must be a number in [0, 1] (a place on the span)")
    return float(value)


@dataclass(frozen=True)
class TMD:
    """A tuned mass damper hanging from the deck at ``span_fraction`` * L.

    Parameters
    ----------
    index : the device's place in ``tmd.devices`` (named in errors; not compared)
    span_fraction : position x / L, in [0, 1]
    mass : m_t [kg]
    stiffness : k_t [N/m]
    damping : c_t [N s/m]

    A device given by a tuning rule (``vbi.tuning``) arrives here already resolved
    against the bridge's modes: its stiffness and damping are always numbers.
    """

    span_fraction: float
    mass: float
    stiffness: float
    damping: float = 0.0
    index: int = field(default=0, compare=False, repr=False)

    def __post_init__(self) -> None:
        p = f"tmd.devices[{self.index}]"
        object.__setattr__(self, "span_fraction",
                           check_span_fraction(f"{p}.span_fraction", self.span_fraction))
        object.__setattr__(self, "mass", check_number(f"{p}.mass", self.mass))
        object.__setattr__(self, "stiffness", check_number(f"{p}.stiffness", self.stiffness))
        object.__setattr__(self, "damping", check_number(f"{p}.damping", self.damping, strict=False))

    @property
    def frequency(self) -> float:
        """sqrt(k_t/m_t)/2pi [Hz]."""
        return math.sqrt(self.stiffness / self.mass) / (2.0 * math.pi)


def paper_tmds() -> tuple[TMD, ...]:
    """The paper's Table 1 (vbi/conf/tmd/paper.yaml): undamped TMDs at L/4 and 3L/4 (tuned
    to mode 2) and L/2 (mode 1)."""
    return tuple(TMD(**device, index=i)
                 for i, device in enumerate(option("tmd", "paper")["devices"]))
