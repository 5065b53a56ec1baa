"""Integrate a batch of scenarios in one compiled call."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vbi.engine import kernel
from vbi.engine.assemble import assemble, output_points
from vbi.engine.free import free_propagators
from vbi.engine.moving_force import run_force_trains
from vbi.engine.rough import run_rough, superposable
from vbi.engine.scenario import Scenario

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
        the peaks as above, TMD strokes [m], success flags, final states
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
              points: Sequence[float] = (0.5,)) -> BatchResult:
    """Integrate scenarios sharing one structure (Scenario.structure()) in one call.

    Vehicles without degrees of freedom (moving forces, HSLM-A trains, any axle list
    without bodies) go to the exact modal solver :func:`vbi.engine.moving_force.run_force_trains`,
    every other vehicle to the RK4 kernel; both give the same outputs.

    Parameters
    ----------
    scenarios : the batch, sharing one structure
    histories : also keep each scenario's time histories
    points : span fractions x / L of the deck output points (``deck_*_max``)
    """
    if scenarios and is_force_train(scenarios[0]):
        return run_forces(scenarios, histories, points)
    if scenarios and not histories and superposable(scenarios[0]):
        # a passive vehicle on a rough road: smooth run + road response (vbi.engine.rough)
        result = run_rough(scenarios, points)
        if result is not None:
            return result
    return run_kernel(scenarios, histories, points)


def run_kernel(scenarios: Sequence[Scenario], histories: bool = False,
               points: Sequence[float] = (0.5,)) -> BatchResult:
    """Integrate scenarios sharing one structure in the RK4 kernel (any vehicle).

    :func:`run_batch` sends vehicles with degrees of freedom here; tests call it to
    compare the kernel with the exact moving-force path.

    Parameters
    ----------
    scenarios : the batch, sharing one structure
    histories : also keep each scenario's time histories
    points : span fractions x / L of the deck output points
    """
    asm = assemble(scenarios, points)
    lay, st = asm.layout, asm.steps
    nb = len(scenarios)
    n_rows = int((st.n_on + st.n_free).max()) + 1 if histories else 1
    rows = nb if histories else 1
    out = kernel.Out(
        peaks=np.zeros((nb, lay.n_channels)), body_acc_rms=np.zeros((nb, lay.nbody)),
        final_state=np.zeros((nb, lay.size)), record=bool(histories),
        hist_t=np.full((rows, n_rows), np.nan), hist=np.full((rows, n_rows, kernel.N_HIST), np.nan),
        hist_tmd=np.full((rows, n_rows, lay.m), np.nan),
        hist_vehicle=np.full((rows, n_rows, lay.n_hist_vehicle), np.nan),
        hist_state=np.zeros((1, 1, 0)))
    fp = free_propagators(asm.arrays, lay.n, lay.m, st.dt_free, st.n_sub)
    free = kernel.Free(fp.index, fp.exact, fp.n_keep, fp.mu, fp.vinv, fp.vw, fp.gain, fp.vehicle)
    kernel.integrate_batch(lay, asm.deck, asm.car, asm.control, asm.convective, asm.mid,
                           st.kernel(), free, out)
    return kernel_result(scenarios, asm, out, points, histories)


def kernel_result(scenarios: Sequence[Scenario], asm, out: kernel.Out,
                  points: Sequence[float], histories: bool) -> BatchResult:
    """The :class:`BatchResult` of a batch from the kernel's outputs (peak channels, rms,
    final states and, with ``histories``, the history arrays), whoever filled them.

    Parameters
    ----------
    scenarios : the batch
    asm : its kernel inputs (vbi.engine.assemble.Assembled)
    out : the filled outputs (kernel.Out)
    points : span fractions x / L of the asked deck output points
    histories : whether ``out`` holds histories to return
    """
    lay, st = asm.layout, asm.steps
    nb = len(scenarios)
    peaks, final = out.peaks, out.final_state
    rms = out.body_acc_rms[:, 0] if lay.nbody else np.zeros(nb)
    ok = (np.isfinite(peaks).all(axis=1) & np.isfinite(final).all(axis=1)
          & np.isfinite(out.body_acc_rms).all(axis=1))
    tmd_peaks = peaks[:, lay.c_tmd:lay.c_tmd + lay.m].copy()
    disp = peaks[:, lay.c_disp:lay.c_disp + lay.p]
    acc = peaks[:, lay.c_acc:lay.c_acc + lay.p]
    body = peaks[:, lay.c_body:lay.c_body + 4 * lay.nbody].reshape(nb, lay.nbody, 4).copy()
    body[:, asm.car.body_dofs[:, 1] < 0, 2:] = np.nan
    asked = len(points)
    res = {
        "midspan_disp_max": disp[:, asm.mid].copy(),
        "midspan_acc_max": acc[:, asm.mid].copy(),
        "body_disp_max": body[:, 0, 0].copy() if lay.nbody else np.full(nb, np.nan),
        "body_acc_max": body[:, 0, 1].copy() if lay.nbody else np.full(nb, np.nan),
        "suspension_stroke_max": _max(peaks[:, lay.c_stroke:lay.c_stroke + lay.s], nb, np.nan),
        "actuator_force_max": _max(peaks[:, lay.c_force:lay.c_force + lay.s], nb, 0.0),
        "body_acc_rms": rms.copy() if lay.nbody else np.full(nb, np.nan),
    }
    static = np.array([s.bridge.static_midspan_deflection(s.vehicle.weight) for s in scenarios])
    res["daf"] = res["midspan_disp_max"] / static
    res["deck_disp_max_envelope"] = disp[:, :asked].max(axis=1)
    res["deck_acc_max_envelope"] = acc[:, :asked].max(axis=1)
    deck_disp = disp[:, :asked].copy()
    deck_acc = acc[:, :asked].copy()
    for name in res:
        res[name][~ok] = np.nan
    body_rms = out.body_acc_rms.copy()
    for arr in (tmd_peaks, deck_disp, deck_acc, body, body_rms):
        arr[~ok] = np.nan
    result = {"peaks": res, "tmd_stroke_max": tmd_peaks, "ok": ok, "final_state": final,
              "deck_disp_max": deck_disp, "deck_acc_max": deck_acc, "body_peaks": body,
              "points": np.array(points, dtype=float), "body_bounce_acc_rms": body_rms}
    if histories:
        length = st.n_on + st.n_free + 1
        result["time"] = [out.hist_t[b, : length[b]].copy() for b in range(nb)]
        result["histories"] = {
            name: [out.hist[b, : length[b], c].copy() for b in range(nb)]
            for c, name in enumerate(HISTORY_NAMES)
        }
        result["tmd_disp"] = [out.hist_tmd[b, : length[b]].T.copy() for b in range(nb)]
        columns = dict(zip(VEHICLE_HISTORY_NAMES, (
            slice(lay.h_bounce, lay.h_bounce_acc), slice(lay.h_bounce_acc, lay.h_contact),
            slice(lay.h_contact, lay.h_force), slice(lay.h_force, lay.n_hist_vehicle)), strict=True))
        result["vehicle_histories"] = {
            name: [out.hist_vehicle[b, : length[b], cols].copy() for b in range(nb)]
            for name, cols in columns.items()}
    return BatchResult(**result)


def is_force_train(scenario: Scenario) -> bool:
    """True when the vehicle has no degrees of freedom: a train of moving constant forces.

    Parameters
    ----------
    scenario : the scenario
    """
    return scenario.vehicle.matrices.n_dofs == 0


def run_forces(scenarios: Sequence[Scenario], histories: bool = False,
               points: Sequence[float] = (0.5,)) -> BatchResult:
    """Moving-force trains through the exact modal solver, as a :class:`BatchResult`.

    The output step follows the solver settings as the kernel's step does: ``solver.dt``
    bounds it, ``solver.steps_per_period`` samples the fastest output rate (the highest
    mode or the fastest forcing); the free vibration is the kernel's (1 / f_1 by default).
    ``deck_acc_max`` sums every mode, as the kernel does.

    Parameters
    ----------
    scenarios : the batch; every vehicle without degrees of freedom, one structure
    histories : also keep each scenario's time histories
    points : span fractions x / L of the deck output points
    """
    first = scenarios[0]
    if any(s.structure() != first.structure() for s in scenarios[1:]):
        raise ValueError("scenarios of one batch must share one structure "
                         "(Scenario.structure())")
    pts, mid = output_points(points)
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
    r = run_force_trains(
        length=np.array([s.bridge.length for s in scenarios]),
        flexural_rigidity=np.array([s.bridge.flexural_rigidity for s in scenarios]),
        mass_per_length=np.array([s.bridge.mass_per_length for s in scenarios]),
        damping_ratio=np.array([s.bridge.damping_ratios for s in scenarios]).reshape(nb, n),
        speed=np.array([s.vehicle.speed for s in scenarios]),
        axle_offset=offset, axle_load=load, tmd_span_fraction=tmd["span_fraction"],
        tmd_mass=tmd["mass"], tmd_stiffness=tmd["stiffness"], tmd_damping=tmd["damping"],
        points=pts, free_vibration=np.array([s.free_vibration_time for s in scenarios]),
        dt=dt if np.isfinite(dt).any() else None, histories=histories,
        samples_per_period=np.array([s.solver.steps_per_period for s in scenarios]))
    disp, acc, final = r["deck_disp_max"], r["deck_acc_max"], r["final_state"]
    tmd_peaks = r["tmd_stroke_max"].copy()
    ok = r["ok"] & np.isfinite(disp).all(axis=1) & np.isfinite(acc).all(axis=1) & \
        np.isfinite(tmd_peaks).all(axis=1) & np.isfinite(final).all(axis=1)
    asked = len(points)
    none = np.full(nb, np.nan)
    res = {
        "midspan_disp_max": disp[:, mid].copy(), "midspan_acc_max": acc[:, mid].copy(),
        "body_disp_max": none.copy(), "body_acc_max": none.copy(),
        "suspension_stroke_max": none.copy(), "actuator_force_max": np.zeros(nb),
        "body_acc_rms": none.copy(),
    }
    static = np.array([s.bridge.static_midspan_deflection(s.vehicle.weight) for s in scenarios])
    res["daf"] = res["midspan_disp_max"] / static
    res["deck_disp_max_envelope"] = disp[:, :asked].max(axis=1)
    res["deck_acc_max_envelope"] = acc[:, :asked].max(axis=1)
    deck_disp, deck_acc = disp[:, :asked].copy(), acc[:, :asked].copy()
    for arr in (*res.values(), tmd_peaks, deck_disp, deck_acc):
        arr[~ok] = np.nan
    result = {"peaks": res, "tmd_stroke_max": tmd_peaks, "ok": ok, "final_state": final,
              "deck_disp_max": deck_disp, "deck_acc_max": deck_acc,
              "body_peaks": np.full((nb, 0, 4), np.nan), "points": np.array(points, dtype=float)}
    if histories:
        result["time"] = r["time"]
        zeros = [np.zeros_like(t) for t in r["time"]]
        result["histories"] = {
            "midspan_disp": [h[:, mid].copy() for h in r["deck_disp"]],
            "midspan_acc": [h[:, mid].copy() for h in r["deck_acc"]],
            "body_disp": zeros, "body_acc": [z.copy() for z in zeros],
            "contact_disp": r["contact_disp"],
            "actuator_force": [z.copy() for z in zeros],
        }
        result["tmd_disp"] = [h.T.copy() for h in r["tmd_disp"]]
    defective = np.flatnonzero(~r["ok"])
    if defective.size:
        # a nearly defective deck + TMD matrix has no eigenbasis: those scenarios take
        # the kernel (RK4 on the span), so a force train fails only where the kernel would
        _splice(result, defective, run_kernel([scenarios[i] for i in defective], histories,
                                              points))
    return BatchResult(**result)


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
