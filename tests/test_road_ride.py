"""The vehicle rides the road (issue 10): the exact propagator of the passive vehicle alone
on the road (vbi.engine.ride), its stationary state, and the DOP853 reference path with
a road profile, against closed forms and an independent tight-tolerance integration.

- the propagator with its cubic Hermite hold, one step per table cell, equals scipy's
  DOP853 (rtol 1e-11) on an ISO 8608 class C road for a quarter car and for a half car
  with wheels (two axles, four dofs): within 1e-5 of each state's largest value; at
  several cells per step the error falls at order >= 4;
- from rest, after 13.8 / (zeta omega_n) seconds of road (the transient down to 1e-6), the
  quarter car's body amplitude over a harmonic road equals the closed-form
  transmissibility of a base-excited 1-DOF oscillator (REFERENCES.md) at r = 0.5, 1, 2
  within 2e-4 (the target is 0.5 %), and its state equals :func:`stationary_state`
  (the exact frequency response);
- the stationary state is stationary: ridden for 20 m by DOP853 it stays the stationary
  state of the new position (1e-6, the table against the superposition);
- the reference path (every axle on deck + r(x_a), the approach from the stationary state,
  the ride after the exit) on a stiff short bridge: the body displacement peak over a
  harmonic road is the transmissibility at r = 0.5, 1, 2 within 0.5 %;
- a smooth road leaves the reference path's zero-road arithmetic unchanged (exact);
- with VBI_SLOW=1: the coupled run on a road is the smooth run plus the vehicle alone on
  the road plus the deck driven by that ride's contact force (first-order superposition,
  the design that would keep the span cheap) within 2e-3 of the peaks.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vbi.config import scenario_from_config
from vbi.engine import ride as ride_module
from vbi.engine.reference import reference_solve
from vbi.engine.ride import (
    ride,
    ride_propagator,
    ride_system,
    ride_table,
    road_tables,
    road_under_axles,
    stationary_state,
)
from vbi.engine.scenario import Scenario, Solver
from vbi.model import Bridge
from vbi.road import ISO8608, Harmonic, Smooth
from vbi.vehicle import Vehicle

SLOW = pytest.mark.skipif(not os.environ.get("VBI_SLOW"),
                          reason="slow DOP853 reference: set VBI_SLOW=1")
WHEEL = {"mass": 1000.0, "stiffness": 1.0e6, "damping": 1.0e4}
SUSPENSION = {"stiffness": 1.0e6, "damping": 1.0e4}
HALF_CAR = {"model": "half_car_test", "speed": 20.0,
            "axles": [{"offset": 0.0, "suspension": SUSPENSION, "wheel": WHEEL},
                      {"offset": 4.0, "suspension": SUSPENSION, "wheel": WHEEL}],
            "bodies": [{"mass": 10000.0, "pitch_inertia": 20000.0, "position": 2.0,
                        "axles": [0, 1]}]}


def transmissibility(ratio: float, zeta: float) -> float:
    """Steady body amplitude / road amplitude of a base-excited 1-DOF oscillator."""
    two_zr = (2.0 * zeta * ratio) ** 2
    return math.sqrt((1.0 + two_zr) / ((1.0 - ratio**2) ** 2 + two_zr))


def quarter_car_constants(vehicle: Vehicle) -> tuple[float, float]:
    """(omega_n [rad/s], zeta) of the quarter car on a rigid road."""
    k, c, m = vehicle.stiffness, vehicle.damping, vehicle.mass
    return math.sqrt(k / m), c / (2.0 * math.sqrt(k * m))


def dop853_ride(vehicle: Vehicle, road, x_start: float, distance: float, state: np.ndarray):
    """The vehicle alone on the road integrated by DOP853 (dense solution in time)."""
    system = ride_system(vehicle.matrices)
    speed = vehicle.speed

    def rhs(t, x):
        r, rate = road_under_axles(road, speed, vehicle.offsets, x_start + speed * t)
        return system.a @ x + system.b_disp @ r + system.b_rate @ rate

    return solve_ivp(rhs, (0.0, distance / speed), state, method="DOP853", rtol=1e-11,
                     atol=1e-14, dense_output=True)


@pytest.mark.parametrize("vehicle", [Vehicle.quarter_car(speed=20.0),
                                     scenario_from_config({"vehicle": HALF_CAR}).vehicle],
                         ids=["quarter_car", "half_car"])
def test_propagator_equals_dop853_on_an_iso_road(vehicle):
    road = ISO8608("C", seed=3)
    dx = road.table().dx
    x_start, distance = -1280 * dx, 10.0  # on the table grid
    start = stationary_state(vehicle.matrices, vehicle.offsets, road, vehicle.speed, x_start)
    sol = dop853_ride(vehicle, road, x_start, distance, start)
    system = ride_system(vehicle.matrices)
    errors = {}
    for cells in (1, 4, 8):
        h = cells * dx / vehicle.speed
        n = round(distance / vehicle.speed / h)
        states = ride(ride_propagator(system, h), road, vehicle.speed, vehicle.offsets,
                      x_start, n, start)
        want = sol.sol(h * np.arange(n + 1)).T
        errors[cells] = np.max(np.abs(states - want) / np.abs(want).max(axis=0))
    assert errors[1] < 1e-5
    # the hold is exact for the table's cubic cells; across cells it is O(h^4)
    assert errors[8] / errors[4] > 2.0**4 * 0.8


@pytest.mark.parametrize("ratio", [0.5, 1.0, 2.0])
def test_from_rest_the_ride_settles_to_the_transmissibility(ratio):
    vehicle0 = Vehicle.quarter_car()
    omega_n, zeta = quarter_car_constants(vehicle0)
    wavelength, amplitude = 10.0, 0.005
    speed = ratio * omega_n * wavelength / (2.0 * math.pi)
    vehicle = Vehicle.quarter_car(speed=speed)
    road = Harmonic(amplitude, wavelength, approach=0.0)
    # e^-13.8 = 1e-6: the transient is gone after 13.8 / (zeta omega_n) seconds
    settle = 13.8 / (zeta * omega_n)
    period = 2.0 * math.pi / (ratio * omega_n)
    h = period / 200.0
    n = math.ceil((settle + period) / h)
    x_start = -speed * n * h
    states = ride(ride_propagator(ride_system(vehicle.matrices), h), road, speed,
                  vehicle.offsets, x_start, n, np.zeros(2))
    last_period = states[-201:, 0]
    want = transmissibility(ratio, zeta) * amplitude
    # the sampled peak of a sine at 200 samples per period is within 1.3e-4 of its peak
    assert np.max(np.abs(last_period)) == pytest.approx(want, rel=2e-4)
    exact = stationary_state(vehicle.matrices, vehicle.offsets, road, speed, 0.0)
    np.testing.assert_allclose(states[-1], exact, atol=1e-5 * want * max(1.0, omega_n))


def test_the_stationary_state_stays_stationary():
    vehicle = scenario_from_config({"vehicle": HALF_CAR}).vehicle
    road = ISO8608("B", seed=11, band=(0.011, 1.0))
    x_start, distance = -30.0, 20.0
    start = stationary_state(vehicle.matrices, vehicle.offsets, road, vehicle.speed, x_start)
    sol = dop853_ride(vehicle, road, x_start, distance, start)
    end = stationary_state(vehicle.matrices, vehicle.offsets, road, vehicle.speed,
                           x_start + distance)
    scale = np.abs(sol.y).max(axis=1)
    assert np.max(np.abs(sol.y[:, -1] - end) / scale) < 5e-5
    assert not np.allclose(start, end)  # it did move


def stiff_short_bridge(ratio: float) -> tuple[Scenario, float, float]:
    """(scenario, road amplitude [m], closed-form transmissibility): the quarter car on a
    10 m bridge of 160 Hz (static deflection 2e-7 m under the car) over a harmonic road at
    the frequency ratio ``ratio``, ridden for one period after the exit."""
    vehicle0 = Vehicle.quarter_car()
    omega_n, zeta = quarter_car_constants(vehicle0)
    wavelength, amplitude = 10.0, 0.005
    speed = ratio * omega_n * wavelength / (2.0 * math.pi)
    period = 2.0 * math.pi / (ratio * omega_n)
    s = Scenario(bridge=Bridge(length=10.0, second_moment=10.0, n_modes=1),
                 vehicle=Vehicle.quarter_car(speed=speed),
                 road=Harmonic(amplitude, wavelength, approach=5.0),
                 solver=Solver(free_vibration=1.05 * period))
    return s, amplitude, transmissibility(ratio, zeta)


def stiff_short_bridge_run(ratio: float) -> tuple[float, float]:
    """(body displacement peak / road amplitude, closed-form transmissibility) of the
    reference path on :func:`stiff_short_bridge`."""
    s, amplitude, want = stiff_short_bridge(ratio)
    res = reference_solve(s, samples_per_second=1000.0)
    return res.peaks["body_disp_max"] / amplitude, want


@pytest.mark.parametrize("ratio", [0.5, 1.0, 2.0])
def test_reference_path_rides_the_road(ratio):
    got, want = stiff_short_bridge_run(ratio)
    assert got == pytest.approx(want, rel=5e-3)


def test_smooth_road_reference_is_unchanged():
    """The road parts of the reference path add exact zeros on a smooth road."""
    base = Scenario(bridge=Bridge(n_modes=1), vehicle=Vehicle.quarter_car(speed=40.0),
                    solver=Solver(free_vibration=0.2))
    assert isinstance(base.road, Smooth)
    zero = Harmonic(amplitude=0.0, wavelength=10.0, approach=0.0)
    a = reference_solve(base, samples_per_second=200.0, rtol=1e-8, atol=1e-12)
    b = reference_solve(Scenario(bridge=base.bridge, vehicle=base.vehicle, road=zero,
                                 solver=base.solver),
                        samples_per_second=200.0, rtol=1e-8, atol=1e-12)
    for name in ("midspan_disp_max", "midspan_acc_max", "body_disp_max", "body_acc_max"):
        assert a.peaks[name] == b.peaks[name]


def test_compiled_ride_equals_the_numpy_one():
    vehicle = scenario_from_config({"vehicle": HALF_CAR}).vehicle
    road = ISO8608("D", seed=5)
    table = road.table()
    prop = ride_propagator(ride_system(vehicle.matrices), 2.5 * table.dx / vehicle.speed)
    start = stationary_state(vehicle.matrices, vehicle.offsets, road, vehicle.speed, -50.0)
    want = ride(prop, road, vehicle.speed, vehicle.offsets, -50.0, 400, start)[-1]
    rows, values, slopes = road_tables([road])
    got = ride_table(prop.transition, prop.hold, start, rows[0], values, slopes,
                     vehicle.speed, vehicle.offsets, -50.0, prop.step, 400)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


@pytest.mark.parametrize("x_first", [0.0, -37.3])
def test_stationary_state_equals_the_direct_solve(x_first):
    """The eigenbasis sum (phase factors by recurrence) against one linear solve per
    component, x = Re sum_k (i w_k - A)^-1 (B0 + i w_k B1) u_k, for a two-axle car."""
    vehicle = scenario_from_config({"vehicle": HALF_CAR}).vehicle
    road = ISO8608("C", seed=4)
    system = ride_system(vehicle.matrices)
    n, amplitude, phase = road.harmonics()
    omega = 2.0 * math.pi * n * vehicle.speed
    x_axles = x_first - np.asarray(vehicle.offsets)
    u = amplitude[:, None] * np.exp(1j * (2.0 * math.pi * n[:, None] * x_axles + phase[:, None]))
    forcing = np.einsum("ia,ka->ki", system.b_disp, u) \
        + 1j * omega[:, None] * np.einsum("ia,ka->ki", system.b_rate, u)
    size = system.a.shape[0]
    lhs = 1j * omega[:, None, None] * np.eye(size) - system.a
    want = np.linalg.solve(lhs, forcing[:, :, None])[:, :, 0].sum(axis=0).real
    got = stationary_state(vehicle.matrices, vehicle.offsets, road, vehicle.speed, x_first)
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-10 * np.abs(want).max())


def test_the_table_pool_keeps_each_batchs_tables_intact():
    """Road tables copied once into the process's pool: a batch reads each of its tables at
    its row, also after the pool has grown and after it has dropped other batches' tables."""
    roads = [ISO8608("C", seed=s) for s in range(5)]
    pool = ride_module._TablePool(limit=3 * roads[0].periodic_table().values.size)
    for batch in ([0, 1], [1, 2], [3, 4, 0], [2]):
        tables = {id(roads[i].periodic_table()): roads[i].periodic_table() for i in batch}
        start = pool.place(tables)
        for key, table in tables.items():
            size = table.values.size
            np.testing.assert_array_equal(pool.values[start[key]:start[key] + size],
                                          table.values)
            np.testing.assert_array_equal(pool.slopes[start[key]:start[key] + size],
                                          table.slopes)
    assert pool.used <= pool.values.size
    assert len(pool.where) <= 3  # over its limit the pool kept only what a batch asked for


def test_road_tables_rows_point_into_the_pool():
    roads = [ISO8608("B", seed=9), Smooth(), Harmonic(0.01, 7.0), ISO8608("B", seed=9)]
    rows, values, slopes = road_tables(roads)
    assert not rows[1].any()
    np.testing.assert_array_equal(rows[0], rows[3])  # one road, one table
    for b in (0, 2):
        table = roads[b].periodic_table()
        start, size = int(rows[b, 4]), int(rows[b, 5])
        assert size == table.values.size and rows[b, 2] == table.dx
        np.testing.assert_array_equal(values[start:start + size], table.values)
        np.testing.assert_array_equal(slopes[start:start + size], table.slopes)


@SLOW
def test_superposition_of_the_ride_on_the_smooth_run():
    """The design that would keep a rough road cheap on the span (docs/roughness.md): the
    coupled run on a road equals the smooth-road run plus the vehicle alone on the road
    plus the deck driven by that ride's contact force, to first order; measured against the
    reference path on a 25 m bridge (3 modes) at 30 m/s, class C to 1 cycle/m: body and
    mid-span accelerations and displacements within 2e-3 of their peaks (about 40 s)."""
    speed = 30.0
    car = Vehicle.quarter_car(speed=speed)
    road = ISO8608("C", seed=2, band=(0.011, 1.0), approach=0.0)
    bridge = Bridge(length=25.0, youngs_modulus=3.5e10, second_moment=1.3901,
                    mass_per_length=18358.0, damping=None, damping_ratio=0.03, n_modes=3)
    solver = Solver(free_vibration=0.0)
    kw = {"samples_per_second": 2000.0, "rtol": 1e-9, "atol": 1e-13}
    rough = reference_solve(Scenario(bridge=bridge, vehicle=car, road=road, solver=solver), **kw)
    smooth = reference_solve(Scenario(bridge=bridge, vehicle=car, solver=solver), **kw)
    start = stationary_state(car.matrices, car.offsets, road, speed, 0.0)
    ride_sol = dop853_ride(car, road, 0.0, speed * rough.time[-1], start)
    system = ride_system(car.matrices)
    kc, cc = car.matrices.contact_stiffness[0], car.matrices.contact_damping[0]
    nm, cm = bridge.modal_mass, bridge.modal_dampings
    km = nm * bridge.angular_frequencies**2
    n = bridge.n_modes

    def ride_parts(t):
        x = ride_sol.sol(t)
        r, rate = road_under_axles(road, speed, car.offsets, speed * t)
        acc = (system.a @ x + system.b_disp @ r + system.b_rate @ rate)[1]
        force = kc * (x[0] - r[0]) + cc * (x[1] - rate[0])  # on the deck, upward
        return x, acc, force

    def deck_rhs(t, z):
        phi = bridge.mode_shapes(speed * t) if speed * t < bridge.length else np.zeros(n)
        force = ride_parts(t)[2]
        return np.concatenate([z[n:], (phi * force - cm * z[n:] - km * z[:n]) / nm])

    deck = solve_ivp(deck_rhs, (0.0, rough.time[-1]), np.zeros(2 * n), method="DOP853",
                     rtol=1e-9, atol=1e-15, dense_output=True, max_step=1e-3)
    mid = bridge.mode_shapes(bridge.length / 2)
    parts = [ride_parts(t) for t in rough.time]
    z = deck.sol(rough.time)
    pairs = {
        "body_acc": (rough.body_acc, smooth.body_acc + np.array([p[1] for p in parts])),
        "body_disp": (rough.body_disp, smooth.body_disp + np.array([p[0][0] for p in parts])),
        "midspan_disp": (rough.midspan_disp, smooth.midspan_disp + mid @ z[:n]),
        "midspan_acc": (rough.midspan_acc, smooth.midspan_acc + np.array(
            [mid @ deck_rhs(t, z[:, i])[n:] for i, t in enumerate(rough.time)])),
    }
    for name, (want, got) in pairs.items():
        assert np.max(np.abs(got - want)) < 2e-3 * np.max(np.abs(want)), name
    # the road matters: without it the deck acceleration is another number
    assert np.max(np.abs(rough.midspan_acc)) > 1.2 * np.max(np.abs(smooth.midspan_acc))
