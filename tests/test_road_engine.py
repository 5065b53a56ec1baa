"""The compiled engine rides the road (issue 10): run_batch on rough roads against closed
forms and the DOP853 reference path (vbi.engine.reference), and determinism.

- a quarter car on a stiff short bridge (10 m, 160 Hz) over a harmonic road: the body
  displacement peak equals the closed-form transmissibility of a base-excited 1-DOF
  oscillator (REFERENCES.md) at r = 0.5, 1, 2 within 0.5 %;
- a quarter car on the paper's bridge (2 modes) over an ISO 8608 class C road (band to
  1 cycle/m): peaks against the reference path, displacements within 1e-3, accelerations
  within 1e-2;
- same seed, same result: the peaks of every scenario are bit-identical whether it runs
  alone, in a batch with other seeds and speeds, or in another order;
- a rough road is not refused any more (``require_smooth`` is gone).

Skipped as a whole while the engine refuses road profiles (until the kernel rides them).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vbi.engine import run_batch
from vbi.engine.reference import reference_solve
from vbi.engine.scenario import Scenario, Solver
from vbi.errors import ConfigError
from vbi.model import Bridge
from vbi.road import ISO8608, Harmonic
from vbi.vehicle import Vehicle


def engine_rides_roads() -> bool:
    """False while run_batch refuses a road profile (require_smooth)."""
    s = Scenario(bridge=Bridge(n_modes=1), vehicle=Vehicle.quarter_car(speed=100.0),
                 road=Harmonic(approach=1.0), solver=Solver(free_vibration=0.0))
    try:
        run_batch([s])
    except ConfigError:
        return False
    return True


pytestmark = pytest.mark.skipif(not engine_rides_roads(),
                                reason="the engine does not ride road profiles yet")


def transmissibility(ratio: float, zeta: float) -> float:
    """Steady body amplitude / road amplitude of a base-excited 1-DOF oscillator."""
    two_zr = (2.0 * zeta * ratio) ** 2
    return math.sqrt((1.0 + two_zr) / ((1.0 - ratio**2) ** 2 + two_zr))


@pytest.mark.parametrize("ratio", [0.5, 1.0, 2.0])
def test_body_amplitude_is_the_transmissibility(ratio):
    car = Vehicle.quarter_car()
    omega_n = math.sqrt(car.stiffness / car.mass)
    zeta = car.damping / (2.0 * math.sqrt(car.stiffness * car.mass))
    wavelength, amplitude = 10.0, 0.005
    speed = ratio * omega_n * wavelength / (2.0 * math.pi)
    period = 2.0 * math.pi / (ratio * omega_n)
    s = Scenario(bridge=Bridge(length=10.0, second_moment=10.0, n_modes=1),
                 vehicle=Vehicle.quarter_car(speed=speed),
                 road=Harmonic(amplitude, wavelength, approach=5.0),
                 solver=Solver(free_vibration=1.05 * period))
    got = run_batch([s]).peaks["body_disp_max"][0] / amplitude
    assert got == pytest.approx(transmissibility(ratio, zeta), rel=5e-3)


def test_iso_road_peaks_match_the_reference():
    s = Scenario(bridge=Bridge(n_modes=2), vehicle=Vehicle.quarter_car(speed=40.0),
                 road=ISO8608("C", seed=2, band=(0.011, 1.0), approach=20.0),
                 solver=Solver(free_vibration=0.5))
    ref = reference_solve(s, samples_per_second=4000.0, rtol=1e-9, atol=1e-13).peaks
    got = run_batch([s]).peaks
    for name, rtol in (("midspan_disp_max", 1e-3), ("body_disp_max", 1e-3),
                       ("midspan_acc_max", 1e-2), ("body_acc_max", 1e-2)):
        assert got[name][0] == pytest.approx(ref[name], rel=rtol), name


def test_same_seed_same_peaks_in_any_batch():
    def scenario(speed, seed):
        return Scenario(bridge=Bridge(n_modes=2), vehicle=Vehicle.quarter_car(speed=speed),
                        road=ISO8608("C", seed=seed, approach=10.0),
                        solver=Solver(free_vibration=0.2))

    grid = [(speed, seed) for speed in (60.0, 90.0) for seed in (0, 1, 2)]
    together = run_batch([scenario(*g) for g in grid]).peaks
    backwards = run_batch([scenario(*g) for g in grid[::-1]]).peaks
    for i, g in enumerate(grid):
        alone = run_batch([scenario(*g)]).peaks
        for name in ("midspan_disp_max", "midspan_acc_max", "body_disp_max", "body_acc_max"):
            assert together[name][i] == alone[name][0]
            assert backwards[name][len(grid) - 1 - i] == alone[name][0]
    # another seed is another road
    assert together["body_acc_max"][0] != together["body_acc_max"][1]
    assert np.all(np.isfinite(together["body_acc_max"]))
