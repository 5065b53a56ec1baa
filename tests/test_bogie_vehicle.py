"""A new kind of body, a body resting on bodies (a railway coach: car body on two bogies
through secondary suspensions), against closed forms and the DOP853 reference path.

- static axle loads: each of the symmetric coach's four axles carries a quarter of the
  car body, half a bogie and its wheelset (closed form, 1e-12), the sum is the weight;
- on a rigid road, with massless-limit bogies and wheelsets (1e-6 of the car body's
  mass), the car body's bounce frequency is that of the car body on two series springs
  per side: k = 1 / (1/k2 + 1/(2 k1) + 1/(2 kw)), f = sqrt(2 k / M) / 2 pi (1e-5);
- the library coach (`vehicle=coach`, 10 dofs) on a 25 m bridge at 2 speeds, compiled
  kernel against the reference path: displacement peaks within 1e-4, accelerations
  within 1e-3, every body's bounce and pitch (measured: 5e-5 at most);
- bad input: one line naming the key (a body on bodies without a suspension, on itself,
  on a body that rests on bodies, with axles too).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from vbi.config import scenario_from_config
from vbi.defaults import option
from vbi.engine import run_batch
from vbi.engine.reference import reference_solve
from vbi.errors import ConfigError
from vbi.vehicle import GRAVITY

COACH = option("vehicle", "coach")
SHORT_BRIDGE = {"length": 25.0, "youngs_modulus": 3.5e10, "second_moment": 1.3901,
                "mass_per_length": 18358.0, "damping": None, "damping_ratio": 0.03,
                "n_modes": 3}


def coach(speed: float = 60.0) -> dict:
    out = copy.deepcopy(COACH)
    out["speed"] = speed
    return out


def test_static_loads_are_a_quarter_of_the_car_body_half_a_bogie_and_a_wheelset():
    v = scenario_from_config({"vehicle": coach()}).vehicle
    per_axle = (44000.0 / 4 + 1700.0 / 2 + 1900.0) * GRAVITY
    np.testing.assert_allclose(v.loads, per_axle, rtol=1e-12)
    assert v.weight == pytest.approx((44000.0 + 2 * 1700.0 + 4 * 1900.0) * GRAVITY, rel=1e-12)
    assert v.matrices.n_dofs == 10


def test_car_body_bounce_on_series_springs():
    light = coach()
    for body in light["bodies"][1:]:
        body["mass"], body["pitch_inertia"] = 44e-3, 44e-3
    for axle in light["axles"]:
        axle["wheel"]["mass"] = 44e-3
    m = scenario_from_config({"vehicle": light}).vehicle.matrices
    kk, _ = m.rigid_road()
    omega = np.sqrt(np.linalg.eigvals(np.linalg.solve(np.diag(m.mass), kk)).real)
    k1, k2, kw = 7.0e5, 3.5e5, 2.0e9
    side = 1.0 / (1.0 / k2 + 1.0 / (2 * k1) + 1.0 / (2 * kw))
    want = np.sqrt(2 * side / 44000.0)
    assert np.min(np.abs(omega - want)) < 1e-5 * want


@pytest.fixture(scope="module")
def coach_runs():
    scenarios = [scenario_from_config({"bridge": SHORT_BRIDGE, "vehicle": coach(v)})
                 for v in (30.0, 70.0)]
    batch = run_batch(scenarios)
    # 20,000 samples/s: the wheelsets' 163 Hz content makes a coarser reference's sampled
    # acceleration peaks the larger error (5,000/s: 2e-3 low on a bogie's pitch)
    refs = [reference_solve(s, samples_per_second=20000) for s in scenarios]
    return batch, refs


@pytest.mark.parametrize(("name", "rtol"), [
    ("midspan_disp_max", 1e-4), ("body_disp_max", 1e-4), ("suspension_stroke_max", 1e-4),
    ("midspan_acc_max", 1e-3), ("body_acc_max", 1e-3)])
def test_coach_peaks_match_the_reference(coach_runs, name, rtol):
    batch, refs = coach_runs
    np.testing.assert_allclose(batch.peaks[name], [r.peaks[name] for r in refs], rtol=rtol)


def test_coach_body_peaks_match_the_reference(coach_runs):
    batch, refs = coach_runs
    got = batch.body_peaks  # (B, 3 bodies, bounce / bounce acc / pitch / pitch acc)
    want = np.array([r.peaks["body_peaks"] for r in refs])
    np.testing.assert_allclose(got[..., [0, 2]], want[..., [0, 2]], rtol=1e-4)
    np.testing.assert_allclose(got[..., [1, 3]], want[..., [1, 3]], rtol=1e-3)
    assert (got[:, 0, 2] > 0).all()  # the car body pitches


@pytest.mark.parametrize(("change", "key"), [
    (lambda c: c["bodies"][0].pop("suspension"), "vehicle.bodies[0].suspension"),
    (lambda c: c["bodies"][0].update(bodies=[0, 2]), "vehicle.bodies[0].bodies"),
    (lambda c: c["bodies"].append({"mass": 1.0, "bodies": [0], "suspension":
                                   {"stiffness": 1.0}}), "vehicle.bodies[3].bodies"),
    (lambda c: c["bodies"][0].update(axles=[0]), "vehicle.bodies[0].axles"),
    (lambda c: c["bodies"][0]["suspension"].update(stiffness=-1.0),
     "vehicle.bodies[0].suspension.stiffness"),
])
def test_bad_bodies_on_bodies_name_the_key(change, key):
    bad = coach()
    change(bad)
    with pytest.raises(ConfigError) as err:
        scenario_from_config({"vehicle": bad})
    assert err.value.key == key
