"""``output.vehicle_window``: the window of the vehicle's peaks, the whole run (default) or
the crossing up to and including the last axle's exit.

Validates:
- ``crossing`` reads the vehicle's peaks up to the last exit, as the DOP853 reference
  (vbi.engine.reference) sampled up to that instant: on a smooth road through the RK4
  kernel (the paper's car at 32 m/s, whose body acceleration peaks in the free phase at
  twice its crossing value), on a class C road by superposition (the quarter car and a
  half car with wheels on a 25 m bridge) and through the kernel with the road in its step
  (skyhook); displacements within 5e-4, accelerations within 2e-3, the tolerances of
  tests/test_road_superposition.py; each case is chosen so that the run's peak differs
  from the crossing's by more than that;
- the crossing's vehicle peaks are the same through the kernel's RK4 free phase (an
  ill-conditioned eigenbasis) and with histories (the vehicle then rides on), bit for bit;
- the crossing's vehicle peaks do not depend on ``solver.free_vibration`` (0, one period,
  5 s: bit-identical), while the run's grow with it on a rough road; the deck's peaks
  (mid-span, output points, TMD strokes, DAF) and ``body_acc_rms`` are those of the run
  whatever the window, bit for bit, also where the superposition skips the vehicle's ride
  after the exit (the paper's TMDs on the deck);
- ``run`` is today's result (every peak bit-identical to a call without the key), and a
  store without the key keeps its fingerprint; the window is recorded (Dataset and store
  attribute, the vehicle's long_names, vbi-report's summary) and a sweep store holds what
  ``run_batch`` gives;
- bad values are refused naming the key and the value; on the command line in one line on
  stderr, exit 2, nothing written;
- the TMD designer's envelope (``vbi.design.EngineEnvelope``, ``vbi-tune``) with a vehicle
  target takes the config's window, as ``run_batch`` does (bit-identical), records it, and
  refuses a case that sets another.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import xarray as xr
from distributed import Client
from test_road_superposition import REFERENCE, half_car_case, quarter_car_case

import vbi
from vbi.config import PAPER_TMD_DEVICES, scenario_from_config
from vbi.engine import free, run_batch
from vbi.engine.reference import reference_solve
from vbi.errors import ConfigError
from vbi.sweep import build_plan, resolved_config, run
from vbi.sweep.plan import file_option_loader
from vbi.sweep.store import fingerprint

VEHICLE = ("body_disp_max", "body_acc_max", "suspension_stroke_max", "actuator_force_max")


def smooth_case():
    return scenario_from_config({"vehicle": {"speed": 32.0}})


def skyhook_case():
    """quarter_car_case's bridge and road (another seed) under skyhook."""
    return scenario_from_config({
        "bridge": {"length": 25.0, "youngs_modulus": 3.5e10, "second_moment": 1.3901,
                   "mass_per_length": 18358.0, "damping": None, "damping_ratio": 0.03,
                   "n_modes": 3},
        "vehicle": {"speed": 30.0}, "controller": {"kind": "skyhook"},
        "road": {"kind": "iso8608", "class": "C", "seed": 4, "band": [0.011, 1.0],
                 "approach": 20.0},
        "solver": {"free_vibration": 0.3}})


def exit_time(s):
    """The last axle's exit [s]."""
    return (s.bridge.length + float(np.max(s.vehicle.offsets))) / s.vehicle.speed


def _up_to_exit(ref, s):
    """The reference's body peaks over the samples up to the last axle's exit."""
    keep = ref.time <= exit_time(s) * (1.0 + 1e-12)
    return (float(np.abs(ref.body_disp[keep]).max()), float(np.abs(ref.body_acc[keep]).max()))


@pytest.mark.parametrize("case, samples", [(smooth_case, 2000.0), (quarter_car_case, None),
                                           (half_car_case, None), (skyhook_case, None)])
def test_the_crossing_window_is_the_reference_up_to_the_last_exit(case, samples):
    s = case()
    options = dict(REFERENCE, samples_per_second=samples or REFERENCE["samples_per_second"])
    ref = reference_solve(s, **options)
    disp_want, acc_want = _up_to_exit(ref, s)
    got = run_batch([s], vehicle_window="crossing").peaks
    assert got["body_disp_max"][0] == pytest.approx(disp_want, rel=5e-4)
    assert got["body_acc_max"][0] == pytest.approx(acc_want, rel=2e-3)
    if s.controller.kind != "passive":  # the force up to the exit too
        force = float(np.abs(ref.actuator_force[ref.time <= exit_time(s) * (1.0 + 1e-12)]).max())
        assert got["actuator_force_max"][0] == pytest.approx(force, rel=2e-3)
    # the run's window holds more, so the comparison above tells the windows apart
    whole = run_batch([s]).peaks
    assert whole["body_acc_max"][0] == pytest.approx(ref.peaks["body_acc_max"], rel=2e-3)
    assert (whole["body_acc_max"][0] > 1.005 * got["body_acc_max"][0]
            or whole["body_disp_max"][0] > 1.005 * got["body_disp_max"][0])


def _batch(free_vibration, road, controller="passive"):
    return [scenario_from_config({"vehicle": {"speed": v}, "road": road(i),
                                  "controller": {"kind": controller},
                                  "tmd": {"devices": PAPER_TMD_DEVICES},
                                  "solver": {"free_vibration": free_vibration}})
            for i, v in enumerate((20.0, 45.0, 90.0))]


def _rough(i):
    return {"kind": "iso8608", "class": "C", "seed": i, "band": [0.011, 1.0]}


@pytest.mark.parametrize("road, controller", [(lambda i: {"kind": "smooth"}, "passive"),
                                              (_rough, "passive"), (_rough, "skyhook")])
def test_the_crossing_does_not_depend_on_the_free_phase(road, controller):
    crossing = [run_batch(_batch(fv, road, controller), vehicle_window="crossing").peaks
                for fv in (0.0, None, 5.0)]
    for name in (*VEHICLE, "body_acc_rms"):
        for other in crossing[1:]:
            assert np.array_equal(crossing[0][name], other[name]), name
    whole = run_batch(_batch(5.0, road, controller)).peaks
    for name in VEHICLE:
        assert np.all(whole[name] >= crossing[2][name]), name
    for name in ("midspan_disp_max", "midspan_acc_max", "daf", "body_acc_rms"):
        assert np.array_equal(whole[name], crossing[2][name]), name
    # the deck's peaks are the run's (the superposition's deck-only free phase included)
    run_all, crossing_all = (run_batch(_batch(5.0, road, controller), vehicle_window=window)
                             for window in ("run", "crossing"))
    for name in ("tmd_stroke_max", "deck_disp_max", "deck_acc_max"):
        assert np.array_equal(getattr(run_all, name), getattr(crossing_all, name)), name
    if road is _rough:  # five seconds riding the road after the bridge
        assert np.any(whole["body_acc_max"] > 1.01 * crossing[2]["body_acc_max"])


def test_the_rk4_free_phase_and_histories_keep_the_crossing(monkeypatch):
    """The kernel's RK4 free phase (an ill-conditioned eigenbasis) and a run with histories
    (where the vehicle rides on) give the crossing's peaks of the exact free phase without
    histories, bit for bit: the crossing is the same integration."""
    batches = (_batch(None, _rough, "skyhook"), _batch(None, lambda i: {"kind": "smooth"}))
    wants = [run_batch(s, vehicle_window="crossing").peaks for s in batches]
    kept = [run_batch(s, histories=True, vehicle_window="crossing") for s in batches]
    monkeypatch.setattr(free, "COND_LIMIT", 0.0)  # every eigenbasis "ill-conditioned"
    rk4 = [run_batch(s, vehicle_window="crossing").peaks for s in batches]
    for want, with_histories, fallback in zip(wants, kept, rk4, strict=True):
        assert with_histories.time is not None
        for name in VEHICLE:
            assert np.array_equal(with_histories.peaks[name], want[name]), name
            assert np.array_equal(fallback[name], want[name]), name
    # the RK4 free phase still rides for the run's window
    whole = run_batch(batches[0]).peaks
    assert np.any(whole["body_acc_max"] > 1.01 * rk4[0]["body_acc_max"])


def test_the_default_window_is_the_run_and_is_recorded():
    plain = vbi.simulate({"vehicle": {"speed": 32.0}})
    explicit = vbi.simulate({"vehicle": {"speed": 32.0}, "output": {"vehicle_window": "run"}})
    crossing = vbi.simulate({"vehicle": {"speed": 32.0},
                             "output": {"vehicle_window": "crossing"}})
    for name in plain.data_vars:
        assert np.array_equal(plain[name].values, explicit[name].values, equal_nan=True), name
    assert plain.attrs["vehicle_window"] == "run"
    assert crossing.attrs["vehicle_window"] == "crossing"
    assert plain["body_acc_max"].attrs["long_name"].endswith("over the run")
    assert crossing["body_acc_max"].attrs["long_name"].endswith("up to the last exit")
    assert float(crossing["body_acc_max"]) < 0.6 * float(plain["body_acc_max"])


def _sweep_config(path, window):
    output = {} if window is None else {"vehicle_window": window}
    return {"output": output, "road": {"kind": "iso8608", "class": "C", "band": [0.011, 1.0]},
            "sweep": {"axes": {"vehicle": {"speed": [30.0, 70.0]},
                               "road": {"seed": [0, 1]}, "bridge": {"n_modes": [2]},
                               "tmd": ["none"], "controller": ["passive"]},
                      "progress": False},
            "store": {"path": str(path)}}


def test_a_sweep_store_holds_the_window_and_its_peaks(tmp_path):
    config = _sweep_config(tmp_path / "w.zarr", "crossing")
    with Client(processes=False, n_workers=1, threads_per_worker=1,
                dashboard_address="127.0.0.1:0") as client:
        assert run(build_plan(config, file_option_loader()), client,
                   resolved_config(config)).pending == 0
    ds = xr.open_zarr(tmp_path / "w.zarr")
    assert ds.attrs["vehicle_window"] == "crossing"
    assert ds["body_acc_max"].attrs["long_name"].endswith("up to the last exit")
    assert ds["midspan_acc_max"].attrs["long_name"].endswith("over the run")
    for seed in (0, 1):
        want = run_batch([scenario_from_config({"vehicle": {"speed": v}, "road": {
            **_rough(seed)}}) for v in (30.0, 70.0)], vehicle_window="crossing").peaks
        got = ds["body_acc_max"].sel(seed=seed).values.reshape(-1)
        np.testing.assert_array_equal(got, want["body_acc_max"])
    # vbi-report's summary says which window the vehicle's peaks are over
    from vbi.cli.report import main

    assert main([str(tmp_path / "w.zarr"), "--out", str(tmp_path / "report")]) == 0
    summary = (tmp_path / "report" / "summary.md").read_text()
    assert "- vehicle peaks: up to the last axle's exit" in summary


def test_a_store_without_the_key_keeps_its_fingerprint(tmp_path):
    plain = build_plan(_sweep_config(tmp_path / "x.zarr", None), file_option_loader()).spec()
    run_ = build_plan(_sweep_config(tmp_path / "x.zarr", "run"), file_option_loader()).spec()
    crossing = build_plan(_sweep_config(tmp_path / "x.zarr", "crossing"),
                          file_option_loader()).spec()
    assert "vehicle_window" not in plain["physics"]["output"]
    assert run_ == plain
    # what the code before the key (304b61e) computed for this grid, whose road section has
    # since gained road.points_per_wavelength (rough stores from before it no longer match:
    # their tables were a power of two, at this grid's band the same 16,384 points, at the
    # default band finer, another road)
    before = copy.deepcopy(plain)
    assert before["physics"]["road"].pop("points_per_wavelength") == 8
    assert fingerprint(before) == "546f834f6f0c33d3"
    assert crossing["physics"]["output"]["vehicle_window"] == "crossing"


@pytest.mark.parametrize("bad", ["span", "Crossing", "", 1, True, None, ["run"]])
def test_bad_values_are_refused_naming_the_key(bad):
    with pytest.raises(ConfigError) as err:
        vbi.simulate({"output": {"vehicle_window": bad}})
    assert err.value.key == "output.vehicle_window"
    assert f"={bad!r}:" in str(err.value)
    with pytest.raises(ConfigError):
        run_batch([smooth_case()], vehicle_window=bad)


def test_the_command_line_refuses_in_one_line(tmp_path, monkeypatch, capsys):
    from vbi.cli.sweep import main

    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(["sweep=smoke", "output.vehicle_window=span", f"store.path={tmp_path}/s.zarr"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2
    assert err.startswith("vbi-sweep: error: output.vehicle_window="), err
    assert "must be one of run, crossing" in err and err.count("\n") == 1, err
    assert list(tmp_path.iterdir()) == []


def test_the_tmd_envelope_takes_the_configured_window():
    """vbi.design's envelope (vbi-tune) with a vehicle target runs the engine with the
    config's window and records it; a case with another window is refused."""
    from vbi.design import EngineEnvelope

    speeds = (32.0, 60.0)
    envelopes = {window: EngineEnvelope({"output": {"vehicle_window": window}}, speeds,
                                        target="body_acc_max")
                 for window in ("run", "crossing")}
    for window, envelope in envelopes.items():
        want = run_batch([scenario_from_config({"vehicle": {"speed": v}}) for v in speeds],
                         vehicle_window=window).peaks["body_acc_max"]
        np.testing.assert_array_equal(envelope([])[0], want)
        assert envelope.dataset({"none": []}).attrs["vehicle_window"] == window
    assert envelopes["run"]([])[0, 0] > 1.5 * envelopes["crossing"]([])[0, 0]  # 32 m/s
    with pytest.raises(ConfigError) as err:
        EngineEnvelope({}, speeds, [{}, {"output": {"vehicle_window": "crossing"}}])
    assert err.value.key == "output.vehicle_window"
