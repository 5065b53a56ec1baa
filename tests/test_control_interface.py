"""The controller interface (vbi.control.base.Controller): each law's numpy command is its
closed form (saturated, on the chosen signal), its gains sit on the signal it feeds back
and vanish with a zero force limit, its parameter row carries the shared columns, and a
scenario takes only registered laws."""

from __future__ import annotations

import numpy as np
import pytest

from vbi.control import LAWS, PD, Fuzzy, Passive, Skyhook, code
from vbi.control.base import ROW_LIMIT, ROW_SIGNAL, ROW_SIZE, ROW_TAU
from vbi.engine.scenario import Scenario
from vbi.errors import ConfigError

RNG = np.random.default_rng(14)
STATES = RNG.normal(scale=[4e-3, 3e-2, 4e-3, 3e-2], size=(200, 4))  # r [m], rd, y, yd [m/s]


@pytest.mark.parametrize("signal", ["suspension", "body"])
def test_pd_command_is_kp_e_plus_kd_de_saturated(signal):
    law = PD(kp=3.0e5, kd=4.0e4, signal=signal, force_limit=900.0)
    for r, rd, y, yd in STATES:
        e, de = (-r, -rd) if signal == "suspension" else (-y, -yd)
        assert law.command(r, rd, y, yd) == min(900.0, max(-900.0, 3.0e5 * e + 4.0e4 * de))


def test_skyhook_command_is_minus_c_sky_body_velocity_saturated():
    law = Skyhook(sky_damping=6.0e4, force_limit=1500.0)
    for r, rd, y, yd in STATES:
        assert law.command(r, rd, y, yd) == min(1500.0, max(-1500.0, -6.0e4 * yd))


@pytest.mark.parametrize("signal", ["suspension", "body"])
def test_fuzzy_command_is_the_scaled_surface(signal):
    law = Fuzzy(signal=signal)
    for r, rd, y, yd in STATES[:40]:
        e, de = (-r, -rd) if signal == "suspension" else (-y, -yd)
        assert law.command(r, rd, y, yd) == pytest.approx(float(law.force(e, de)), abs=1e-12)
        assert abs(law.command(r, rd, y, yd)) <= law.force_limit


def test_gains_sit_on_the_signal_and_vanish_without_force():
    assert PD(kp=1.0, kd=2.0).gains() == (1.0, 2.0, 0.0, 0.0)
    assert PD(kp=1.0, kd=2.0, signal="body").gains() == (0.0, 0.0, 1.0, 2.0)
    assert Skyhook(sky_damping=7.0).gains() == (0.0, 0.0, 0.0, 7.0)
    assert Passive().gains() == (0.0, 0.0, 0.0, 0.0)
    for law in (PD(force_limit=0.0), Skyhook(force_limit=0.0), Fuzzy(force_limit=0.0)):
        assert law.gains() == (0.0, 0.0, 0.0, 0.0) and law.lag == 0.0


def test_fuzzy_small_signal_gains_are_below_its_largest():
    kp0, kd0, _, _ = Fuzzy().gains("origin")
    kp, kd, _, _ = Fuzzy().gains("max")
    assert 0.0 < kp0 <= kp and 0.0 < kd0 <= kd


@pytest.mark.parametrize("kind", sorted(LAWS))
def test_parameter_rows_share_the_common_columns(kind):
    law = LAWS[kind]()
    row = law.parameter_row()
    assert row.shape == (ROW_SIZE,)
    if not law.active:
        assert not row.any()
        return
    assert row[ROW_LIMIT] == law.force_limit and row[ROW_TAU] == law.time_constant
    assert row[ROW_SIGNAL] == (0.0 if getattr(law, "signal", "suspension") == "suspension"
                               else 1.0)


def test_a_scenario_takes_only_registered_laws():
    with pytest.raises(ConfigError, match="controller"):
        Scenario(controller={"kind": "pd"})
    assert Scenario(controller=PD()).structure()[4] == ("pd",)
    assert code("passive") == 0
