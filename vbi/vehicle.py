"""A vehicle as data: axles at offsets, optional suspensions, wheels and rigid bodies.

One description covers every model: a moving-force train is axles with loads and
nothing else; a quarter car is one body on one suspended axle; a half car is one body
with bounce and pitch on two suspended axles (optionally with unsprung wheel masses); a
railway coach is a car body resting through secondary suspensions on two bogies, each a
body on two suspended axles.

The engine needs only the linear-algebra form of it (:class:`VehicleMatrices`, the
formulation of VBI-2D): vehicle degrees of freedom q (every body's bounce and, if it has
one, pitch; every wheel's bounce) with a diagonal mass M, internal stiffness and damping
K, C (suspensions that end on a wheel, secondary suspensions between bodies), and per axle a *contact element* (the tyre, or
the suspension itself when there is no wheel) of stiffness k_a and damping c_a joining
the vehicle point l_a . q to the road or deck under the axle. Coordinates are measured
from static equilibrium on a rigid road; z is up; a body's pitch theta [rad] is positive
when its rear (larger offsets) rises, so a body point at offset d moves by
y + (d - position) theta.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vbi.defaults import option
from vbi.errors import ConfigError, check_number

GRAVITY = 9.81  # m/s^2

#: Model names with the first wave's flat keys (mass, stiffness, damping); any other
#: model name is a label of a vehicle given by its axles and bodies.
FLAT_MODELS = ("quarter_car", "moving_force")


@dataclass(frozen=True)
class Suspension:
    """Spring and damper between a body and its axle (the actuator acts in parallel).

    Parameters
    ----------
    stiffness : k_s [N/m] (> 0)
    damping : c_s [N s/m] (>= 0)
    """

    stiffness: float
    damping: float = 0.0
    where: str = field(default="vehicle.axles[0].suspension", compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", check_number(f"{self.where}.stiffness",
                                                           self.stiffness))
        object.__setattr__(self, "damping", check_number(f"{self.where}.damping", self.damping,
                                                         strict=False))


@dataclass(frozen=True)
class Wheel:
    """Unsprung mass on a tyre spring and damper.

    Parameters
    ----------
    mass : m_w [kg] (> 0)
    stiffness : tyre k_t [N/m] (> 0)
    damping : tyre c_t [N s/m] (>= 0)
    """

    mass: float
    stiffness: float
    damping: float = 0.0
    where: str = field(default="vehicle.axles[0].wheel", compare=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("mass", "stiffness"):
            object.__setattr__(self, name, check_number(f"{self.where}.{name}",
                                                        getattr(self, name)))
        object.__setattr__(self, "damping", check_number(f"{self.where}.damping", self.damping,
                                                         strict=False))


@dataclass(frozen=True)
class Axle:
    """One axle (contact point), ``offset`` metres behind the first.

    Parameters
    ----------
    offset : distance behind the first axle [m] (the first is 0)
    load : static load [N], downward magnitude: given for an axle without suspension
        (a moving force); None for a suspended axle (it follows from equilibrium)
    suspension, wheel : optional; a wheel needs a suspension above it
    """

    offset: float
    load: float | None = None
    suspension: Suspension | None = None
    wheel: Wheel | None = None


@dataclass(frozen=True)
class Body:
    """A rigid body held up by the suspensions of ``axles``, or by other bodies.

    A body on bodies (a railway car body on its bogies) rests on each of them through
    one ``suspension`` (the secondary suspension: spring and damper, no actuator) joining
    its point over that body's centre of mass to that centre; the bodies under it rest
    on axles.

    Parameters
    ----------
    mass : [kg]
    axles : indices of the axles whose suspensions hold it (empty for a body on bodies)
    position : offset of the centre of mass behind the first axle [m]; None = the mean
        of its supports' offsets (axles, or the centres of the bodies under it)
    pitch_inertia : about the centre of mass [kg m^2]; needed (and only allowed) when
        the body's supports are at two or more offsets
    bodies : indices of the bodies that hold it (a body on bodies has no axles)
    suspension : the secondary suspension at each of ``bodies`` (required with them)
    """

    mass: float
    axles: tuple[int, ...]
    position: float | None = None
    pitch_inertia: float | None = None
    bodies: tuple[int, ...] = ()
    suspension: Suspension | None = None

    @property
    def has_pitch(self) -> bool:
        return self.pitch_inertia is not None

    @property
    def on_bodies(self) -> bool:
        """Whether it is given as a body on bodies (supports or a secondary suspension)."""
        return bool(self.bodies) or self.suspension is not None


#: the paper's quarter car (vbi/conf/vehicle/quarter_car.yaml): the defaults below read it
_PAPER_CAR = option("vehicle", "quarter_car")


@dataclass(frozen=True)
class VehicleMatrices:
    """The vehicle's linear form (see the module docstring); A axles, D dofs, S suspensions.

    mass (D,); stiffness, damping (D, D) internal; contact_stiffness, contact_damping (A,)
    (0 for a moving force); contact (A, D) the vector l_a; load (A,) static loads [N];
    suspension_axle (S,) the axle of each suspension; upper (S, D) its body point;
    lower (S, D) its wheel (zero row when it ends on the contact); lower_is_contact (S,);
    body_dofs (nb, 2) the bounce and pitch dof of each body (-1: no pitch).
    """

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    contact_stiffness: np.ndarray
    contact_damping: np.ndarray
    contact: np.ndarray
    load: np.ndarray
    suspension_axle: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    lower_is_contact: np.ndarray
    body_dofs: np.ndarray

    @property
    def n_dofs(self) -> int:
        return int(self.mass.shape[0])

    def rigid_road(self, axles: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(K, C) of the vehicle alone on a rigid road: internal plus contact elements.

        Parameters
        ----------
        axles : (A,) bool, the axles whose contact elements tie to the road (default all)
        """
        tied = slice(None) if axles is None else np.asarray(axles, dtype=bool)
        g = self.contact[tied]
        kk = self.stiffness + np.einsum("a,ai,aj->ij", self.contact_stiffness[tied], g, g)
        cc = self.damping + np.einsum("a,ai,aj->ij", self.contact_damping[tied], g, g)
        return kk, cc


@dataclass(frozen=True)
class Vehicle:
    """A vehicle crossing at constant speed: axles and the bodies they hold.

    Build the first wave's models with :meth:`quarter_car` and :meth:`moving_force`.

    Parameters
    ----------
    model : a label (``quarter_car``, ``moving_force``, ``half_car``, ``hslm_a1``, ...)
    speed : v [m/s]
    axles : the axles, offsets non-decreasing from 0
    bodies : the rigid bodies (none for a moving-force train)
    """

    model: str = "quarter_car"
    speed: float = _PAPER_CAR["speed"]
    axles: tuple[Axle, ...] = (Axle(0.0, None, Suspension(_PAPER_CAR["stiffness"],
                                                          _PAPER_CAR["damping"])),)
    bodies: tuple[Body, ...] = (Body(_PAPER_CAR["mass"], (0,)),)

    def __post_init__(self) -> None:
        if not isinstance(self.model, str) or not self.model:
            raise ConfigError("vehicle.model", self.model, "must be a non-empty name")
        object.__setattr__(self, "speed", check_number("vehicle.speed", self.speed))
        object.__setattr__(self, "axles", tuple(self.axles))
        object.__setattr__(self, "bodies", tuple(self.bodies))
        _check(self)
        object.__setattr__(self, "_matrices", _matrices(self))
        # asked once per scenario by every batch (its structure check, its static load)
        object.__setattr__(self, "_structure", _structure(self._matrices, len(self.axles)))
        object.__setattr__(self, "_weight", float(self._matrices.load.sum()))

    # -- the first wave's models ------------------------------------------------------
    @classmethod
    def quarter_car(cls, mass: float = _PAPER_CAR["mass"],
                    stiffness: float = _PAPER_CAR["stiffness"],
                    damping: float = _PAPER_CAR["damping"], speed: float = _PAPER_CAR["speed"],
                    model: str = "quarter_car") -> Vehicle:
        """One body of ``mass`` [kg] on one suspension (k [N/m], c [N s/m])."""
        mass = check_number("vehicle.mass", mass)
        susp = Suspension(stiffness, damping, where="vehicle")
        return cls(model, speed, (Axle(0.0, None, susp),), (Body(mass, (0,)),))

    @classmethod
    def moving_force(cls, mass: float = _PAPER_CAR["mass"], speed: float = _PAPER_CAR["speed"],
                     model: str = "moving_force") -> Vehicle:
        """The weight m g [N] of ``mass`` as one moving force."""
        mass = check_number("vehicle.mass", mass)
        return cls(model, speed, (Axle(0.0, mass * GRAVITY),), ())

    # -- derived ------------------------------------------------------------------------
    @property
    def matrices(self) -> VehicleMatrices:
        return self._matrices  # type: ignore[attr-defined]

    @property
    def has_body(self) -> bool:
        return bool(self.bodies)

    @property
    def n_axles(self) -> int:
        return len(self.axles)

    @property
    def offsets(self) -> np.ndarray:
        """Axle offsets behind the first [m]."""
        return np.array([a.offset for a in self.axles], dtype=float)

    @property
    def loads(self) -> np.ndarray:
        """Static axle loads [N] (given, or from static equilibrium)."""
        return self.matrices.load

    @property
    def weight(self) -> float:
        """Total static load [N]."""
        return self._weight  # type: ignore[attr-defined]

    @property
    def mass(self) -> float:
        """Total mass [kg]: bodies and wheels (a moving force: its weight / g)."""
        if not self.has_body:
            return self.weight / GRAVITY
        return float(self.matrices.mass[self._translational()].sum())

    def _translational(self) -> np.ndarray:
        pitch = self.matrices.body_dofs[:, 1]
        return np.setdiff1d(np.arange(self.matrices.n_dofs), pitch[pitch >= 0])

    def _only_suspension(self, name: str) -> float:
        suspended = [a.suspension for a in self.axles if a.suspension is not None]
        if len(suspended) != 1:
            raise AttributeError(f"Vehicle.{name}: defined for one suspension, this vehicle "
                                 f"has {len(suspended)}")
        return getattr(suspended[0], name)

    @property
    def stiffness(self) -> float:
        """The suspension stiffness [N/m] of a one-suspension vehicle (the quarter car)."""
        return self._only_suspension("stiffness")

    @property
    def damping(self) -> float:
        """The suspension damping [N s/m] of a one-suspension vehicle (the quarter car)."""
        return self._only_suspension("damping")

    @property
    def length(self) -> float:
        """First to last axle [m]."""
        return float(self.axles[-1].offset)

    @property
    def frequency(self) -> float:
        """Lowest natural frequency on a rigid road [Hz] (0 without bodies)."""
        if not self.has_body:
            return 0.0
        mat = self.matrices
        kk, _ = mat.rigid_road()
        w2 = np.linalg.eigvals(kk / np.sqrt(np.outer(mat.mass, mat.mass)))
        return float(np.sqrt(np.min(w2.real))) / (2.0 * math.pi)

    def structure(self) -> tuple:
        """What scenarios of one batch must share (the kernel's array shapes and flags)."""
        return self._structure  # type: ignore[attr-defined]


def _structure(mat: VehicleMatrices, n_axles: int) -> tuple:
    """(axles, dofs, lower_is_contact, body_dofs, suspension_axle) as hashable tuples."""
    return (n_axles, mat.n_dofs, tuple(mat.lower_is_contact.tolist()),
            tuple(map(tuple, mat.body_dofs.tolist())), tuple(mat.suspension_axle.tolist()))


def _check(v: Vehicle) -> None:
    """ConfigError naming the key and value of the first inconsistency."""
    if not v.axles:
        raise ConfigError("vehicle.axles", [], "must list at least one axle")
    previous = 0.0
    for i, axle in enumerate(v.axles):
        key = f"vehicle.axles[{i}]"
        off = check_number(f"{key}.offset", axle.offset, strict=False, unit=" [m]")
        if i == 0 and off != 0.0:
            raise ConfigError(f"{key}.offset", off, "the first axle's offset must be 0 "
                              "(offsets are measured behind the first axle)")
        if off < previous:
            raise ConfigError(f"{key}.offset", off, f"axles must be in order: offsets "
                              f"non-decreasing (the previous one is {previous})")
        previous = off
        if axle.wheel is not None and axle.suspension is None:
            raise ConfigError(f"{key}.wheel", axle.wheel.mass, "a wheel needs a suspension "
                              "above it (give suspension, or drop the wheel)")
        if axle.suspension is None:
            if axle.load is None:
                raise ConfigError(f"{key}.load", None, "is required for an axle without "
                                  "suspension (a moving force) [N]")
            check_number(f"{key}.load", axle.load, unit=" [N]")
        elif axle.load is not None:
            raise ConfigError(f"{key}.load", axle.load, "a suspended axle's load follows from "
                              "static equilibrium: leave it out")
    held: dict[int, int] = {}
    for b, body in enumerate(v.bodies):
        key = f"vehicle.bodies[{b}]"
        check_number(f"{key}.mass", body.mass, unit=" [kg]")
        if body.on_bodies:
            continue  # checked below, once every body on axles is
        if not body.axles:
            raise ConfigError(f"{key}.axles", list(body.axles), "a body needs at least one axle")
        for a in body.axles:
            if isinstance(a, bool) or not isinstance(a, int | np.integer) or not (
                    0 <= a < len(v.axles)):
                raise ConfigError(f"{key}.axles", list(body.axles),
                                  f"must be axle indices 0..{len(v.axles) - 1}")
            if v.axles[a].suspension is None:
                raise ConfigError(f"{key}.axles", list(body.axles), f"axle {a} has no "
                                  "suspension: a body rests on suspended axles only")
            if a in held:
                raise ConfigError(f"{key}.axles", list(body.axles),
                                  f"axle {a} already holds body {held[a]}")
            held[a] = b
        _check_pitch(key, body, {float(v.axles[a].offset) for a in body.axles}, "axles")
    for b, body in enumerate(v.bodies):
        if body.on_bodies:
            _check_on_bodies(v, b)
    for i, axle in enumerate(v.axles):
        if axle.suspension is not None and i not in held:
            raise ConfigError(f"vehicle.axles[{i}].suspension", axle.suspension.stiffness,
                              "a suspension must hold a body: list the axle in a body's axles")


def _check_pitch(key: str, body: Body, offsets: set[float], supports: str) -> None:
    """A body pitches exactly when its supports are at two or more offsets."""
    position = body.position
    if position is not None:
        check_number(f"{key}.position", position, strict=False, minimum=-math.inf,
                     unit=" [m]")
    if len(offsets) > 1:
        if body.pitch_inertia is None:
            raise ConfigError(f"{key}.pitch_inertia", None, f"is required for a body on "
                              f"{supports} at different offsets [kg m^2]")
        check_number(f"{key}.pitch_inertia", body.pitch_inertia, unit=" [kg m^2]")
    else:
        if body.pitch_inertia is not None:
            raise ConfigError(f"{key}.pitch_inertia", body.pitch_inertia, f"a body on "
                              f"{supports} at one offset cannot pitch: leave it out")
        if position is not None and float(position) != offsets.pop():
            raise ConfigError(f"{key}.position", position, f"a body on {supports} at one "
                              "offset has its centre of mass over them (it cannot pitch)")


def _check_on_bodies(v: Vehicle, b: int) -> None:
    """A body on bodies: valid supports that rest on axles, one secondary suspension."""
    body, key = v.bodies[b], f"vehicle.bodies[{b}]"
    if body.axles:
        raise ConfigError(f"{key}.axles", list(body.axles), "a body on bodies rests on them, "
                          "not on axles: leave its axles empty")
    if not body.bodies:
        raise ConfigError(f"{key}.bodies", [], "a body with a suspension of its own needs "
                          "the bodies that hold it, e.g. [1, 2]")
    if body.suspension is None:
        raise ConfigError(f"{key}.suspension", None, "a body on bodies needs the secondary "
                          "suspension {stiffness, damping} it rests on")
    for s in body.bodies:
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or not (
                0 <= s < len(v.bodies)) or s == b:
            raise ConfigError(f"{key}.bodies", list(body.bodies),
                              f"must be indices of other bodies 0..{len(v.bodies) - 1}")
        if not v.bodies[s].axles:
            raise ConfigError(f"{key}.bodies", list(body.bodies), f"body {s} rests on bodies "
                              "itself: a body on bodies rests on bodies that rest on axles")
    _check_pitch(key, body, {_centre(v, s) for s in body.bodies}, "bodies")


def _centre(v: Vehicle, b: int) -> float:
    """Offset [m] of body b's centre of mass behind the first axle."""
    body = v.bodies[b]
    if body.position is not None:
        return float(body.position)
    if body.axles:
        return float(np.mean([v.axles[a].offset for a in body.axles]))
    return float(np.mean([_centre(v, s) for s in body.bodies]))


def _secondary(v: Vehicle, body_dofs: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray]:
    """Internal (K, C) of the secondary suspensions: body point over each support's centre
    minus that centre (the support's bounce: its pitch has no arm there)."""
    k_int, c_int = np.zeros((d, d)), np.zeros((d, d))
    for b, body in enumerate(v.bodies):
        for s in body.bodies:
            g = np.zeros(d)
            g[body_dofs[b, 0]] = 1.0
            if body_dofs[b, 1] >= 0:
                g[body_dofs[b, 1]] = _centre(v, s) - _centre(v, b)
            g[body_dofs[s, 0]] -= 1.0
            _add_element(k_int, c_int, g, body.suspension)
    return k_int, c_int


def _add_element(k_int: np.ndarray, c_int: np.ndarray, g: np.ndarray,
                 element: Suspension) -> None:
    """Add a spring-damper acting on the relative displacement g . q to K and C."""
    k_int += element.stiffness * np.outer(g, g)
    c_int += element.damping * np.outer(g, g)


def _matrices(v: Vehicle) -> VehicleMatrices:
    """The linear form of a checked vehicle, static loads from equilibrium."""
    mass, body_dofs, point, wheel_dof = _dofs(v)
    d = len(mass)
    k_int, c_int, kc, cc, contact, susp = _couplings(v, point, wheel_dof, body_dofs, d)
    mass_arr = np.array(mass, dtype=float)
    load = _static_loads(v, mass_arr, body_dofs, wheel_dof, (k_int, kc, contact))

    def as2(rows):
        return (np.array(rows, dtype=float).reshape(len(rows), d))
    return VehicleMatrices(
        mass=mass_arr, stiffness=k_int, damping=c_int, contact_stiffness=kc,
        contact_damping=cc, contact=contact, load=load,
        suspension_axle=np.array(susp["axle"], dtype=np.int64), upper=as2(susp["upper"]),
        lower=as2(susp["lower"]), lower_is_contact=np.array(susp["lower_contact"], dtype=bool),
        body_dofs=body_dofs)


def _dofs(v: Vehicle) -> tuple[list[float], np.ndarray, dict[int, np.ndarray], dict[int, int]]:
    """The dofs' masses (each body's bounce, its pitch, then the wheels), each body's dofs
    (-1: no pitch), each axle's vehicle point as a row over the dofs, each wheel's dof."""
    mass: list[float] = []
    body_dofs = np.full((len(v.bodies), 2), -1, dtype=np.int64)
    layout: list[tuple[int, int, float]] = []  # (axle, dof, coefficient)
    for b, body in enumerate(v.bodies):
        body_dofs[b, 0] = len(mass)
        mass.append(float(body.mass))
        if body.has_pitch:
            body_dofs[b, 1] = len(mass)
            mass.append(float(body.pitch_inertia))
        centre = _centre(v, b)
        for a in body.axles:
            layout.append((a, int(body_dofs[b, 0]), 1.0))
            if body.has_pitch:
                layout.append((a, int(body_dofs[b, 1]), float(v.axles[a].offset) - centre))
    wheel_dof = {}
    for i, axle in enumerate(v.axles):
        if axle.wheel is not None:
            wheel_dof[i] = len(mass)
            mass.append(float(axle.wheel.mass))
    point = {a: np.zeros(len(mass)) for a in range(len(v.axles))}
    for a, dof, coef in layout:
        point[a][dof] += coef
    return mass, body_dofs, point, wheel_dof


def _couplings(v: Vehicle, point: dict[int, np.ndarray], wheel_dof: dict[int, int],
               body_dofs: np.ndarray, d: int):
    """Internal stiffness and damping (secondary suspensions, suspensions ending on a
    wheel), each axle's contact element and row, and each suspension's axle, upper and
    lower ends."""
    n_axles = len(v.axles)
    k_int, c_int = _secondary(v, body_dofs, d)
    kc = np.zeros(n_axles)
    cc = np.zeros(n_axles)
    contact = np.zeros((n_axles, d))
    susp: dict[str, list] = {"axle": [], "upper": [], "lower": [], "lower_contact": []}
    for i, axle in enumerate(v.axles):
        s = axle.suspension
        if s is None:
            continue
        susp["axle"].append(i)
        susp["upper"].append(point[i])
        if axle.wheel is None:
            kc[i], cc[i] = s.stiffness, s.damping
            contact[i] = point[i]
            susp["lower"].append(np.zeros(d))
            susp["lower_contact"].append(True)
        else:
            w = np.zeros(d)
            w[wheel_dof[i]] = 1.0
            _add_element(k_int, c_int, point[i] - w, s)
            kc[i], cc[i] = axle.wheel.stiffness, axle.wheel.damping
            contact[i] = w
            susp["lower"].append(w)
            susp["lower_contact"].append(False)
    return k_int, c_int, kc, cc, contact, susp


def _static_loads(v: Vehicle, mass: np.ndarray, body_dofs: np.ndarray,
                  wheel_dof: dict[int, int], springs: tuple[np.ndarray, ...]) -> np.ndarray:
    """Each axle's static load [N]: given for a moving force, from the equilibrium on a
    rigid road (K q = gravity) through the contact element for a suspended one."""
    k_int, kc, contact = springs
    load = np.array([0.0 if a.load is None else float(a.load) for a in v.axles])
    if not mass.size:
        return load
    gravity = np.zeros(mass.size)  # gravity on the bounce dofs only
    for b in range(len(v.bodies)):
        gravity[body_dofs[b, 0]] = -mass[body_dofs[b, 0]] * GRAVITY
    for dof in wheel_dof.values():
        gravity[dof] = -mass[dof] * GRAVITY
    kk = k_int + np.einsum("a,ai,aj->ij", kc, contact, contact)
    q = np.linalg.solve(kk, gravity)
    suspended = kc > 0
    load[suspended] = -(kc * (contact @ q))[suspended]
    for i in np.flatnonzero(suspended):
        if not load[i] > 0:
            raise ConfigError(f"vehicle.axles[{i}]", float(load[i]), "static equilibrium "
                              "puts no load on this axle (a body's centre of mass outside "
                              "its axles?)")
    return load
