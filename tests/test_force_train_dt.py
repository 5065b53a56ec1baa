"""An explicit ``solver.dt`` meets RK4's stability bound only where RK4 runs (issue 9):
the exact moving-force solver is exact at any step, so ``vbi.limits`` and the sweep's plan
no longer refuse a force train's step that RK4 could not take; a sprung vehicle's still is.

HSLM-A1 on the 20 m railway deck (3 modes, f_3 = 44.7 Hz): dt = 0.02 s is above RK4's bound
(rho dt > 2.5, rho >= omega_3 = 281 rad/s) but above the solver's own output step too, so
it does not bind: the results equal those without ``solver.dt`` exactly. The quarter car
on the same deck with the same dt is still refused, naming ``solver.dt``.
"""

from __future__ import annotations

import numpy as np
import pytest

import vbi
from vbi import limits
from vbi.config import scenario_from_config
from vbi.defaults import option
from vbi.errors import ConfigError
from vbi.sweep import build_plan
from vbi.sweep.plan import file_option_loader

RAIL = {"length": 20.0, "youngs_modulus": 2.4e10, "second_moment": 1.0,
        "mass_per_length": 15000.0, "damping": None, "damping_ratio": 0.01, "n_modes": 3}
DT = 0.02  # [s]
TRAIN = {**option("vehicle", "hslm_a1"), "speed": 80.0}


def test_the_step_is_above_rk4s_bound():
    omega_3 = (3 * np.pi / 20.0) ** 2 * np.sqrt(2.4e10 / 15000.0)
    assert omega_3 * DT > 2.5


def test_a_force_train_takes_an_explicit_step_rk4_could_not():
    free = vbi.simulate({"bridge": RAIL, "vehicle": TRAIN})
    fixed = vbi.simulate({"bridge": RAIL, "vehicle": TRAIN, "solver": {"dt": DT}})
    for name in ("midspan_disp_max", "midspan_acc_max", "deck_acc_max", "final_state"):
        if name in free:
            np.testing.assert_array_equal(fixed[name].values, free[name].values)
    work = limits.estimate([scenario_from_config({"bridge": RAIL, "vehicle": TRAIN,
                                                  "solver": {"dt": DT}})])
    assert np.isfinite(work.steps).all()


def test_a_sweep_plans_it_too(tmp_path):
    config = {"bridge": RAIL, "solver": {"dt": DT},
              "sweep": {"axes": {"vehicle": {"option": ["hslm_a1", "hslm_a2"],
                                             "speed": [60.0, 90.0]}}, "progress": False},
              "store": {"path": str(tmp_path / "x.zarr")}}
    assert build_plan(config, file_option_loader()).grid.explicit_dt


def test_the_rk4_kernel_still_refuses_it():
    with pytest.raises(ConfigError) as err:
        vbi.simulate({"bridge": RAIL, "vehicle": {"speed": 80.0}, "solver": {"dt": DT}})
    assert err.value.key == "solver.dt"
    assert "unstable" in str(err.value)
