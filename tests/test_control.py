"""Actuator force laws in the engine: passive / skyhook / PD / fuzzy, on either feedback
signal, with saturation and first-order lag. Validates: the kernel's fuzzy table lookup
against FuzzySurface.evaluate, NaN inputs included (NaN out, where int(NaN) used to index
outside the table: a diverged fuzzy scenario crashed its process); a law's command at one
point (the plain-float path the reference right-hand sides take at every step) equals its
command over arrays bit for bit,
clipped and saturated inputs included; force_limit 0 == passive; across 10-200 m/s (20 speeds)
every law stays finite, within its force limit, leaves the deck within 1e-3 of passive
(measured <= 7e-4), acts in its own direction (a law on the body lowers the body's peak
displacement, a law on the suspension its peak stroke, at every speed; a sign error
fails this) and decays at least as fast as the passive suspension; bad controller input
named by key and value. The accuracy of each law's integration against the reference
over the speed range is tests/test_control_accuracy.py."""

import subprocess
import sys

import numpy as np
import pytest

import vbi
from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.control.fuzzy import FuzzyMembership, tabulate
from vbi.engine import kernel, run_batch
from vbi.errors import ConfigError

CONTROLLERS = {
    "skyhook": {"kind": "skyhook"},
    "pd_suspension": {"kind": "pd", "signal": "suspension"},
    "pd_body": {"kind": "pd", "signal": "body", "time_constant": 0.05},
    "fuzzy_suspension": {"kind": "fuzzy", "signal": "suspension"},
    "fuzzy_body": {"kind": "fuzzy", "signal": "body"},
    "fuzzy_lag_saturated": {"kind": "fuzzy", "signal": "body", "force_limit": 100.0,
                            "time_constant": 0.02},
}


def _cfg(controller, speed=90.0, tmd=True):
    return {"controller": controller, "vehicle": {"speed": speed},
            "tmd": {"devices": PAPER_TMD_DEVICES if tmd else []}}


def test_kernel_lookup_equals_surface_evaluate():
    surface = tabulate(FuzzyMembership())
    rng = np.random.default_rng(7)
    pts = rng.uniform(-1.2, 1.2, size=(2000, 2))  # includes clipped inputs
    want = surface.evaluate(pts[:, 0], pts[:, 1])
    got = np.array([kernel.surface_lookup(surface.table, e, de) for e, de in pts])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_nan_inputs_give_nan_in_the_kernel_and_the_surface():
    surface = tabulate(FuzzyMembership())
    e = np.array([0.3, np.nan, -0.4, np.nan, 2.0])
    de = np.array([np.nan, 0.1, -0.7, np.nan, -0.2])
    got = surface.evaluate(e, de)
    assert np.isnan(got[[0, 1, 3]]).all()
    finite = surface.evaluate(e[[2, 4]], de[[2, 4]])
    assert np.isfinite(finite).all() and np.array_equal(got[[2, 4]], finite)
    assert np.isnan(surface.evaluate(np.float64(np.nan), np.float64(0.2)))
    for point in zip(e, de, strict=True):
        want = surface.evaluate(*point)
        looked = kernel.surface_lookup(surface.table, *point)
        assert np.isnan(looked) == np.isnan(want)
        if not np.isnan(want):
            assert abs(looked - want) <= 1e-12


def test_a_diverged_fuzzy_scenario_reads_nan_and_its_process_survives():
    # a body of 1e308 kg overflows the state to NaN; the fuzzy lookup then took int(NaN)
    # as its cell and the process died of a segmentation fault (rc -11)
    code = ("import warnings, vbi; warnings.simplefilter('ignore'); "
            "ds = vbi.simulate({'controller': {'kind': 'fuzzy'}, "
            "'vehicle': {'mass': 1.0e308, 'speed': 60.0}, 'solver': {'free_vibration': 0.1}}); "
            "print(float(ds['body_acc_max']), float(ds['midspan_disp_max']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == ["nan", "nan"]


@pytest.mark.parametrize("limit", [None, 0.0])
@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_command_at_one_point_equals_the_array_command(name, limit):
    extra = {} if limit is None else {"force_limit": limit}
    law = scenario_from_config(_cfg({**CONTROLLERS[name], **extra})).controller
    rng = np.random.default_rng(11)
    # (r, rd, y, yd) about the paper's 90 m/s magnitudes (docs/control.md), then far
    # outside the universes (clipped, saturated) and zeros
    points = rng.normal(size=(4, 3000)) * np.array([[5e-3], [3e-2], [5e-3], [3e-2]])
    points[:, 1000:2000] *= 50.0
    points[:, :5] = 0.0
    want = law.command(*points)
    got = np.array([law.command(*(np.float64(v) for v in column)) for column in points.T])
    assert np.array_equal(got, want)
    assert np.array_equal(np.signbit(got), np.signbit(want))
    assert np.abs(got).max() <= law.force_limit
    assert type(law.command(*points[:, 7].tolist())) is type(got[7]) is np.float64


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_zero_force_limit_equals_passive(name):
    passive = vbi.simulate(_cfg({"kind": "passive"}))
    limited = vbi.simulate(_cfg({**CONTROLLERS[name], "force_limit": 0.0}))
    for var in ("midspan_disp_max", "body_disp_max", "body_acc_max", "suspension_stroke_max"):
        assert float(limited[var]) == float(passive[var]), var
    assert float(limited["actuator_force_max"]) == 0.0


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_stable_and_bounded_across_speeds(name):
    speeds = np.linspace(10.0, 200.0, 20)
    active = run_batch([scenario_from_config(_cfg(CONTROLLERS[name], v)) for v in speeds])
    passive = run_batch([scenario_from_config(_cfg({"kind": "passive"}, v)) for v in speeds])
    assert active.ok.all()
    limit = scenario_from_config(_cfg(CONTROLLERS[name])).controller.force_limit
    assert np.all(active.peaks["actuator_force_max"] <= limit * (1 + 1e-12))
    # a 1-2 kN actuator on a 2,000 t deck: the mid-span peak stays the passive one's
    np.testing.assert_allclose(active.peaks["midspan_disp_max"], passive.peaks["midspan_disp_max"],
                               rtol=1e-3)
    # each law acts in its own direction at every speed (measured: ratios <= 0.997 for
    # skyhook's body displacement, <= 0.95 for the suspension laws' stroke)
    controller = scenario_from_config(_cfg(CONTROLLERS[name])).controller
    on_body = controller.kind == "skyhook" or controller.signal == "body"
    var = "body_disp_max" if on_body else "suspension_stroke_max"
    assert np.all(active.peaks[var] < passive.peaks[var]), var
    # and the run decays at least as fast as with the passive suspension (final |y| over
    # the peak: passive <= 0.057, active <= 0.024)
    ratio = np.abs(active.final_state[:, 4]) / active.peaks["body_disp_max"]
    passive_ratio = np.abs(passive.final_state[:, 4]) / passive.peaks["body_disp_max"]
    assert ratio.max() <= passive_ratio.max()


def test_body_signal_fuzzy_reduces_body_motion():
    """Measured, not assumed: skyhook-like feedback on the body lowers its peaks at 90 m/s."""
    p = vbi.simulate(_cfg({"kind": "passive"}))
    f = vbi.simulate(_cfg({"kind": "fuzzy", "signal": "body"}))
    assert float(f["body_disp_max"]) < 0.6 * float(p["body_disp_max"])
    assert float(f["body_acc_max"]) < float(p["body_acc_max"])


BAD = [
    ({"kind": "fuzy"}, "controller.kind", "fuzy"),
    ({"kind": "fuzzy", "signal": "wheel"}, "controller.signal", "wheel"),
    ({"kind": "pd", "signal": "both"}, "controller.signal", "both"),
    ({"kind": "pd", "kp": -1.0}, "controller.kp", "-1.0"),
    ({"kind": "pd", "kd": -2.0}, "controller.kd", "-2.0"),
    ({"kind": "skyhook", "sky_damping": -1.0}, "controller.sky_damping", "-1.0"),
    ({"kind": "skyhook", "force_limit": -5.0}, "controller.force_limit", "-5.0"),
    ({"kind": "fuzzy", "time_constant": -0.1}, "controller.time_constant", "-0.1"),
    ({"kind": "fuzzy", "error_scale": 0.0}, "controller.error_scale", "0.0"),
    ({"kind": "fuzzy", "force_scale": -1.0}, "controller.force_scale", "-1.0"),
    ({"kind": "fuzzy", "membership": {"error": {"XNS": [0.5, -0.5, 0.0]}}},
     "controller.membership.error.XNS", "0.5"),
    ({"kind": "fuzzy", "membership": {"error": {"XNS": [-1.5, -0.5, 0.0]}}},
     "controller.membership.error.XNS", "-1.5"),
    ({"kind": "pd", "sky_damping": 1.0}, "controller.sky_damping", "1.0"),
]


@pytest.mark.parametrize(("controller", "key", "value"), BAD)
def test_bad_controller_input(controller, key, value):
    with pytest.raises(ConfigError) as err:
        vbi.simulate({"controller": controller})
    assert err.value.key == key
    assert key in str(err.value) and value in str(err.value)
