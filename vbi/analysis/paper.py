"""The source paper's cases (Fig. 3, Fig. 8a-c at 90 m/s) and its reported numbers.

Reproduced with the verified engine, never tuned toward the paper: see
docs/reproduction.md for every difference and why.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import xarray as xr
from matplotlib.figure import Figure

from vbi.config import PAPER_TMD_DEVICES
from vbi.simulate import simulate

SPEED = 90.0  # m/s, the paper's Section 4

# Fig. 9-10 numbers as printed (body displacement, body acceleration, mid-span displacement)
PAPER_REPORTED: dict[str, dict[str, float]] = {
    "neither": {"body_disp_max": 4.45e-3, "body_acc_max": 0.1595, "midspan_disp_max": 10.4e-3},
    "tmd": {"body_disp_max": 2.73e-3, "body_acc_max": 0.075, "midspan_disp_max": 6.18e-3},
    "tmd_fuzzy": {"body_disp_max": 1.02e-3, "body_acc_max": 0.01378, "midspan_disp_max": 5.7e-3},
}
CASE_LABELS = {
    "neither": "Fig. 8a: no TMD, passive",
    "tmd": "Fig. 8c: paper TMDs, passive",
    "tmd_fuzzy": "Fig. 8b: paper TMDs + fuzzy (paper's suspension signal)",
    "tmd_fuzzy_body": "variant: paper TMDs + fuzzy on the body signal",
}
COMPARED = ("body_disp_max", "body_acc_max", "midspan_disp_max")
# the no-TMD and TMD-only curves nearly coincide: dash one so both stay visible
STYLES = {"neither": {"ls": "--", "lw": 2.0, "zorder": 3}, "tmd": {"lw": 1.2},
          "tmd_fuzzy": {"lw": 1.2}, "tmd_fuzzy_body": {"lw": 1.2}}


def case_config(case: str, n_modes: int = 2, histories: bool = True) -> dict[str, Any]:
    """Config of one of the paper's cases (see CASE_LABELS)."""
    tmd = {"name": "none", "devices": []}
    if case != "neither":
        tmd = {"name": "paper", "devices": PAPER_TMD_DEVICES}
    controller: dict[str, Any] = {"kind": "passive"}
    if case == "tmd_fuzzy":
        controller = {"kind": "fuzzy", "signal": "suspension"}
    elif case == "tmd_fuzzy_body":
        controller = {"kind": "fuzzy", "signal": "body"}
    elif case not in ("neither", "tmd"):
        raise ValueError(f"case={case!r}: unknown; known: {list(CASE_LABELS)}")
    return {"bridge": {"n_modes": n_modes}, "vehicle": {"speed": SPEED}, "tmd": tmd,
            "controller": controller, "output": {"histories": histories}}


def run_cases(n_modes: int = 2) -> dict[str, xr.Dataset]:
    """Every case of CASE_LABELS at 90 m/s, with histories."""
    return {case: simulate(case_config(case, n_modes)) for case in CASE_LABELS}


def comparison_table(results: dict[str, xr.Dataset]) -> pd.DataFrame:
    """Our peaks beside the paper's, one row per case and quantity."""
    rows = []
    for case, ds in results.items():
        for q in COMPARED:
            ours = float(ds[q])
            paper = PAPER_REPORTED.get(case, {}).get(q, np.nan)
            rows.append({"case": case, "description": CASE_LABELS[case], "quantity": q,
                         "units": ds[q].attrs["units"], "vbi": ours, "paper": paper,
                         "vbi / paper": ours / paper if np.isfinite(paper) else np.nan})
    return pd.DataFrame(rows)


def mode_count_study(modes: tuple[int, ...] = (2, 3, 8)) -> dict[int, xr.Dataset]:
    """Fig. 3: the no-TMD passive case at 90 m/s with n modes, with histories."""
    return {n: simulate(case_config("neither", n)) for n in modes}


def _axes(nrows: int, ncols: int = 1, size=(7.5, 3.0)) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(size[0] * ncols, size[1] * nrows), layout="constrained")
    return fig, np.atleast_1d(fig.subplots(nrows, ncols))


def _crossing(ax, ds: xr.Dataset) -> None:
    t_exit = float(ds.attrs.get("crossing_time", np.nan))
    if np.isfinite(t_exit):
        ax.axvline(t_exit, color="0.5", lw=0.8, ls="--")


def figure_mode_count(studies: dict[int, xr.Dataset]) -> Figure:
    """Mid-span deflection against time for several mode counts (the paper's Fig. 3)."""
    fig, (ax,) = _axes(1)
    for i, (n, ds) in enumerate(studies.items()):
        ax.plot(ds["time"], 1e3 * ds["midspan_disp"], ls=("-", "--", ":")[i % 3], lw=1.6,
                label=f"n = {n} "
                f"(peak {1e3 * float(ds['midspan_disp_max']):.2f} mm)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("mid-span deflection [mm]")
    ax.set_title(f"Mode count, no TMD, passive, v = {SPEED:g} m/s (cf. paper Fig. 3)")
    ax.axvline(100.0 / SPEED, color="0.5", lw=0.8, ls="--", label="vehicle leaves")
    ax.legend()
    return fig


def figure_vehicle(results: dict[str, xr.Dataset]) -> Figure:
    """Body displacement and acceleration of each case (the paper's Fig. 9a-b)."""
    fig, axes = _axes(2)
    for case, ds in results.items():
        style = STYLES.get(case, {})
        axes[0].plot(ds["time"], 1e3 * ds["body_disp"], label=CASE_LABELS[case], **style)
        axes[1].plot(ds["time"], ds["body_acc"], label=CASE_LABELS[case], **style)
    axes[0].set_ylabel("body displacement [mm]")
    axes[1].set_ylabel("body acceleration [m/s^2]")
    for ax in axes:
        ax.axvline(100.0 / SPEED, color="0.5", lw=0.8, ls="--")
        ax.set_xlabel("time [s]")
    axes[0].set_title(f"Vehicle body, v = {SPEED:g} m/s (cf. paper Fig. 9)")
    axes[0].legend(fontsize=8)
    return fig


def figure_bridge(results: dict[str, xr.Dataset], tmd_case: str = "tmd_fuzzy") -> Figure:
    """Mid-span deflection of each case and the TMD displacements of one (Fig. 10a-b)."""
    fig, axes = _axes(2)
    for case, ds in results.items():
        axes[0].plot(ds["time"], 1e3 * ds["midspan_disp"], label=CASE_LABELS[case],
                     **STYLES.get(case, {}))
    ds = results[tmd_case]
    names = {0: "Left L/4", 1: "Mid L/2", 2: "Right 3L/4"}
    for k in ds["tmd_index"].values:
        axes[1].plot(ds["time"], 1e3 * ds["tmd_disp"].sel(tmd_index=k), label=names.get(int(k)))
    axes[0].set_ylabel("mid-span deflection [mm]")
    axes[1].set_ylabel("TMD displacement [mm]")
    axes[1].set_title(f"TMDs, {CASE_LABELS[tmd_case]}")
    for ax in axes:
        ax.axvline(100.0 / SPEED, color="0.5", lw=0.8, ls="--")
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=8)
    axes[0].set_title(f"Bridge, v = {SPEED:g} m/s (cf. paper Fig. 10)")
    return fig


CONTROLLER_VARIANTS: dict[str, dict[str, Any]] = {
    "passive": {"kind": "passive"},
    "fuzzy (suspension)": {"kind": "fuzzy", "signal": "suspension"},
    "fuzzy (body)": {"kind": "fuzzy", "signal": "body"},
    "skyhook": {"kind": "skyhook"},
    "pd (suspension)": {"kind": "pd", "signal": "suspension"},
    "pd (body)": {"kind": "pd", "signal": "body"},
}


def controller_table() -> pd.DataFrame:
    """Every controller variant, with and without the paper's TMDs, at 90 m/s."""
    rows = []
    for name, ctrl in CONTROLLER_VARIANTS.items():
        for tmd in ("none", "paper"):
            ds = simulate({"controller": ctrl, "vehicle": {"speed": SPEED},
                           "tmd": {"name": tmd,
                                   "devices": PAPER_TMD_DEVICES if tmd == "paper" else []}})
            rows.append({
                "controller": name, "tmd": tmd,
                "body_disp_max [mm]": 1e3 * float(ds["body_disp_max"]),
                "body_acc_max [m/s^2]": float(ds["body_acc_max"]),
                "midspan_disp_max [mm]": 1e3 * float(ds["midspan_disp_max"]),
                "suspension_stroke_max [mm]": 1e3 * float(ds["suspension_stroke_max"]),
                "actuator_force_max [N]": float(ds["actuator_force_max"]),
            })
    return pd.DataFrame(rows)
