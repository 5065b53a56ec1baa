"""The superposition's fine grid unrolled per layout (vbi.engine.unrolled) is the generic
one (vbi.engine.rough.superpose) operation for operation: peaks (over the run and up to
the last exit), rms and final states are bit-identical (np.array_equal), on the paper's
quarter car and bridge with a TMD, over ISO 8608 and harmonic roads and with no free
phase, and with ``output.vehicle_window=crossing`` (the deck alone after the exit); with
VBI_SLOW=1 also the two-axle half car with pitch on a 3-mode bridge. run_batch takes the
unrolled path from unrolled.BATCH scenarios on and returns the same bits. Generated
modules are named by the sources' digest: a module built from other sources is never
loaded, and removed once older than unrolled.STALE_DAYS."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from test_road_superposition import half_car_case

from vbi.config import scenario_from_config
from vbi.engine import rough, run_batch, unrolled

ONE_TMD = [{"span_fraction": 0.5, "mass_ratio": 0.02, "tune": {"mode": 1, "rule": "den_hartog"}}]


def _scenarios() -> list:
    roads = [{"kind": "iso8608", "class": "C", "seed": 4},
             {"kind": "harmonic", "amplitude": 0.004, "wavelength": 3.0},
             {"kind": "iso8608", "class": "D", "seed": 5, "band": [0.011, 1.0]}]
    cases = [scenario_from_config({"vehicle": {"speed": speed}, "road": road,
                                   "tmd": {"devices": ONE_TMD}, "solver": solver})
             for speed, road, solver in zip((25.0, 60.0, 95.0), roads,
                                            ({}, {}, {"free_vibration": 0.0}), strict=True)]
    return cases


def _both(scenarios: list, vehicle_window: str = "run") -> tuple:
    """rough.superpose's and the unrolled module's outputs on the same inputs."""
    _, _, args = rough.superpose_inputs(scenarios, vehicle_window=vehicle_window)
    key = unrolled.key_of(args)
    assert key is not None
    outputs = []
    for run in (rough.superpose, unrolled.module_for(key).superpose):
        out = rough.Outputs(*(a.copy() for a in args[9]))
        run(*args[:9], out, rough.scratch(args[0], args[10].qr.shape[0]))
        outputs.append(out)
    return outputs


def test_unrolled_is_bit_identical_and_run_batch_takes_it(monkeypatch):
    generic, fast = _both(_scenarios())
    assert np.array_equal(generic.peaks, fast.peaks)
    assert np.array_equal(generic.peaks_crossing, fast.peaks_crossing)
    assert np.array_equal(generic.rms, fast.rms)
    assert np.array_equal(generic.final, fast.final)
    assert np.all(generic.peaks[:, :4] > 0.0)  # outputs were written, not left at zero
    # the crossing's window: after the exit the deck alone, in both
    generic, fast = _both(_scenarios(), "crossing")
    assert np.array_equal(generic.peaks, fast.peaks)
    assert np.array_equal(generic.peaks_crossing, fast.peaks_crossing)
    assert np.array_equal(generic.rms, fast.rms)
    assert np.array_equal(generic.final, fast.final)
    # run_batch: the generic path below BATCH, the unrolled one from BATCH on, same bits
    calls = []
    module_for = unrolled.module_for
    monkeypatch.setattr(unrolled, "module_for", lambda key: calls.append(key) or module_for(key))
    scenarios = _scenarios()
    below = run_batch(scenarios)
    monkeypatch.setattr(unrolled, "BATCH", 1)
    above = run_batch(scenarios)
    assert calls
    for name in below.peaks:
        assert np.array_equal(below.peaks[name], above.peaks[name]), name


@pytest.mark.skipif(not os.environ.get("VBI_SLOW"), reason="another compile: set VBI_SLOW=1")
def test_unrolled_half_car_is_bit_identical():
    generic, fast = _both([half_car_case()])
    assert np.array_equal(generic.peaks, fast.peaks)
    assert np.array_equal(generic.final, fast.final)


def test_a_module_from_other_sources_is_removed_once_old(tmp_path, monkeypatch):
    monkeypatch.setenv("VBI_CACHE_DIR", str(tmp_path))
    where = unrolled.cache_dir()
    assert where == tmp_path / "unrolled"
    (where / "__pycache__").mkdir(parents=True)
    digest = unrolled.jit_cache.package_digest()[:16]
    modules = {}
    for tag, age_days in (("old", 31.0), ("recent", 1.0), ("current", 31.0)):
        prefix = digest if tag == "current" else f"{tag:0>16}"[:16]
        path = where / f"rough_{prefix}_{'0' * 16}.py"
        path.write_text("raise RuntimeError('stale: must not be imported')\n")
        (where / "__pycache__" / f"{path.stem}.superpose-1.py311.nbi").write_text("")
        stamp = time.time() - age_days * 86400.0
        os.utime(path, (stamp, stamp))
        modules[tag] = path
    unrolled._remove_stale(where, digest)
    assert not modules["old"].exists()  # other sources, written 31 days ago
    assert modules["recent"].exists()  # other sources (another checkout), 1 day
    assert modules["current"].exists()  # these sources, however old
    cached = {p.name.split(".")[0] for p in (where / "__pycache__").iterdir()}
    assert cached == {modules["recent"].stem, modules["current"].stem}


def test_the_source_follows_the_layout():
    _, _, args = rough.superpose_inputs(_scenarios()[:1])
    key = unrolled.key_of(args)
    assert unrolled.source(key) == unrolled.source(key)
    other = key._replace(convective=not key.convective)
    assert unrolled.source(other) != unrolled.source(key)
    text = unrolled.source(key)
    compile(text, "generated", "exec")  # valid Python
    assert unrolled.fits(key)  # the paper's car with a TMD: 2 modes, 800-odd lines
    big = key._replace(lay=key.lay._replace(n=10), nk=11)  # ten modes
    assert text.count("\n") < unrolled.MAX_LINES < unrolled.source(big).count("\n")
    assert not unrolled.fits(big)
    assert "def crossing(" in text and "def free_phase(" in text and "def superpose(" in text
