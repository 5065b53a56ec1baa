"""Integrate a batch of scenarios in one compiled call."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vbi.engine import kernel
from vbi.engine.assemble import assemble, output_points
from vbi.engine.free import free_propagators
from vbi.engine.moving_force import (
    HangingTmds,
    TrainDeck,
    Trains,
    band_edge,
    band_setting,
    run_force_trains,
)
from vbi.engine.rough import run_rough, superposable
from vbi.engine.scenario import Scenario
from vbi.errors import ConfigError

#: the config key of the acceleration band (its errors name it)
BAND_KEY = "output.acceleration_band"
WINDOW_KEY = "output.vehicle_window"
#: the windows of the vehicle's peaks: the whole run (crossing and free phase), or the
#: crossing up to and including the last axle's exit
VEHICLE_WINDOWS = ("run", "crossing")

PEAK_NAMES = (
    "midspan_disp_max",
    "midspan_acc_max",
    "body_disp_max",
    "body_acc_max",
    "suspension_stroke_max",
    "actuator_force_max",
)
HISTORY_NAMES = ("midspan_disp", "midspan_acc", "body_disp", "body_acc", "contact_disp",
                 "actuator_force")
#: per-body, per-axle and per-suspension histories (T_b, k) of BatchResult.vehicle_histories
VEHICLE_HISTORY_NAMES = ("body_bounce", "body_bounce_acc", "axle_contact_disp",
                         "suspension_actuator_force")
#: per-body peaks (B, n_bodies, 4), in the kernel's channel order
BODY_PEAK_NAMES = ("body_bounce_max", "body_bounce_acc_max", "body_pitch_max",
                   "body_pitch_acc_max")


@dataclass(frozen=True)
class BatchResult:
    """Peaks (and optionally histories) of a batch.

    ``peaks[name]`` has shape (B,) for the names in PEAK_NAMES plus ``body_acc_rms``,
    ``daf`` and the envelopes ``deck_disp_max_envelope`` / ``deck_acc_max_envelope`` (max
    over the asked output points); ``deck_disp_max`` / ``deck_acc_max`` (B, P) at the
    asked points; ``body_peaks`` (B, n_bodies, 4) in BODY_PEAK_NAMES order (NaN for a body
    without pitch); ``tmd_stroke_max`` (B, m); ``ok`` (B,) is False where the run went
    non-finite (its peaks are NaN). Histories, when asked for, are per scenario on its
    own step times: ``time[b]`` (T_b,), ``histories[name][b]`` (T_b,), ``tmd_disp[b]`` (m, T_b)
    (the quarter car's names: the first body, axle and suspension), and every body, axle
    and suspension in ``vehicle_histories[name][b]`` (T_b, k), names in
    VEHICLE_HISTORY_NAMES. ``body_bounce_acc_rms`` (B, n_bodies): each body's rms bounce
    acceleration over the crossing (``peaks["body_acc_rms"]`` is the first body's).

    Parameters
    ----------
    peaks, tmd_stroke_max, ok, final_state : dict, ndarray
        the peaks as above, TMD strokes [m], success flags, final states (the vehicle's
        part at the last exit under ``vehicle_window="crossing"`` without histories)
    time, histories, tmd_disp, vehicle_histories : list, dict or None
        histories as above (None unless asked for)
    deck_disp_max, deck_acc_max, points : ndarray or None
        peaks at the asked points [m, m/s^2] and the points (span fractions)
    body_peaks, body_bounce_acc_rms : ndarray or None
        per-body peaks and rms bounce accelerations [m/s^2]
    """

    peaks: dict[str, np.ndarray]
    tmd_stroke_max: np.ndarray
    ok: np.ndarray
    final_state: np.ndarray
    time: list[np.ndarray] | None = None
    histories: dict[str, list[np.ndarray]] | None = None
    tmd_disp: list[np.ndarray] | None = None
    deck_disp_max: np.ndarray | None = None
    deck_acc_max: np.ndarray | None = None
    body_peaks: np.ndarray | None = None
    points: np.ndarray | None = None
    body_bounce_acc_rms: np.ndarray | None = None
    vehicle_histories: dict[str, list[np.ndarray]] | None = None


def run_batch(scenarios: Sequence[Scenario], histories: bool = False,
              points: Sequence[float] = (0.5,),
              acceleration_band: float | str | None = None,
              vehicle_window: str = "run") -> BatchResult:
    """Integrate scenarios sharing one structure (Scenario.structure()) in one call.

    Vehicles without degrees of freedom (moving forces, HSLM-A trains, any axle list
    without bodies) go to the exact modal solver :func:`vbi.engine.moving_force.run_force_trains`,
    passive vehicles on a rough road (no histories) to the superposition
    :func:`vbi.engine.rough.run_rough`, every other vehicle to the RK4 kernel; all give the
    same outputs.

    Parameters
    ----------
    scenarios : the batch, sharing one structure
    histories : also keep each scenario's time histories
    points : span fractions x / L of the deck output points (``deck_*_max``)
    acceleration_band : the modes ``deck_acc_max`` sums (``output.acceleration_band``):
        None every mode, ``"en1990"`` or a band edge [Hz]; the RK4 kernel sums every mode,
        so for a vehicle with degrees of freedom a band that leaves a mode out is refused
    vehicle_window : the window of the vehicle's peaks (``output.vehicle_window``):
        ``"run"`` the crossing and the free phase, ``"crossing"`` up to the last exit
        (:data:`VEHICLE_WINDOWS`); the deck's peaks always cover the run
    """
    check_vehicle_window(vehicle_window)
    if scenarios and is_force_train(scenarios[0]):
        return run_forces(scenarios, histories, points, acceleration_band)
    check_kernel_band(scenarios, acceleration_band)
    if scenarios and not histories and superposable(scenarios[0]):
        # a passive vehicle on a rough road: smooth run + road response (vbi.engine.rough)
        result = run_rough(scenarios, points, vehicle_window)
        if result is not None:
            return result
    return run_kernel(scenarios, histories, points, vehicle_window)


def check_vehicle_window(window: object, key: str = WINDOW_KEY) -> str:
    """``window`` if it is one of :data:`VEHICLE_WINDOWS`, else a ConfigError naming ``key``.

    Parameters
    ----------
    window : the setting
    key : the config key the error names
    """
    if not isinstance(window, str) or window not in VEHICLE_WINDOWS:
        raise ConfigError(key, window, "must be one of " + ", ".join(VEHICLE_WINDOWS))
    return window


def check_kernel_band(scenarios: Sequence[Scenario], band: float | str | None) -> None:
    """Refuse (ConfigError) an acceleration band that leaves out a mode of a scenario the
    RK4 kernel runs: the kernel's ``deck_acc_max`` sums every mode of the model.

    Parameters
    ----------
    scenarios : scenarios that go to the RK4 kernel
    band : the ``output.acceleration_band`` setting (None: every mode)
    """
    if band is None or not scenarios:
        return
    setting = band_setting(band, BAND_KEY)
    for s in scenarios:
        freqs = s.bridge.frequencies
        edge = float(band_edge(setting, freqs[None, :])[0])
        if freqs[-1] > edge * (1.0 + 1e-12):
            raise ConfigError(BAND_KEY, band, (
                f"leaves out modes above {edge:.4g} Hz (bridge.n_modes={len(freqs)} reaches "
                f"{freqs[-1]:.4g} Hz), but the RK4 kernel of vehicle {s.vehicle.model!r} sums "
                "every mode: set bridge.n_modes to the modes in the band, or the band to null "
                "(bands apply to moving-force trains)"))


def run_kernel(scenarios: Sequence[Scenario], histories: bool = False,
               points: Sequence[float] = (0.5,), vehicle_window: str = "run") -> BatchResult:
    """Integrate scenarios sharing one structure in the RK4 kernel (any vehicle).

    :func:`run_batch` sends vehicles with degrees of freedom here; tests call it to
    compare the kernel with the exact moving-force path.

    Parameters
    ----------
    scenarios : the batch, sharing one structure
    histories : also keep each scenario's time histories
    points : span fractions x / L of the deck output points
    vehicle_window : the window of the vehicle's peaks (:func:`run_batch`)
    """
    asm = assemble(scenarios, points)
    lay, st = asm.layout, asm.steps
    out = _kernel_outputs(lay, st, len(scenarios), histories)
    free = free_propagators(asm.arrays, lay.n, lay.m, st.dt_free, st.n_sub)
    steps = st.kernel()
    if vehicle_window == "crossing" and not histories:
        # the vehicle's peaks end at the exit: it need not ride on (the deck's do not change)
        steps = steps._replace(n_sub=np.zeros_like(steps.n_sub))
    kernel.integrate_batch(lay, asm.deck, asm.car, asm.control, asm.convective, asm.mid,
                           steps, free, out)
    return kernel_result(scenarios, asm, out, points, histories, vehicle_window)


def kernel_result(scenarios: Sequence[Scenario], asm, out: kernel.Out,
                  points: Sequence[float], histories: bool,
                  vehicle_window: str = "run") -> BatchResult:
    """The :class:`BatchResult` of a batch from the kernel's outputs (peak channels, rms,
    final states and, with ``histories``, the history arrays), whoever filled them.

    Parameters
    ----------
    scenarios : the batch
    asm : its kernel inputs (vbi.engine.assemble.Assembled)
    out : the filled outputs (kernel.Out)
    points : span fractions x / L of the asked deck output points
    histories : whether ``out`` holds histories to return
    vehicle_window : ``"crossing"``: the vehicle's channels from ``out.peaks_crossing``
    """
    check_vehicle_window(vehicle_window)
    lay = asm.layout
    nb = len(scenarios)
    peaks, final = out.peaks, out.final_state
    if vehicle_window == "crossing":  # the bodies, strokes and forces up to the last exit
        peaks = peaks.copy()
        vehicle = slice(lay.c_body, lay.c_tmd)
        peaks[:, vehicle] = out.peaks_crossing[:, vehicle]
    rms = out.body_acc_rms[:, 0] if lay.nbody else np.zeros(nb)
    ok = (np.isfinite(peaks).all(axis=1) & np.isfinite(final).all(axis=1)
          & np.isfinite(out.body_acc_rms).all(axis=1))
    tmd_peaks = peaks[:, lay.c_tmd:lay.c_tmd + lay.m].copy()
    disp = peaks[:, lay.c_disp:lay.c_disp + lay.p]
    acc = peaks[:, lay.c_acc:lay.c_acc + lay.p]
    body = peaks[:, lay.c_body:lay.c_body + 4 * lay.nbody].reshape(nb, lay.nbody, 4).copy()
    body[:, asm.car.body_dofs[:, 1] < 0, 2:] = np.nan
    vehicle = {
        "body_disp_max": body[:, 0, 0].copy() if lay.nbody else np.full(nb, np.nan),
        "body_acc_max": body[:, 0, 1].copy() if lay.nbody else np.full(nb, np.nan),
        "suspension_stroke_max": _max(peaks[:, lay.c_stroke:lay.c_stroke + lay.s], nb, np.nan),
        "actuator_force_max": _max(peaks[:, lay.c_force:lay.c_force + lay.s], nb, 0.0),
        "body_acc_rms": rms.copy() if lay.nbody else np.full(nb, np.nan),
    }
    body_rms = out.body_acc_rms.copy()
    result = _summary(scenarios, points, asm.mid, disp, acc, vehicle, ok,
                      (tmd_peaks, body, body_rms))
    result.update({"tmd_stroke_max": tmd_peaks, "final_state": final, "body_peaks": body,
                   "body_bounce_acc_rms": body_rms})
    if histories:
        # the rows the kernel wrote (hist_t is NaN after them): more than n_on + n_free + 1
        # where its exact free phase records a sub-stepped vehicle's sub-steps
        result.update(_kernel_histories(out, lay, np.isfinite(out.hist_t).sum(axis=1)))
    return BatchResult(**result)


def _kernel_outputs(lay: kernel.Layout, st, nb: int, histories: bool) -> kernel.Out:
    """The kernel's output arrays for ``nb`` scenarios (histories sized to the longest)."""
    n_rows = int(st.history_rows(lay.d).max()) if histories else 1
    rows = nb if histories else 1
    return kernel.Out(
        peaks=np.zeros((nb, lay.n_channels)), peaks_crossing=np.zeros((nb, lay.n_channels)),
        body_acc_rms=np.zeros((nb, lay.nbody)), final_state=np.zeros((nb, lay.size)),
        record=bool(histories),
        hist_t=np.full((rows, n_rows), np.nan), hist=np.full((rows, n_rows, kernel.N_HIST), np.nan),
        hist_tmd=np.full((rows, n_rows, lay.m), np.nan),
        hist_vehicle=np.full((rows, n_rows, lay.n_hist_vehicle), np.nan),
        hist_state=np.zeros((1, 1, 0)))


def _kernel_histories(out: kernel.Out, lay: kernel.Layout, length: np.ndarray) -> dict:
    """Each scenario's histories from the kernel's padded arrays (``length`` rows each)."""
    nb = len(length)
    columns = dict(zip(VEHICLE_HISTORY_NAMES, (
        slice(lay.h_bounce, lay.h_bounce_acc), slice(lay.h_bounce_acc, lay.h_contact),
        slice(lay.h_contact, lay.h_force), slice(lay.h_force, lay.n_hist_vehicle)), strict=True))
    return {
        "time": [out.hist_t[b, : length[b]].copy() for b in range(nb)],
        "histories": {name: [out.hist[b, : length[b], c].copy() for b in range(nb)]
                      for c, name in enumerate(HISTORY_NAMES)},
        "tmd_disp": [out.hist_tmd[b, : length[b]].T.copy() for b in range(nb)],
        "vehicle_histories": {
            name: [out.hist_vehicle[b, : length[b], cols].copy() for b in range(nb)]
            for name, cols in columns.items()},
    }


def _summary(scenarios: Sequence[Scenario], points: Sequence[float], mid: int,
             disp: np.ndarray, acc: np.ndarray, vehicle: dict[str, np.ndarray],
             ok: np.ndarray, also: tuple[np.ndarray, ...]) -> dict:
    """The peaks every engine path reports, NaN where ``ok`` is False.

    Parameters
    ----------
    scenarios : the batch
    points : the asked output points (the first ``len(points)`` columns)
    mid : the column of mid-span
    disp, acc : (B, P) deck displacement [m] and acceleration [m/s^2] peaks at the points
    vehicle : the body, suspension and actuator peaks, in PEAK_NAMES order, and body_acc_rms
    ok : (B,) the runs that stayed finite
    also : further (B, ...) arrays set to NaN where ``ok`` is False, in place
    """
    res = {"midspan_disp_max": disp[:, mid].copy(), "midspan_acc_max": acc[:, mid].copy(),
           **vehicle}
    static = np.array([s.bridge.static_midspan_deflection(s.vehicle.weight) for s in scenarios])
    res["daf"] = res["midspan_disp_max"] / static
    asked = len(points)
    res["deck_disp_max_envelope"] = disp[:, :asked].max(axis=1)
    res["deck_acc_max_envelope"] = acc[:, :asked].max(axis=1)
    deck_disp, deck_acc = disp[:, :asked].copy(), acc[:, :asked].copy()
    for arr in (*res.values(), deck_disp, deck_acc, *also):
        arr[~ok] = np.nan
    return {"peaks": res, "ok": ok, "deck_disp_max": deck_disp, "deck_acc_max": deck_acc,
            "points": np.array(points, dtype=float)}


def is_force_train(scenario: Scenario) -> bool:
    """True when the vehicle has no degrees of freedom: a train of moving constant forces.

    Parameters
    ----------
    scenario : the scenario
    """
    return scenario.vehicle.matrices.n_dofs == 0


def run_forces(scenarios: Sequence[Scenario], histories: bool = False,
               points: Sequence[float] = (0.5,),
               acceleration_band: float | str | None = None) -> BatchResult:
    """Moving-force trains through the exact modal solver, as a :class:`BatchResult`.

    The output step follows the solver settings as the kernel's step does: ``solver.dt``
    bounds it, ``solver.steps_per_period`` samples the fastest output rate (the highest
    mode or the fastest forcing); the free vibration is the kernel's (1 / f_1 by default).
    ``deck_acc_max`` sums every mode, as the kernel does, unless a band is given.

    Parameters
    ----------
    scenarios : the batch; every vehicle without degrees of freedom, one structure
    histories : also keep each scenario's time histories
    points : span fractions x / L of the deck output points
    acceleration_band : None (every mode), ``"en1990"`` or a band edge [Hz] of the modes
        ``deck_acc_max`` sums (``max_frequency`` of :func:`run_force_trains`)
    """
    first = scenarios[0]
    if any(s.structure() != first.structure() for s in scenarios[1:]):
        raise ValueError("scenarios of one batch must share one structure "
                         "(Scenario.structure())")
    pts, mid = output_points(points)
    r = run_force_trains(**force_train_arguments(scenarios), points=pts, histories=histories,
                         max_frequency=band_setting(acceleration_band, BAND_KEY))
    disp, acc, final = r["deck_disp_max"], r["deck_acc_max"], r["final_state"]
    tmd_peaks = r["tmd_stroke_max"].copy()
    ok = r["ok"] & np.isfinite(disp).all(axis=1) & np.isfinite(acc).all(axis=1) & \
        np.isfinite(tmd_peaks).all(axis=1) & np.isfinite(final).all(axis=1)
    nb = len(scenarios)
    none = np.full(nb, np.nan)
    vehicle = {"body_disp_max": none.copy(), "body_acc_max": none.copy(),
               "suspension_stroke_max": none.copy(), "actuator_force_max": np.zeros(nb),
               "body_acc_rms": none.copy()}
    result = _summary(scenarios, points, mid, disp, acc, vehicle, ok, (tmd_peaks,))
    result.update({"tmd_stroke_max": tmd_peaks, "final_state": final,
                   "body_peaks": np.full((nb, 0, 4), np.nan)})
    if histories:
        result.update(_force_histories(r, mid))
    defective = np.flatnonzero(~r["ok"])
    if defective.size:
        # a nearly defective deck + TMD matrix has no eigenbasis: those scenarios take
        # the kernel (RK4 on the span), so a force train fails only where the kernel would
        sub = [scenarios[i] for i in defective]
        try:
            check_kernel_band(sub, acceleration_band)
        except ConfigError:  # the kernel sums every mode: those stay NaN, ok False
            return BatchResult(**result)
        _splice(result, defective, run_kernel(sub, histories, points))  # no vehicle channels
    return BatchResult(**result)


def force_train_arguments(scenarios: Sequence[Scenario]) -> dict[str, object]:
    """The keyword arguments of :func:`run_force_trains` for a batch of force trains
    (without ``points``, ``histories`` and ``max_frequency``).

    Parameters
    ----------
    scenarios : the batch; every vehicle without degrees of freedom, one structure
    """
    first = scenarios[0]
    nb, n, m = len(scenarios), first.bridge.n_modes, len(first.tmds)
    width = max(s.vehicle.n_axles for s in scenarios)
    offset, load = np.zeros((nb, width)), np.zeros((nb, width))
    for b, s in enumerate(scenarios):
        offset[b, :s.vehicle.n_axles] = s.vehicle.offsets
        load[b, :s.vehicle.n_axles] = s.vehicle.loads
    tmd = {name: np.array([[getattr(t, name) for t in s.tmds] for s in scenarios],
                          dtype=float).reshape(nb, m)
           for name in ("span_fraction", "mass", "stiffness", "damping")}
    dt = np.array([np.inf if s.solver.dt is None else s.solver.dt for s in scenarios])
    deck = TrainDeck(
        length=np.array([s.bridge.length for s in scenarios]),
        flexural_rigidity=np.array([s.bridge.flexural_rigidity for s in scenarios]),
        mass_per_length=np.array([s.bridge.mass_per_length for s in scenarios]),
        damping_ratio=np.array([s.bridge.damping_ratios for s in scenarios]).reshape(nb, n))
    return dict(
        deck=deck, trains=Trains(np.array([s.vehicle.speed for s in scenarios]), offset, load),
        tmds=HangingTmds(tmd["span_fraction"], tmd["mass"], tmd["stiffness"], tmd["damping"]),
        free_vibration=np.array([s.free_vibration_time for s in scenarios]),
        dt=dt if np.isfinite(dt).any() else None,
        samples_per_period=np.array([s.solver.steps_per_period for s in scenarios]))


def _force_histories(r: dict, mid: int) -> dict:
    """BatchResult's history fields from :func:`run_force_trains`' (no body: zeros)."""
    zeros = [np.zeros_like(t) for t in r["time"]]
    return {
        "time": r["time"],
        "histories": {
            "midspan_disp": [h[:, mid].copy() for h in r["deck_disp"]],
            "midspan_acc": [h[:, mid].copy() for h in r["deck_acc"]],
            "body_disp": zeros, "body_acc": [z.copy() for z in zeros],
            "contact_disp": r["contact_disp"],
            "actuator_force": [z.copy() for z in zeros],
        },
        "tmd_disp": [h.T.copy() for h in r["tmd_disp"]],
    }


def _splice(result: dict, rows: np.ndarray, sub: BatchResult) -> None:
    """Overwrite ``rows`` of a BatchResult's fields (a dict) with the batch ``sub``."""
    for name, values in sub.peaks.items():
        result["peaks"][name][rows] = values
    for name in ("tmd_stroke_max", "ok", "final_state", "deck_disp_max", "deck_acc_max"):
        result[name][rows] = getattr(sub, name)
    if sub.time is not None:
        for k, b in enumerate(rows):
            result["time"][b] = sub.time[k]
            result["tmd_disp"][b] = sub.tmd_disp[k]
            for name, series in sub.histories.items():
                result["histories"][name][b] = series[k]


def _max(block: np.ndarray, nb: int, empty: float) -> np.ndarray:
    """Row maxima of a (B, k) block; ``empty`` where k = 0."""
    return block.max(axis=1) if block.shape[1] else np.full(nb, empty)
