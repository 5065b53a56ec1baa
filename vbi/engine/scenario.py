"""One scenario: the physical model, the control law and the solver settings."""

from __future__ import annotations

from dataclasses import dataclass, field

from vbi.control import Controller, Passive
from vbi.errors import ConfigError, check_number
from vbi.model import TMD, Bridge, Vehicle
from vbi.road import Road, Smooth


@dataclass(frozen=True)
class Solver:
    """Fixed-step RK4 settings.

    Parameters
    ----------
    dt : largest time step [s]; None chooses it from the fastest rate in the model
        and ``steps_per_period``. The crossing (and the free phase) are split into a
        whole number of steps no longer than dt.
    free_vibration : duration after the vehicle leaves [s]; None = one fundamental
        bridge period 1/f1.
    convective : include v * phi'(vt) * eta in the contact velocity.
    steps_per_period : RK4 steps per period of the fastest rate (accuracy target).
    """

    dt: float | None = None
    free_vibration: float | None = None
    convective: bool = True
    steps_per_period: float = 30.0

    def __post_init__(self) -> None:
        check_number("solver.dt", self.dt, allow_none=True, unit=" [s]")
        check_number("solver.free_vibration", self.free_vibration, strict=False,
                     allow_none=True, unit=" [s]")
        if not isinstance(self.convective, bool):
            raise ConfigError("solver.convective", self.convective, "must be true or false")
        check_number("solver.steps_per_period", self.steps_per_period, minimum=4.0, strict=False)


@dataclass(frozen=True)
class Scenario:
    """Everything needed to integrate one crossing.

    Parameters
    ----------
    bridge : the beam
    vehicle : the vehicle and its speed
    tmds : the deck's tuned mass dampers, resolved against the bridge's modes
    controller : the suspension actuator's law (:data:`vbi.control.LAWS`)
    solver : the RK4 settings
    road : the road profile under the wheels
    """

    bridge: Bridge = field(default_factory=Bridge)
    vehicle: Vehicle = field(default_factory=Vehicle)
    tmds: tuple[TMD, ...] = ()
    controller: Controller = field(default_factory=Passive)
    solver: Solver = field(default_factory=Solver)
    road: Road = field(default_factory=Smooth)

    def __post_init__(self) -> None:
        if not isinstance(self.controller, Controller):
            raise ConfigError("controller", self.controller, "must be a vbi.control law "
                              "(Passive, Skyhook, PD, Fuzzy)")
        if not self.vehicle.has_body and self.controller.active:
            raise ConfigError(
                "controller.kind", self.controller.kind,
                "an actuator needs a body on a suspension: use a vehicle with one "
                "(vehicle=quarter_car, half_car, ...) or controller=passive",
            )

    @property
    def crossing_time(self) -> float:
        """First axle's entry to the last one's exit, (L + vehicle length) / v [s]."""
        return (self.vehicle.length + self.bridge.length) / self.vehicle.speed

    @property
    def free_vibration_time(self) -> float:
        """Duration of the free phase after the exit [s]."""
        fv = self.solver.free_vibration
        return 1.0 / float(self.bridge.frequencies[0]) if fv is None else float(fv)

    def structure(self) -> tuple:
        """What must be shared by the scenarios of one batch."""
        return (
            self.bridge.n_modes,
            len(self.tmds),
            self.vehicle.structure(),
            self.solver.convective,
            self.controller.structure(),
            self.road.kind != "smooth",  # seeds and profile parameters share a batch
        )

