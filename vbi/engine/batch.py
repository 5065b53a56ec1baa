"""Integrate a batch of scenarios in one compiled call."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vbi.engine import kernel
from vbi.engine.assemble import assemble
from vbi.engine.free import free_propagators
from vbi.engine.scenario import Scenario
from vbi.errors import ConfigError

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

    ``points``: span fractions x / L of the deck output points (``deck_*_max``).
    """
    require_smooth(scenarios)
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
        hist_vehicle=np.full((rows, n_rows, lay.n_hist_vehicle), np.nan))
    fp = free_propagators(asm.arrays, lay.n, lay.m, st.dt_free, st.n_sub)
    free = kernel.Free(fp.index, fp.exact, fp.n_keep, fp.mu, fp.vinv, fp.vw, fp.gain, fp.vehicle)
    kernel.integrate_batch(lay, asm.deck, asm.car, asm.control, asm.convective, asm.mid,
                           st.kernel(), free, out)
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


def _max(block: np.ndarray, nb: int, empty: float) -> np.ndarray:
    """Row maxima of a (B, k) block; ``empty`` where k = 0."""
    return block.max(axis=1) if block.shape[1] else np.full(nb, empty)


def require_smooth(scenarios: Sequence[Scenario]) -> None:
    """Refuse road profiles until the contact rides them (issue 10, part 2): a rough road
    must never silently give smooth-road numbers."""
    for s in scenarios:
        if s.road.kind != "smooth":
            raise ConfigError("road.kind", s.road.kind, "the engine does not ride road profiles "
                              "yet; only road=smooth runs (see docs/roughness.md)")
