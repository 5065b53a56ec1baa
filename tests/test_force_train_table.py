"""The exact moving-force solver gives bit-identical results across the refactoring of
issue 14 (grouped kernel arguments, shorter functions): every output of a fixed set of
force-train scenarios equals, exactly (``==`` on the float64 values), the table written by
the solver of main at 24874fb before the change (tests/data/force_train_table.json); the
cases with TMDs, whose eigenbasis comes from LAPACK, to 1e-12 (its last bits depend on the
CPU: ``EIGEN_CASE``).

The set: HSLM-A1 and HSLM-A3 on the 20 m railway deck of docs/railway.md (3 modes,
zeta 1 %), three speeds (one at the A1 resonance f_1 D), without TMDs and with two TMDs
(one damped); every mode and the EN 1990 band; a 32-mode deck with the band; peaks at two
span points, TMD strokes, final states, output steps, and the history of one scenario.
Regenerate only when a change of results is intended and explained:
``python tests/test_force_train_table.py --write``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from vbi.defaults import option
from vbi.engine.moving_force import grouped_arguments, run_force_trains

TABLE = Path(__file__).parent / "data" / "force_train_table.json"
SPEEDS = (60.0, 89.4, 110.0)
TMDS = {
    "none": np.zeros((0, 4)),
    # (span fraction, mass [kg], stiffness [N/m], damping [N s/m])
    "two": np.array([[0.5, 6000.0, 5.6e6, 1.1e4], [0.3, 3000.0, 2.9e6, 0.0]]),
}


def _train(name: str) -> tuple[np.ndarray, np.ndarray]:
    axles = option("vehicle", name)["axles"]
    return (np.array([a["offset"] for a in axles], dtype=float),
            np.array([a["load"] for a in axles], dtype=float))


def cases() -> dict[str, dict]:
    """Case name -> keyword arguments of one ``run_force_trains`` batch (the speeds)."""
    out = {}
    for train in ("hslm_a1", "hslm_a3"):
        for tname, tmd in TMDS.items():
            for band in (None, "en1990"):
                out[f"{train}/{tname}/n3/{band}"] = _batch(train, tmd, 3, band)
    out["hslm_a1/none/n32/en1990"] = _batch("hslm_a1", TMDS["none"], 32, "en1990")
    return out


def _batch(train: str, tmd: np.ndarray, n: int, band: str | None) -> dict:
    offset, load = _train(train)
    nb, m = len(SPEEDS), tmd.shape[0]
    return dict(
        length=np.full(nb, 20.0), flexural_rigidity=np.full(nb, 2.4e10),
        mass_per_length=np.full(nb, 15000.0), damping_ratio=np.full((nb, n), 0.01),
        speed=np.array(SPEEDS), axle_offset=np.tile(offset, (nb, 1)),
        axle_load=np.tile(load, (nb, 1)),
        tmd_span_fraction=np.tile(tmd[:, 0], (nb, 1)).reshape(nb, m),
        tmd_mass=np.tile(tmd[:, 1], (nb, 1)).reshape(nb, m),
        tmd_stiffness=np.tile(tmd[:, 2], (nb, 1)).reshape(nb, m),
        tmd_damping=np.tile(tmd[:, 3], (nb, 1)).reshape(nb, m),
        points=np.array([0.5, 0.25]), free_vibration=np.full(nb, 0.2),
        max_frequency=band, samples_per_period=30.0)


def compute() -> dict[str, dict[str, list]]:
    """Every output of every case (floats as exact repr strings)."""
    table = {}
    for name, kwargs in cases().items():
        r = run_force_trains(**grouped_arguments(kwargs), histories=name == "hslm_a1/two/n3/None")
        row = {key: np.asarray(r[key], dtype=float).ravel().tolist()
               for key in ("deck_disp_max", "deck_acc_max", "tmd_stroke_max", "final_state",
                           "dt")}
        if "time" in r:
            for key in ("time", "deck_disp", "deck_acc", "tmd_disp", "contact_disp"):
                row[key] = np.asarray(r[key][1], dtype=float).ravel()[::50].tolist()
        table[name] = {k: [repr(x) for x in v] for k, v in row.items()}
    return table


@pytest.fixture(scope="module")
def table_now() -> dict[str, dict[str, list]]:
    return compute()


def test_stored_table_covers_every_case():
    stored = json.loads(TABLE.read_text())
    assert set(stored) == set(cases())
    assert "deck_disp" in stored["hslm_a1/two/n3/None"]


#: cases whose deck + TMDs take LAPACK's non-symmetric eigen-solver (numpy.linalg.eig):
#: its last bits follow the CPU's code path (1.8e-13 of an output's largest value between
#: two machines of this workplace, the table's and an AMD EPYC's), so they are held to
#: 1e-12 of it; the cases without TMDs stay exact
EIGEN_CASE = "/two/"
EIGEN_RTOL = 1e-12


def _differs(name: str, now: list[str], stored: list[str]) -> bool:
    if EIGEN_CASE not in name:
        return now != stored
    a, b = np.array(now, dtype=float), np.array(stored, dtype=float)
    scale = np.abs(b).max() if b.size else 0.0
    return a.shape != b.shape or bool(np.any(np.abs(a - b) > EIGEN_RTOL * scale))


def test_outputs_are_bit_identical_to_the_stored_table(table_now):
    stored = json.loads(TABLE.read_text())
    bad = [f"{name} {key}" for name, row in stored.items() for key, values in row.items()
           if _differs(name, table_now[name][key], values)]
    assert not bad, "differ from the stored table: " + ", ".join(bad[:20])


if __name__ == "__main__":
    if "--write" in sys.argv:
        TABLE.write_text(json.dumps(compute(), indent=0) + "\n")
        print(f"wrote {TABLE}")
