"""Scenarios -> named groups of flat arrays for the compiled kernel, and the time steps."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import numpy as np

from vbi.control import code
from vbi.engine import kernel
from vbi.engine.ride import road_tables, stationary_states
from vbi.engine.scenario import Scenario
from vbi.errors import ConfigError

# RK4's stability boundary is 2*sqrt(2) on the imaginary axis and 2.785 on the real
# axis; refuse explicit steps beyond this fraction of it (the rate is an upper bound).
STABILITY_LIMIT = 2.5
# read-only like the fuzzy laws' cached tables: numba compiles one specialisation of the
# kernel per array type, and a writable table here would double the compile (~20 s)
_EMPTY_TABLE = np.zeros((2, 2))
_EMPTY_TABLE.flags.writeable = False
# two axle events closer than this fraction of the crossing are one event
EVENT_TOLERANCE = 1e-12


@dataclass(frozen=True)
class Steps:
    """Per-scenario segments of the crossing (between the sorted axle entry and exit
    times, each a whole number of steps) and the free phase's step; see kernel.Steps.

    Parameters
    ----------
    seg_t0, seg_dt : (B, G) start and step of each segment [s]
    seg_n : (B, G) int steps, 0 = an empty segment
    seg_on : (B, G, a) bool: the axle is on the span during the segment
    dt_free : (B,) free step [s]
    n_free, n_sub : (B,) int free steps, vehicle sub-steps per free step
    dt_approach, n_approach : (B,) the vehicle's RK4 sub-step on the road's approach [s]
        and their count (0: the run starts at the entry)
    """

    seg_t0: np.ndarray
    seg_dt: np.ndarray
    seg_n: np.ndarray
    seg_on: np.ndarray
    dt_free: np.ndarray
    n_free: np.ndarray
    n_sub: np.ndarray  # vehicle sub-steps per free step (the vehicle alone off the span)
    dt_approach: np.ndarray  # the vehicle's RK4 sub-step on the road's approach [s]
    n_approach: np.ndarray  # their count (0: the run starts at the entry)

    @property
    def n_on(self) -> np.ndarray:
        """Steps of the crossing."""
        return self.seg_n.sum(axis=1)

    @property
    def dt_on(self) -> np.ndarray:
        """Smallest crossing step [s]."""
        return np.where(self.seg_n > 0, self.seg_dt, np.inf).min(axis=1)

    @property
    def crossing_time(self) -> np.ndarray:
        """First entry to last exit [s]."""
        return (self.seg_n * self.seg_dt).sum(axis=1)

    @property
    def duration(self) -> np.ndarray:
        """The whole run [s]."""
        return self.crossing_time + self.n_free * self.dt_free

    def history_rows(self, vehicle_dofs: int) -> np.ndarray:
        """(B,) history rows a run can write at most: one per crossing step and per free
        step, and with a vehicle one per sub-step of the free phase (the kernel's exact free
        phase records them).

        Parameters
        ----------
        vehicle_dofs : the vehicle's degrees of freedom (0: a moving-force train)
        """
        per_free = self.n_sub if vehicle_dofs else np.ones_like(self.n_sub)
        # in floats: a huge run's count must not wrap the int64 around
        return self.n_on + self.n_free.astype(float) * per_free + 1.0

    def kernel(self) -> kernel.Steps:
        """The same steps as the kernel's named tuple."""
        return kernel.Steps(self.seg_t0, self.seg_dt, self.seg_n, self.seg_on, self.dt_free,
                            self.n_free, self.n_sub, self.dt_approach, self.n_approach)


def fastest_rate(scenarios: Sequence[Scenario], on_span: bool) -> np.ndarray:
    """Upper bound [rad/s] on the magnitude of each scenario's eigenvalues.

    Gershgorin bounds of M^-1/2 K M^-1/2 (kappa) and M^-1/2 C M^-1/2 (gamma) row by
    row, |lambda| <= gamma/2 + sqrt(gamma^2/4 + kappa), taking |phi(x)| <= 1 under every
    axle; on the span the load's own frequency n pi v / L counts too.
    """
    return _rates(_columns(scenarios), on_span)


def _stack(rows: list[np.ndarray], shape: tuple[int, ...]) -> np.ndarray:
    return np.array(rows, dtype=float).reshape(len(rows), *shape)


def _columns(scenarios: Sequence[Scenario]) -> dict[str, np.ndarray]:
    """Per-scenario values as arrays (one pass over the dataclasses)."""
    first = scenarios[0]
    n, m = first.bridge.n_modes, len(first.tmds)
    nb = len(scenarios)
    mats = [s.vehicle.matrices for s in scenarios]
    d, na, ns = mats[0].n_dofs, first.vehicle.n_axles, len(mats[0].suspension_axle)
    c: dict[str, np.ndarray] = {}
    for name in ("length", "youngs_modulus", "second_moment", "mass_per_length"):
        c["bridge_" + name] = np.array([getattr(s.bridge, name) for s in scenarios])
    c["speed"] = np.array([s.vehicle.speed for s in scenarios])
    c["road_rate"] = np.array([s.road.rate(s.vehicle.speed) for s in scenarios])
    c["offset"] = _stack([s.vehicle.offsets for s in scenarios], (na,))
    c["load"] = _stack([mt.load for mt in mats], (na,))
    c["mass"] = _stack([mt.mass for mt in mats], (d,))
    c["k_int"] = _stack([mt.stiffness for mt in mats], (d, d))
    c["c_int"] = _stack([mt.damping for mt in mats], (d, d))
    c["kc"] = _stack([mt.contact_stiffness for mt in mats], (na,))
    c["cc"] = _stack([mt.contact_damping for mt in mats], (na,))
    c["contact"] = _stack([mt.contact for mt in mats], (na, d))
    c["upper"] = _stack([mt.upper for mt in mats], (ns, d))
    c["lower"] = _stack([mt.lower for mt in mats], (ns, d))
    c["susp_axle"] = mats[0].suspension_axle
    c["lower_is_contact"] = mats[0].lower_is_contact
    c["body_dofs"] = mats[0].body_dofs
    for name in ("span_fraction", "mass", "stiffness", "damping"):
        c["tmd_" + name] = np.array(
            [[getattr(t, name) for t in s.tmds] for s in scenarios], dtype=float
        ).reshape(nb, m)
    c["gains"] = np.array([s.controller.gains() for s in scenarios]).reshape(-1, 4)
    c["tau"] = np.array([s.controller.lag for s in scenarios])
    j = np.arange(1, n + 1)
    ei = c["bridge_youngs_modulus"] * c["bridge_second_moment"]
    c["omega"] = (j[None, :] * np.pi / c["bridge_length"][:, None]) ** 2 * np.sqrt(
        ei / c["bridge_mass_per_length"]
    )[:, None]
    c["modal_mass"] = c["bridge_mass_per_length"] * c["bridge_length"] / 2.0
    c["modal_damping"] = _stack([s.bridge.modal_dampings for s in scenarios], (n,))
    # phi_j(x_k) for every TMD: (B, m, n)
    c["phi_t"] = np.sin(j[None, None, :] * np.pi * c["tmd_span_fraction"][:, :, None])
    fv = np.array([np.nan if s.solver.free_vibration is None else s.solver.free_vibration
                   for s in scenarios], dtype=float)
    c["free"] = np.where(np.isnan(fv), 2.0 * np.pi / c["omega"][:, 0], fv)
    c["dt"] = np.array([np.nan if s.solver.dt is None else s.solver.dt for s in scenarios],
                       dtype=float)
    c["steps_per_period"] = np.array([s.solver.steps_per_period for s in scenarios], dtype=float)
    c["n"] = np.array(n)
    c["convective"] = np.array(first.solver.convective)
    return c


def _vehicle_bounds(c: dict[str, np.ndarray], gains: np.ndarray, on_span: bool
                    ) -> tuple[np.ndarray, ...]:
    """Gershgorin row sums of the vehicle's contribution, mass-normalised:
    (deck kappa (B, n), deck gamma, vehicle kappa (B, d), vehicle gamma).

    The actuator's suspension gains add to its suspension (the contact element when
    there is no wheel), its body gains to the body point; on the span each contact
    couples every mode with |phi| <= 1 and the convective term acts like a stiffness
    c_a n pi v / L."""
    n = int(c["n"])
    nb, _na, d = c["kc"].shape[0], c["kc"].shape[1], c["mass"].shape[1]
    ks, cs, kb, cb = (g[:, None] for g in gains.T)
    upper, lower = c["upper"], c["lower"]
    sa, lic = c["susp_axle"], c["lower_is_contact"]
    kc = c["kc"].copy()
    cc = c["cc"].copy()
    kc[:, sa[lic]] += ks
    cc[:, sa[lic]] += cs
    kk = c["k_int"] + np.einsum("ba,bai,baj->bij", kc, c["contact"], c["contact"])
    cm = c["c_int"] + np.einsum("ba,bai,baj->bij", cc, c["contact"], c["contact"])
    g = upper - lower
    wheel = ~lic
    kk = kk + np.einsum("bs,bsi,bsj->bij", np.broadcast_to(ks, (nb, len(sa)))[:, wheel],
                        g[:, wheel], g[:, wheel])
    cm = cm + np.einsum("bs,bsi,bsj->bij", np.broadcast_to(cs, (nb, len(sa)))[:, wheel],
                        g[:, wheel], g[:, wheel])
    kk = kk + np.einsum("bs,bsi,bsj->bij", np.broadcast_to(kb, (nb, len(sa))), upper, upper)
    cm = cm + np.einsum("bs,bsi,bsj->bij", np.broadcast_to(cb, (nb, len(sa))), upper, upper)
    mass = c["mass"]
    root = np.sqrt(mass[:, :, None] * mass[:, None, :])
    veh_k = (np.abs(kk) / root).sum(axis=2)
    veh_c = (np.abs(cm) / root).sum(axis=2)
    deck_k = np.zeros((nb, n))
    deck_c = np.zeros((nb, n))
    if on_span:
        beta_v = n * np.pi / c["bridge_length"] * c["speed"]
        if not bool(c["convective"]):
            beta_v = 0.0 * beta_v
        nm = c["modal_mass"][:, None]
        keff = kc + cc * beta_v[:, None]  # (B, a)
        coupling = np.abs(c["contact"]) / np.sqrt(nm[:, :, None] * mass[:, None, :])  # (B, a, d)
        deck_k = deck_k + (n * keff / nm + keff * coupling.sum(axis=2)).sum(axis=1)[:, None]
        deck_c = deck_c + (n * cc / nm + cc * coupling.sum(axis=2)).sum(axis=1)[:, None]
        veh_k = veh_k + n * np.einsum("ba,bai->bi", keff, coupling)
        veh_c = veh_c + n * np.einsum("ba,bai->bi", cc, coupling)
    return deck_k, deck_c, veh_k.reshape(nb, d), veh_c.reshape(nb, d)


def _rates(c: dict[str, np.ndarray], on_span: bool, accuracy: bool = False,
           part: str = "all") -> np.ndarray:
    """Eigenvalue bound per scenario. With ``accuracy`` the tighter estimate
    max(sqrt(kappa), gamma) per row (|lambda| of one oscillator when its damping ratio is
    <= 0.5, within 2x otherwise) sets the step;
    the stability check uses gamma/2 + sqrt(gamma^2/4 + kappa), a strict upper bound.
    ``part`` = ``structure`` (deck modes and TMDs) or ``body`` (the vehicle and actuator
    lags) bounds one subsystem only: off the span the two are uncoupled."""
    n = int(c["n"])
    nm = c["modal_mass"][:, None]
    kappa = c["omega"] ** 2
    gamma = c["modal_damping"] / nm
    phi = np.abs(c["phi_t"])  # (B, m, n)
    mt, kt, ct = c["tmd_mass"], c["tmd_stiffness"], c["tmd_damping"]
    phi_sum = phi.sum(axis=2)  # (B, m)
    couple_t = 1.0 / np.sqrt(nm * mt)  # (B, m)
    kappa = kappa + np.einsum("bk,bkj->bj", kt * phi_sum / nm + kt * couple_t, phi)
    gamma = gamma + np.einsum("bk,bkj->bj", ct * phi_sum / nm + ct * couple_t, phi)
    rows_k = [kt / mt + kt * phi_sum * couple_t]
    rows_c = [ct / mt + ct * phi_sum * couple_t]
    rate = np.zeros(kappa.shape[0])
    if c["mass"].shape[1]:
        deck_k, deck_c, veh_k, veh_c = _vehicle_bounds(
            c, c["gains"], on_span)
        kappa = kappa + deck_k
        gamma = gamma + deck_c
        rows_k.append(veh_k)
        rows_c.append(veh_c)
        if len(c["susp_axle"]):
            tau = c["tau"]
            rate = np.where(tau > 0, 1.0 / np.where(tau > 0, tau, 1.0), 0.0)
    if part == "structure":
        rows_k, rows_c = rows_k[:1], rows_c[:1]
        rate = np.zeros(kappa.shape[0])
    elif part == "body":
        kappa, gamma = kappa[:, :0], gamma[:, :0]
        rows_k, rows_c = rows_k[1:], rows_c[1:]
    kap = np.concatenate([kappa, *rows_k], axis=1)
    gam = np.concatenate([gamma, *rows_c], axis=1)
    if kap.shape[1] == 0:
        return rate
    if accuracy:
        bound = np.maximum(np.sqrt(kap), gam)
    else:
        bound = gam / 2 + np.sqrt(gam**2 / 4 + kap)
    rate = np.maximum(rate, np.max(bound, axis=1))
    if on_span:
        rate = np.maximum(rate, n * np.pi * c["speed"] / c["bridge_length"])
    return rate


def _segments(c: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t0, duration, on) of the crossing's segments: the sorted entry (offset / v) and
    exit ((offset + L) / v) times of every axle; (B, G), (B, G), (B, G, a)."""
    v = c["speed"][:, None]
    entry = c["offset"] / v
    exit_ = (c["offset"] + c["bridge_length"][:, None]) / v
    events = np.sort(np.concatenate([entry, exit_], axis=1), axis=1)
    t0, t1 = events[:, :-1], events[:, 1:]
    span = events[:, -1:]
    duration = np.where(t1 - t0 > EVENT_TOLERANCE * span, t1 - t0, 0.0)
    middle = 0.5 * (t0 + t1)
    on = (entry[:, None, :] <= middle[:, :, None]) & (middle[:, :, None] < exit_[:, None, :])
    return t0, duration, on


def _step_count(duration: np.ndarray, dt_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    steps = np.where(duration > 0, np.maximum(1, np.ceil(duration / dt_max - 1e-9)), 0)
    steps = steps.astype(np.int64)
    return np.where(steps > 0, duration / np.maximum(steps, 1), 0.0), steps


def choose_steps(scenarios: Sequence[Scenario], columns: dict | None = None,
                 stability: bool = True) -> Steps:
    """Step sizes: the accuracy target, or the explicit dt checked for stability.

    Parameters
    ----------
    scenarios : scenarios sharing one structure
    columns : their assembled columns, if already built
    stability : refuse (ConfigError) an explicit ``solver.dt`` above RK4's stability
        bound; False for scenarios the exact moving-force solver runs (exact at any step),
        whose RK4 step estimate only bounds the work (:mod:`vbi.limits`)
    """
    c = _columns(scenarios) if columns is None else columns
    explicit = ~np.isnan(c["dt"])
    has_vehicle = c["mass"].shape[1] > 0
    for phase, on in (("crossing", True), ("free", False)) if stability else ():
        rate = _rates(c, on)
        bad = explicit & (c["dt"] * rate > STABILITY_LIMIT)
        if bad.any():
            i = int(np.argmax(bad))
            raise ConfigError(
                "solver.dt", float(c["dt"][i]),
                f"unstable during the {phase}: the fastest rate is {rate[i]:.4g} rad/s, "
                f"so RK4 needs dt <= {STABILITY_LIMIT / rate[i]:.4g} s",
            )
    # a road profile's fastest excitation joins the accuracy rates on the span and in the
    # vehicle's sub-steps off it (docs/roughness.md, cost)
    road_rate = c["road_rate"]
    dt_on = np.where(explicit, c["dt"], 2.0 * np.pi / (c["steps_per_period"] * np.maximum(
        _rates(c, True, True), road_rate)))
    t0, duration, on = _segments(c)
    seg_dt, seg_n = _step_count(duration, dt_on[:, None])
    # off the span the vehicle rides on the rigid road, uncoupled from the deck: the
    # deck and TMDs take the free step, the vehicle sub-steps it
    part = "structure" if has_vehicle else "all"
    dt_max = np.where(explicit, c["dt"], 2.0 * np.pi / (c["steps_per_period"] * _rates(c, False, True, part)))
    dt_free, n_free = _step_count(c["free"], dt_max)
    if has_vehicle:
        dt_body = 2.0 * np.pi / (c["steps_per_period"] * np.maximum(
            _rates(c, False, True, "body"), road_rate))
        n_sub = np.maximum(1, np.ceil(dt_free / dt_body - 1e-9)).astype(np.int64)
        n_sub = np.where(explicit, 1, n_sub)
        dt_approach, n_approach = _approach_steps(scenarios, dt_body)
    else:
        n_sub = np.ones(len(dt_free), dtype=np.int64)
        dt_approach, n_approach = np.zeros(len(dt_free)), np.zeros(len(dt_free), np.int64)
    return Steps(np.ascontiguousarray(t0), seg_dt, seg_n, np.ascontiguousarray(on), dt_free,
                 n_free, n_sub, dt_approach, n_approach)


def approach_ridden(scenario: Scenario) -> float:
    """Road the RK4 kernel rides before the entry [m]: ``road.approach`` for an active
    controller on a rough road, else 0 (see :func:`_approach_steps`).

    Parameters
    ----------
    scenario : the scenario
    """
    if scenario.road.kind == "smooth" or not scenario.controller.active:
        return 0.0
    return float(scenario.road.approach)


def _approach_steps(scenarios: Sequence[Scenario],
                    dt_body: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The vehicle's RK4 sub-steps over ``road.approach`` (step [s], count) for an active
    controller on a rough road, at most ``dt_body`` [s]; none otherwise. A passive vehicle
    starts at the entry from its exact stationary state (vbi.engine.ride), which is where
    riding any approach from it leads; an active one starts there too, but only the
    approach lets it settle into its own response before the span (docs/roughness.md)."""
    ride = np.array([approach_ridden(s) / s.vehicle.speed for s in scenarios])
    count = np.where(ride > 0.0, np.ceil(ride / dt_body - 1e-9), 0).astype(np.int64)
    return np.where(count > 0, ride / np.maximum(count, 1), 0.0), count


#: kernel.Car fields that are one per structure or per batch (the road tables end to end),
#: not one row per scenario
_SHARED_CAR = ("susp_axle", "lower_is_contact", "body_dofs", "road_values", "road_slopes")


@dataclass(frozen=True)
class Assembled:
    """Kernel inputs for one batch."""

    layout: kernel.Layout
    deck: kernel.Deck
    car: kernel.Car
    control: kernel.Control
    convective: bool
    mid: int  # the output point at mid-span
    points: np.ndarray  # (P,) span fractions of the output points (the asked ones first)
    steps: Steps
    columns: dict[str, np.ndarray]

    @property
    def n(self) -> int:
        return self.layout.n

    @property
    def m(self) -> int:
        return self.layout.m

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        """The per-scenario Deck and Car arrays by field name, and ``phi_mid`` (B, n)."""
        out = {**self.deck._asdict(),
               **{k: v for k, v in self.car._asdict().items() if k not in _SHARED_CAR}}
        out["phi_mid"] = self.deck.phi_pts[:, self.mid]
        return out

    def take(self, rows: np.ndarray) -> Assembled:
        """The batch of this batch's scenarios ``rows`` (B',), repeats allowed: each
        per-scenario array indexed, the shared ones (:attr:`arrays`) kept; what
        :func:`assemble` builds from those scenarios, since each scenario's arrays are its
        own (a batch of many seeds a speed assembles its distinct smooth runs once).

        Parameters
        ----------
        rows : int indices into this batch
        """
        car = {k: v[rows] for k, v in self.car._asdict().items() if k not in _SHARED_CAR}
        columns = {k: v if k in _SHARED_CAR or k in ("n", "convective") else v[rows]
                   for k, v in self.columns.items()}
        return replace(self, deck=kernel.Deck(*(a[rows] for a in self.deck)),
                       car=self.car._replace(**car),
                       control=self.control._replace(params=self.control.params[rows]),
                       steps=Steps(**{f.name: getattr(self.steps, f.name)[rows]
                                      for f in fields(Steps)}),
                       columns=columns)


def output_points(points: Sequence[float]) -> tuple[np.ndarray, int]:
    """The asked span fractions, with mid-span appended if missing, and its index."""
    pts = [float(p) for p in points]
    if 0.5 not in pts:
        pts.append(0.5)
    return np.array(pts), pts.index(0.5)


def assemble(scenarios: Sequence[Scenario], points: Sequence[float] = (0.5,)) -> Assembled:
    """Flatten a batch of scenarios sharing one structure into kernel arrays."""
    if not scenarios:
        raise ValueError("assemble: empty batch")
    first = scenarios[0]
    structure = first.structure()
    for s in scenarios[1:]:
        if s.structure() != structure:
            raise ValueError(
                f"scenarios of one batch must share (n_modes, n_tmds, vehicle structure, "
                f"convective, controller): {s.structure()} != {structure}"
            )
    c = _columns(scenarios)
    n, m = first.bridge.n_modes, len(first.tmds)
    nb = len(scenarios)
    pts, mid = output_points(points)
    j = np.arange(1, n + 1)
    nm = c["modal_mass"]
    def f(v):
        # always writable: a broadcast view that is already contiguous (one mode, or one
        # scenario) would otherwise reach the kernel read-only, and numba compiles one
        # specialisation per array type (four compiles of the kernel instead of one)
        return np.require(v, dtype=float, requirements=["C", "W"])
    deck = kernel.Deck(
        inv_n=f(np.broadcast_to((1.0 / nm)[:, None], (nb, n))),
        cm=f(c["modal_damping"]),
        km=f(nm[:, None] * c["omega"] ** 2),
        beta=f(np.pi / c["bridge_length"]),
        phi_pts=f(np.broadcast_to(np.sin(j[None, :] * np.pi * pts[:, None]), (nb, len(pts), n))),
        phi_t=f(c["phi_t"]),
        mt=f(np.where(c["tmd_mass"] > 0, c["tmd_mass"], 1.0) if m else np.ones((nb, 0))),
        kt=f(c["tmd_stiffness"]),
        ct=f(c["tmd_damping"]),
    )
    car = kernel.Car(
        speed=f(c["speed"]), inv_mass=f(1.0 / c["mass"]), k_int=f(c["k_int"]),
        c_int=f(c["c_int"]), kc=f(c["kc"]), cc=f(c["cc"]), contact=f(c["contact"]),
        load=f(c["load"]), offset=f(c["offset"]), upper=f(c["upper"]), lower=f(c["lower"]),
        susp_axle=np.ascontiguousarray(c["susp_axle"], dtype=np.int64),
        lower_is_contact=np.ascontiguousarray(c["lower_is_contact"], dtype=np.bool_),
        body_dofs=np.ascontiguousarray(c["body_dofs"], dtype=np.int64).reshape(-1, 2),
        **_road_inputs(scenarios),
    )
    table = first.controller.lookup_table()
    control = kernel.Control(code(first.controller.kind),
                             f(np.array([s.controller.parameter_row() for s in scenarios])
                               .reshape(nb, kernel.N_CTRL)),
                             _read_only(_EMPTY_TABLE if table is None else table))
    lay = kernel.layout(n, m, c["mass"].shape[1], first.vehicle.n_axles,
                        len(c["susp_axle"]), len(pts), len(first.vehicle.bodies))
    return Assembled(lay, deck, car, control, first.solver.convective, mid, pts,
                     choose_steps(scenarios, c), c)


def _road_inputs(scenarios: Sequence[Scenario]) -> dict[str, np.ndarray]:
    """The road fields of kernel.Car: each scenario's table row, the batch's tables, and
    the vehicle's initial state, its passive stationary state on the road with the first
    axle at the entry, or at the start of the approach an active vehicle rides
    (vbi.engine.ride; zero on a smooth road)."""
    rows, values, slopes = road_tables([s.road for s in scenarios])
    # where the kernel's run starts: the approach's start
    start = stationary_starts(scenarios, [-approach_ridden(s) for s in scenarios])
    return {"road": rows, "start": start, "road_values": values, "road_slopes": slopes}


def stationary_starts(scenarios: Sequence[Scenario], x_first: Sequence[float]) -> np.ndarray:
    """Each scenario's passive stationary state on its road (B, 2D) with the first axle at
    ``x_first`` [m] (vbi.engine.ride.stationary_states; zero on a smooth road).

    Parameters
    ----------
    scenarios : the batch
    x_first : the first axle's position per scenario [m]
    """
    if all(s.road.kind == "smooth" for s in scenarios):  # no components to sum
        return np.zeros((len(scenarios), 2 * scenarios[0].vehicle.matrices.n_dofs))
    return stationary_states([s.vehicle.matrices for s in scenarios],
                             [s.vehicle.offsets for s in scenarios],
                             [s.road for s in scenarios],
                             [s.vehicle.speed for s in scenarios], x_first)


def _read_only(table: np.ndarray) -> np.ndarray:
    table = np.ascontiguousarray(table, dtype=float)
    if table.flags.writeable:
        table = table.copy()
        table.flags.writeable = False
    return table


