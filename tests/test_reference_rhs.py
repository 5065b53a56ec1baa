"""The reference path's right-hand side (vbi.engine.reference.reference_rhs) equals its
equations written out with the assembled matrices: M q'' = F - C(t) q' - K(t) q, with
K(t), C(t) from :func:`vbi.engine.reference.system_matrices` at the axles' positions, the
convective term c g (-v phi'(x) . eta), the static loads and, on a road, the contact
elements' (k r + c v r') g. reference_rhs applies each moving contact element as its
rank-one product (built once per piece, for speed); this test checks that rearrangement
at random states and times on every piece of the run: within 1e-12 of the largest
acceleration, for a coach (four wheelsets, ten dofs), a half car with TMDs on a rough
road and the paper's quarter car without the convective term.
"""

import numpy as np
import pytest

from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.defaults import option
from vbi.engine.reference import _pieces, _positions, reference_rhs, system_matrices
from vbi.engine.ride import road_under_axles

COACH = dict(option("vehicle", "coach"), speed=40.0)
SHORT = {"length": 25.0, "n_modes": 3}
HALF_CAR = {"model": "half_car_test", "speed": 30.0,
            "axles": [{"offset": 0.0, "suspension": {"stiffness": 1.0e6, "damping": 1.0e4},
                       "wheel": {"mass": 1000.0, "stiffness": 1.0e6, "damping": 1.0e4}},
                      {"offset": 4.0, "suspension": {"stiffness": 1.0e6, "damping": 1.0e4},
                       "wheel": {"mass": 1000.0, "stiffness": 1.0e6, "damping": 1.0e4}}],
            "bodies": [{"mass": 10000.0, "pitch_inertia": 20000.0, "position": 2.0,
                        "axles": [0, 1]}]}
CASES = {
    "coach": {"bridge": SHORT, "vehicle": COACH},
    "half_car_rough_tmd": {"bridge": SHORT, "vehicle": HALF_CAR,
                           "tmd": {"devices": PAPER_TMD_DEVICES[:1]},
                           "road": {"kind": "iso8608", "class": "C", "seed": 4,
                                    "band": [0.011, 0.5], "approach": 10.0}},
    "paper_no_convective": {"tmd": {"devices": PAPER_TMD_DEVICES},
                            "solver": {"convective": False}},
}


def written_out(s, t, state):
    """q'' of a passive vehicle from the assembled matrices at t."""
    br, ve = s.bridge, s.vehicle
    vm = ve.matrices
    n, d, m = br.n_modes, vm.n_dofs, len(s.tmds)
    dof = n + d + m
    q, qd = state[:dof], state[dof:2 * dof]
    xs = _positions(s, t)
    mass, stiff, damp = system_matrices(s, xs)
    force = np.zeros(dof)
    road = road_rate = np.zeros(ve.n_axles)
    if s.road.kind != "smooth":
        road, road_rate = road_under_axles(s.road, ve.speed, ve.offsets, ve.speed * t)
    for a in range(ve.n_axles):
        g = np.zeros(dof)
        g[n:n + d] = vm.contact[a]
        if np.isfinite(xs[a]):
            phi = br.mode_shapes(xs[a])
            g[:n] = -phi
            force[:n] -= vm.load[a] * phi
            if s.solver.convective:
                h = np.zeros(dof)
                h[:n] = -ve.speed * br.mode_numbers * np.pi / br.length * np.cos(
                    br.mode_numbers * np.pi * xs[a] / br.length)
                stiff = stiff + vm.contact_damping[a] * np.outer(g, h)
        force += (vm.contact_stiffness[a] * road[a] + vm.contact_damping[a] * road_rate[a]) * g
    return (force - damp @ qd - stiff @ q) / mass


@pytest.mark.parametrize("case", list(CASES))
def test_rhs_equals_the_matrices_written_out(case):
    s = scenario_from_config(CASES[case])
    dof = s.bridge.n_modes + s.vehicle.matrices.n_dofs + len(s.tmds)
    states = 2 * dof + len(s.vehicle.matrices.suspension_axle)
    rng = np.random.default_rng(7)
    pieces = _pieces(s)
    assert any(on for *_, on in pieces) and not pieces[-1][2]  # crossing, free phase
    for t0, t1, on in pieces:
        rhs, _ = reference_rhs(s, 0.5 * (t0 + t1) if on else None)
        for t in rng.uniform(t0, t1, size=4):
            state = rng.normal(scale=1e-3, size=states)
            got = rhs(t, state)
            np.testing.assert_array_equal(got[:dof], state[dof:2 * dof])
            want = written_out(s, t, state)
            scale = np.abs(want).max()
            assert np.abs(got[dof:2 * dof] - want).max() <= 1e-12 * scale, (case, t)
