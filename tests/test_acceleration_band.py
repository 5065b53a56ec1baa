"""``output.acceleration_band`` (issue 9): the modes ``deck_acc_max`` sums, as a config key.

Validates:
- through ``vbi.simulate`` and through a ``vbi-sweep`` store, the key changes
  ``deck_acc_max`` exactly as the Python call ``run_force_trains(max_frequency=...)`` on the
  same deck and train (HSLM-A1 on the 20 m railway deck of docs/railway.md, 8 modes: the
  EN 1990 band keeps 3 of them), to 1e-12; null (every mode) gives a different, larger
  acceleration there; displacements do not depend on the band;
- the band is recorded: the Dataset's and the store's ``acceleration_band`` attribute; a
  store without a band keeps the fingerprint it had before the key existed (no
  ``acceleration_band`` in its spec);
- a vehicle with degrees of freedom (the RK4 kernel, which sums every mode) takes a band
  that keeps every mode of its model (the paper case under ``en1990``: identical peaks)
  and refuses one that leaves a mode out, naming the key;
- bad values (a word, zero, a negative number, a boolean, a list) are refused naming the
  key and the value; on the command line in one line on stderr, exit 2, nothing written;
- the TMD designer's envelope (``vbi.design.EngineEnvelope``, ``vbi-tune``) sums the
  config's band, as the Python call does (1e-12), records it, refuses a case with another
  band, and ``vbi-tune`` refuses a band the RK4 kernel cannot keep before it optimises
  (one line, exit 2, nothing written).
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from distributed import Client

import vbi
from vbi.defaults import option
from vbi.engine.moving_force import HangingTmds, TrainDeck, Trains, run_force_trains
from vbi.errors import ConfigError
from vbi.sweep import build_plan, resolved_config, run
from vbi.sweep.plan import file_option_loader

RAIL = {"length": 20.0, "youngs_modulus": 2.4e10, "second_moment": 1.0,
        "mass_per_length": 15000.0, "damping": None, "damping_ratio": 0.01, "n_modes": 8}
SPEEDS = (60.0, 89.4)


def _train():
    axles = option("vehicle", "hslm_a1")["axles"]
    return (np.array([a["offset"] for a in axles]), np.array([a["load"] for a in axles]))


def python_call(band, speeds=SPEEDS):
    """The same deck and train straight through run_force_trains, built here."""
    offset, load = _train()
    nb, n = len(speeds), RAIL["n_modes"]
    f1 = (np.pi / RAIL["length"]) ** 2 * np.sqrt(2.4e10 / 15000.0) / (2 * np.pi)
    return run_force_trains(
        TrainDeck(np.full(nb, 20.0), np.full(nb, 2.4e10), np.full(nb, 15000.0),
                  np.full((nb, n), 0.01)),
        Trains(np.array(speeds), np.tile(offset, (nb, 1)), np.tile(load, (nb, 1))),
        HangingTmds.none(nb), points=np.array([0.5]), free_vibration=np.full(nb, 1.0 / f1),
        max_frequency=band, samples_per_period=30.0)


def simulate(band, speed=SPEEDS[0]):
    return vbi.simulate({"bridge": RAIL, "vehicle": {**option("vehicle", "hslm_a1"),
                                                     "speed": speed},
                         "output": {"acceleration_band": band}})


@pytest.mark.parametrize("band", [None, "en1990", 50.0])
def test_the_key_gives_what_the_python_call_gives(band):
    ds = simulate(band)
    want = python_call(band, speeds=(SPEEDS[0],))
    np.testing.assert_allclose(float(ds["deck_acc_max"][0]), want["deck_acc_max"][0, 0],
                               rtol=1e-12)
    np.testing.assert_allclose(float(ds["deck_disp_max"][0]), want["deck_disp_max"][0, 0],
                               rtol=1e-12)
    assert ds.attrs["acceleration_band"] == ("every mode" if band is None else band)


def test_the_band_changes_the_acceleration_not_the_displacement():
    every, band = simulate(None), simulate("en1990")
    # modes 4..8 (79 to 318 Hz) add to the acceleration at mid-span
    assert float(every["deck_acc_max"][0]) > 1.05 * float(band["deck_acc_max"][0])
    np.testing.assert_allclose(float(every["deck_disp_max"][0]),
                               float(band["deck_disp_max"][0]), rtol=1e-6)


def _sweep_config(path, band):
    return {"bridge": RAIL, "output": {"acceleration_band": band},
            "sweep": {"axes": {"vehicle": {"option": ["hslm_a1"],
                                           "speed": [float(v) for v in SPEEDS]}},
                      "progress": False},
            "store": {"path": str(path)}}


def test_a_sweep_store_holds_the_band_and_its_accelerations(tmp_path):
    config = _sweep_config(tmp_path / "band.zarr", "en1990")
    with Client(processes=False, n_workers=1, threads_per_worker=1,
                dashboard_address="127.0.0.1:0") as client:
        assert run(build_plan(config, file_option_loader()), client,
                   resolved_config(config)).pending == 0
    ds = xr.open_zarr(tmp_path / "band.zarr")
    assert ds.attrs["acceleration_band"] == "en1990"
    want = python_call("en1990")
    got = ds["deck_acc_max"].values.reshape(-1)
    np.testing.assert_allclose(got, want["deck_acc_max"][:, 0], rtol=1e-12)


def test_a_store_without_a_band_keeps_its_fingerprint(tmp_path):
    spec = build_plan(_sweep_config(tmp_path / "x.zarr", None), file_option_loader()).spec()
    assert "acceleration_band" not in spec["physics"]["output"]
    spec = build_plan(_sweep_config(tmp_path / "x.zarr", 40.0), file_option_loader()).spec()
    assert spec["physics"]["output"]["acceleration_band"] == 40.0


def test_the_rk4_kernel_takes_a_band_that_keeps_every_mode():
    """The paper's bridge has f_2 = 0.84 Hz, inside max(30 Hz, ...): nothing changes."""
    every, band = vbi.simulate({}), vbi.simulate({"output": {"acceleration_band": "en1990"}})
    for name in ("midspan_acc_max", "deck_acc_max", "body_acc_max", "midspan_disp_max"):
        np.testing.assert_array_equal(every[name].values, band[name].values)


def test_the_rk4_kernel_refuses_a_band_that_leaves_a_mode_out():
    with pytest.raises(ConfigError) as err:
        vbi.simulate({"output": {"acceleration_band": 0.5}})  # f_2 = 0.84 Hz
    assert err.value.key == "output.acceleration_band"
    assert "bridge.n_modes" in str(err.value)


@pytest.mark.parametrize("bad", ["EN1990", "30 Hz", 0, -5.0, True, [30.0], float("nan")])
def test_bad_values_are_refused_naming_the_key(bad):
    with pytest.raises(ConfigError) as err:
        vbi.simulate({"output": {"acceleration_band": bad}})
    assert err.value.key == "output.acceleration_band"
    assert str(bad) in str(err.value)


@pytest.mark.parametrize("override, reason", [
    ("output.acceleration_band=fast", "must be null (every mode), 'en1990' or a number"),
    ("output.acceleration_band=0.5", "leaves out modes above 0.5 Hz"),
])
def test_the_command_line_refuses_in_one_line(override, reason, tmp_path, monkeypatch,
                                              capsys):
    from vbi.cli.sweep import main

    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(["sweep=smoke", override, f"store.path={tmp_path}/s.zarr"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2
    assert err.startswith("vbi-sweep: error: output.acceleration_band="), err
    assert reason in err and err.count("\n") == 1, err
    assert list(tmp_path.iterdir()) == []


def test_the_tmd_envelope_sums_the_configured_band():
    """vbi.design's envelope (vbi-tune) runs the engine with the config's band."""
    from vbi.design import EngineEnvelope

    envelopes = {band: EngineEnvelope({"bridge": RAIL, "output": {"acceleration_band": band}},
                                      SPEEDS, [{"vehicle": option("vehicle", "hslm_a1")}])
                 for band in (None, "en1990")}
    for band, envelope in envelopes.items():
        want = python_call(band)["deck_acc_max"][:, 0]
        np.testing.assert_allclose(envelope([])[0], want, rtol=1e-12)
        assert envelope.dataset({"none": []}).attrs["acceleration_band"] == (
            "every mode" if band is None else band)
    assert envelopes[None]([])[0, 0] > 1.05 * envelopes["en1990"]([])[0, 0]
    with pytest.raises(ConfigError) as err:  # one band for every case
        EngineEnvelope({"bridge": RAIL}, SPEEDS, [{"vehicle": option("vehicle", "hslm_a1")}, {
            "vehicle": option("vehicle", "hslm_a1"), "output": {"acceleration_band": 50.0}}])
    assert err.value.key == "output.acceleration_band" and "another band" in str(err.value)


def test_vbi_tune_refuses_a_band_the_kernel_cannot_keep(tmp_path, capsys):
    from vbi.cli.tune import main

    out = tmp_path / "tune"
    with pytest.raises(SystemExit) as exit_:
        main(["tmd=tuned_midspan", "output.acceleration_band=0.5", "--speeds", "20,40",
              "--out", str(out)])
    err = capsys.readouterr().err
    assert exit_.value.code == 2
    assert err.startswith("vbi-tune: error: output.acceleration_band=0.5"), err
    assert "leaves out modes above 0.5 Hz" in err and err.count("\n") == 1, err
    assert not out.exists()
