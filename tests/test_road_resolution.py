"""The resolution of an ISO 8608 road's table (``road.points_per_wavelength``, vbi.road).

Validates:
- the table's size (:func:`vbi.road.iso_table_size`) is the smallest even 5-smooth number
  with at least the asked points per shortest wavelength (checked against a brute-force
  search), 46,656 points (dx = 0.0439 m) with the default band and 8 points;
- the size changes only the grid, not the road: the table's values are the harmonic sum
  (``road.harmonics()``) at its points within 1e-12 of the profile's standard deviation,
  and a table of twice the points holds the default table's values at every other point;
- the peaks converge with the resolution (between the 2nd and the 4th power of the cell):
  against a table of 32 points a wavelength, the quarter car's and the deck's acceleration peaks at the default 8 points
  are within 0.5 % (here 0.13 %; the worst over 80 scenarios 0.22 %, docs/roughness.md,
  Generation), the suspension stroke's within 0.1 %, the displacements' within 1e-6, and
  every error at 16 points is at most a third of the error at 8 (measured 0.07-0.21: 4th
  order would give a sixteenth, 2nd a quarter);
- a batch that mixes resolutions runs each as a batch of its own would (lanes: bit-identical
  peaks), and the key is a sweep axis that does not split batches;
- 8 and 8.0 are one resolution (one resolved config, one store fingerprint), the yaml's
  defaults are vbi.road's, and an older rough store's spec, without the key, is told apart
  naming it;
- bad values name the key and the value (a number in [4, 32]; not a key of the harmonic
  road); the command-line case (one line, exit 2) is in tests/test_sweep_cli.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vbi.config import resolve, scenario_from_config
from vbi.engine import run_batch
from vbi.errors import ConfigError
from vbi.road import (
    ISO8608,
    ISO8608_BAND,
    ISO8608_POINTS_PER_WAVELENGTH,
    ROAD_DEFAULTS,
    ROAD_PERIOD,
    iso_table_size,
)
from vbi.sweep.grid import Grid, collect_axes
from vbi.sweep.plan import build_plan, file_option_loader
from vbi.sweep.store import describe_difference, fingerprint


def _five_smooth(m: int) -> bool:
    for p in (2, 3, 5):
        while m % p == 0:
            m //= p
    return m == 1


@pytest.mark.parametrize(("upper", "points"), [(2.83, 8), (2.83, 11.3), (2.83, 4), (1.0, 8),
                                               (0.5, 6.5), (2.83, 32)])
def test_table_size_is_the_smallest_even_five_smooth_size_with_the_points(upper, points):
    size = iso_table_size(upper, points)
    need = points * upper * ROAD_PERIOD
    assert size % 2 == 0 and _five_smooth(size) and size >= need
    smaller = next(m for m in range(size - 2, 0, -2) if _five_smooth(m))
    assert smaller < need  # no smaller even 5-smooth size has the points


def test_the_default_table():
    table = ISO8608("C", seed=3).table()
    assert ISO8608_POINTS_PER_WAVELENGTH == 8 and table.values.size == 46_656
    assert iso_table_size(2.83, 11.3) == 65_536  # the table before the key
    assert table.dx == pytest.approx(ROAD_PERIOD / 46_656) and table.dx <= 1 / (8 * 2.83)


def test_the_table_is_the_harmonic_sum_at_its_points_whatever_its_size():
    road = ISO8608("C", seed=5)
    n, amplitude, phase = road.harmonics()
    std = math.sqrt(road.variance())
    table = road.table()
    j = np.arange(0, table.values.size, 997)
    x = j * table.dx
    direct = (amplitude * np.cos(2 * np.pi * np.outer(x, n) + phase)).sum(axis=1)
    np.testing.assert_allclose(table.values[j], direct, rtol=0, atol=1e-12 * std)
    finer = ISO8608("C", seed=5, points_per_wavelength=16).table()
    assert finer.values.size == 2 * table.values.size
    np.testing.assert_allclose(finer.values[::2], table.values, rtol=0, atol=1e-13 * std)
    np.testing.assert_allclose(finer.slopes[::2], table.slopes, rtol=0,
                               atol=1e-13 * np.abs(table.slopes).max())


def _peaks(points: float) -> dict[str, np.ndarray]:
    """The quarter car without TMDs on class C at 4 speeds x 3 seeds, the run's window."""
    scenarios = [scenario_from_config({
        "vehicle": {"speed": v}, "tmd": {"devices": []},
        "road": {"kind": "iso8608", "class": "C", "seed": s, "points_per_wavelength": points}})
        for s in range(3) for v in (20.0, 45.0, 70.0, 100.0)]
    return run_batch(scenarios).peaks


def test_peaks_converge_with_the_resolution():
    fine, default, double = _peaks(32), _peaks(8), _peaks(16)

    def error(peaks, name):
        return np.max(np.abs(peaks[name] - fine[name]) / np.abs(fine[name]))

    # measured: accelerations 1.3e-3, the stroke 1.1e-4, displacements 6e-8
    for name, tolerance in (("body_acc_max", 5e-3), ("midspan_acc_max", 5e-3),
                            ("suspension_stroke_max", 1e-3), ("body_disp_max", 1e-6),
                            ("midspan_disp_max", 1e-6)):
        assert error(default, name) < tolerance, name
    # measured: 0.07 (the rms) to 0.21 (the stroke)
    for name in ("body_acc_max", "midspan_acc_max", "suspension_stroke_max", "body_acc_rms"):
        assert error(double, name) <= error(default, name) / 3.0, name
    assert error(default, "body_acc_max") > 1e-5  # a coarser table is another road


@pytest.mark.parametrize("bad", [2, 3.9, 33, 64.0, "fine", None, True, float("nan")])
def test_a_bad_resolution_names_the_key_and_the_value(bad):
    with pytest.raises(ConfigError) as err:
        resolve({"road": {"kind": "iso8608", "points_per_wavelength": bad}})
    assert err.value.key == "road.points_per_wavelength"


def test_the_harmonic_road_has_no_resolution_key():
    with pytest.raises(ConfigError) as err:
        resolve({"road": {"kind": "harmonic", "points_per_wavelength": 8}})
    assert err.value.key == "road.points_per_wavelength" and "unknown key" in err.value.reason
    assert resolve({"road": {"kind": "iso8608"}})["road"]["points_per_wavelength"] == 8
    assert list(ISO8608_BAND) == resolve({"road": {"kind": "iso8608"}})["road"]["band"]


def test_a_batch_of_two_resolutions_runs_each_as_its_own_batch():
    def scenarios(points):
        return [scenario_from_config({
            "vehicle": {"speed": 40.0}, "tmd": {"devices": []},
            "road": {"kind": "iso8608", "class": "C", "seed": s,
                     "points_per_wavelength": points}}) for s in range(16)]

    coarse, fine = scenarios(8), scenarios(12)
    mixed = run_batch(coarse + fine).peaks
    alone = [run_batch(coarse).peaks, run_batch(fine).peaks]
    for name in ("body_acc_max", "midspan_acc_max", "suspension_stroke_max"):
        np.testing.assert_array_equal(mixed[name], np.concatenate([a[name] for a in alone]))
        assert not np.array_equal(alone[0][name], alone[1][name])


def test_the_resolution_is_a_sweep_axis_that_shares_batches():
    base = resolve({"road": {"kind": "iso8608", "class": "C"}})
    axes = collect_axes({"road": {"points_per_wavelength": [8, 12]}}, base,
                        file_option_loader())
    assert [a.dim for a in axes] == ["points_per_wavelength"] and not axes[0].structural
    grid = Grid(base, tuple(axes), chunks=(2,))
    built = grid.scenarios((slice(0, 2),))
    assert [r.road.table().values.size for r in built] == [46_656, iso_table_size(2.83, 12)]
    assert len({r.structure() for r in built}) == 1


def _rough_config(points):
    road = {"kind": "iso8608", "class": "C"}
    if points is not None:
        road["points_per_wavelength"] = points
    return {"road": road, "sweep": {"axes": {"vehicle": {"speed": [30.0, 60.0]},
                                             "road": {"seed": [0, 1]}}}}


def test_eight_and_eight_point_zero_are_one_resolution_and_old_stores_are_told_apart():
    loader = file_option_loader()
    given = {p: build_plan(_rough_config(p), loader).spec() for p in (None, 8, 8.0)}
    assert fingerprint(given[None]) == fingerprint(given[8]) == fingerprint(given[8.0])
    old = {**given[None], "physics": {**given[None]["physics"],
                                      "road": dict(given[None]["physics"]["road"])}}
    del old["physics"]["road"]["points_per_wavelength"]  # a store from before the key
    assert fingerprint(old) != fingerprint(given[None])
    assert "road.points_per_wavelength: <absent> -> 8.0" in describe_difference(
        old, given[None])


def test_the_yaml_defaults_are_vbi_roads():
    loader = file_option_loader()
    for kind, defaults in ROAD_DEFAULTS.items():
        section = dict(loader("road", kind))
        assert section.pop("kind") == kind
        assert section == defaults, kind
