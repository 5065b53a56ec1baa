"""The HSLM-A library conf/vehicle/hslm_a1.yaml ... hslm_a10.yaml (EN 1991-2 Annex E).

Validates each file against an independent construction from Table E.1 (N, D, d, P)
written here from the gaps of Figure E.1 (power car 3 m / 11 m / 3 m, 3.525 m to the end
coach, the end coach's bogie of spacing d, then shared bogies every D, mirrored at the
rear): the schema (model, speed, axles), axle count 2 N + 14, total load (2 N + 14) P, every
load P, the power-car and end-coach offsets, the regular spacing D of the N + 1 shared
bogies, front-back symmetry.
"""

from pathlib import Path

import numpy as np
import pytest
import yaml

CONF = Path(__file__).resolve().parents[1] / "vbi" / "conf" / "vehicle"
# EN 1991-2:2003 Table E.1: train: (N, D [m], d [m], P [kN])
TABLE_E1 = {
    1: (18, 18, 2.0, 170), 2: (17, 19, 3.5, 200), 3: (16, 20, 2.0, 180), 4: (15, 21, 3.0, 190),
    5: (14, 22, 2.0, 170), 6: (13, 23, 2.0, 180), 7: (13, 24, 2.0, 190), 8: (12, 25, 2.5, 190),
    9: (11, 26, 2.0, 210), 10: (11, 27, 2.0, 210),
}
GAP = 3.525  # last power-car axle to the first end-coach axle [m]


def gaps(n, coach, spacing):
    """Axle-to-axle distances of the whole train, front to back."""
    # end-coach bogie to the first shared bogie: its centre sits D + GAP/2 behind the
    # last power-car axle (Figure E.1)
    into_shared = coach + GAP / 2 - GAP - spacing - spacing / 2
    front = [3.0, 11.0, 3.0, GAP, spacing, into_shared]
    shared = [spacing, coach - spacing] * n + [spacing]
    return front + shared + front[::-1]


def load(k):
    return yaml.safe_load((CONF / f"hslm_a{k}.yaml").read_text())


@pytest.mark.parametrize("k", sorted(TABLE_E1))
def test_hslm_file_matches_table_e1(k):
    n, coach, spacing, p_kn = TABLE_E1[k]
    cfg = load(k)
    assert set(cfg) == {"model", "speed", "axles"}
    assert cfg["model"] == f"hslm_a{k}"
    assert cfg["speed"] > 0
    offsets = np.array([a["offset"] for a in cfg["axles"]])
    loads = np.array([a["load"] for a in cfg["axles"]])
    assert all(set(a) == {"offset", "load"} for a in cfg["axles"])
    assert offsets.size == 2 * n + 14
    np.testing.assert_array_equal(loads, p_kn * 1e3)
    assert loads.sum() == pytest.approx((2 * n + 14) * p_kn * 1e3, rel=1e-12)
    expect = np.concatenate([[0.0], np.cumsum(gaps(n, coach, spacing))])
    np.testing.assert_allclose(offsets, expect, rtol=0, atol=1e-9)
    # power cars and end coaches, front and rear
    np.testing.assert_allclose(offsets[:4], [0.0, 3.0, 14.0, 17.0], atol=1e-12)
    np.testing.assert_allclose(offsets[4:6], [17.0 + GAP, 17.0 + GAP + spacing], atol=1e-12)
    np.testing.assert_allclose(offsets[-1] - offsets[::-1], offsets, atol=1e-9)
    # N + 1 shared bogies of axle spacing d whose centres are D apart
    shared = offsets[6:-6].reshape(-1, 2)
    assert shared.shape[0] == n + 1
    np.testing.assert_allclose(shared[:, 1] - shared[:, 0], spacing, atol=1e-9)
    np.testing.assert_allclose(np.diff(shared.mean(axis=1)), coach, atol=1e-9)
    assert shared[0].mean() == pytest.approx(17.0 + coach + GAP / 2, abs=1e-9)
    assert np.all(np.diff(offsets) > 0)


def test_library_is_complete():
    assert sorted(p.name for p in CONF.glob("hslm_a*.yaml")) == sorted(
        f"hslm_a{k}.yaml" for k in TABLE_E1)
