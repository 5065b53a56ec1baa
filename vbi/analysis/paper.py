"""The source paper's cases (Fig. 3, Fig. 8a-c at 90 m/s) and its reported numbers.

Reproduced with the verified engine, never tuned toward the paper: see
docs/reproduction.md for every difference and why.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import xarray as xr
import yaml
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
#: Legend text of each case in the figures: what it is, not which paper figure shows its
#: layout (the figures are titled after the paper's Fig. 3, 9 and 10).
LEGEND = {
    "neither": "no TMD, passive",
    "tmd": "paper TMDs, passive",
    "tmd_fuzzy": "paper TMDs + fuzzy (paper's suspension signal)",
    "tmd_fuzzy_body": "paper TMDs + fuzzy (body signal)",
}
COMPARED = ("body_disp_max", "body_acc_max", "midspan_disp_max")
# the no-TMD curve is a wide light band under the others: a curve that coincides with it
# (the TMDs barely act on a 1.1 s crossing) stays visible on top of it, dashed
STYLES = {
    "neither": {"color": "0.72", "lw": 4.0, "zorder": 1},
    "tmd": {"color": "#D55E00", "ls": (0, (5, 3)), "lw": 1.4, "zorder": 3},
    "tmd_fuzzy": {"color": "#0072B2", "lw": 2.2, "zorder": 2},
    "tmd_fuzzy_body": {"color": "#009E73", "ls": "-.", "lw": 1.3, "zorder": 4},
}
LEAVES = "vehicle leaves the span (t = L / v)"
# n = 3 and n = 8 nearly coincide: a wide light band with a dark dotted line on it
MODE_STYLES = (
    {"color": "#0072B2", "lw": 1.5, "zorder": 2},
    {"color": "#E69F00", "lw": 4.0, "alpha": 0.6, "zorder": 1},
    {"color": "0.1", "lw": 1.3, "ls": (0, (2, 2)), "zorder": 3},
)


def case_config(case: str, n_modes: int = 2, histories: bool = True) -> dict[str, Any]:
    """Config of one of the paper's cases (see CASE_LABELS).

    Parameters
    ----------
    case : one of CASE_LABELS
    n_modes : bridge modes kept
    histories : whether the time histories are kept
    """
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
    """Every case of CASE_LABELS at 90 m/s, with histories.

    Parameters
    ----------
    n_modes : bridge modes kept
    """
    return {case: simulate(case_config(case, n_modes)) for case in CASE_LABELS}


def comparison_table(results: dict[str, xr.Dataset]) -> pd.DataFrame:
    """Our peaks beside the paper's, one row per case and quantity.

    Parameters
    ----------
    results : case -> its dataset (:func:`run_cases`)
    """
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
    """Fig. 3: the no-TMD passive case at 90 m/s with n modes, with histories.

    Parameters
    ----------
    modes : the mode counts
    """
    return {n: simulate(case_config("neither", n)) for n in modes}


def _axes(nrows: int, ncols: int = 1, size=(10.0, 3.0)) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(size[0] * ncols, size[1] * nrows), layout="constrained")
    return fig, np.atleast_1d(fig.subplots(nrows, ncols))


def _exit_time(ds: xr.Dataset) -> float:
    """t = L / v [s] of one case, from the span and speed its dataset was run with."""
    config = yaml.safe_load(ds.attrs["config"])
    return config["bridge"]["length"] / config["vehicle"]["speed"]


def _leaves(ax, ds: xr.Dataset) -> None:
    """The moment the vehicle leaves the span, with its legend entry."""
    ax.axvline(_exit_time(ds), color="0.35", lw=0.9, ls=":", label=LEAVES)


def _label(case: str, results: dict[str, xr.Dataset], series: str, scale: float,
           units: str) -> str:
    """Legend text; a curve within 2 % of the no-TMD one says so, with the largest gap."""
    text = LEGEND[case]
    if case == "neither" or "neither" not in results:
        return text
    ours = scale * np.asarray(results[case][series].values, float)
    base = scale * np.asarray(results["neither"][series].values, float)
    if ours.shape != base.shape:
        return text
    gap = float(np.max(np.abs(ours - base)))
    if gap <= 0.02 * float(np.max(np.abs(base))):
        text += f" (on the no-TMD curve: max |diff| {gap:.2g} {units})"
    return text


def figure_mode_count(studies: dict[int, xr.Dataset]) -> Figure:
    """Mid-span deflection against time for several mode counts (the paper's Fig. 3).

    Parameters
    ----------
    studies : mode count -> its dataset (:func:`mode_count_study`)
    """
    fig, (ax,) = _axes(1)
    for i, (n, ds) in enumerate(studies.items()):
        ax.plot(ds["time"], 1e3 * ds["midspan_disp"], **MODE_STYLES[i % len(MODE_STYLES)],
                label=f"n = {n} "
                f"(peak {1e3 * float(ds['midspan_disp_max']):.2f} mm)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("mid-span deflection [mm]")
    ax.set_title(f"Mode count, no TMD, passive, v = {SPEED:g} m/s (cf. paper Fig. 3)")
    _leaves(ax, next(iter(studies.values())))
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return fig


def figure_vehicle(results: dict[str, xr.Dataset]) -> Figure:
    """Body displacement and acceleration of each case (the paper's Fig. 9a-b).

    Parameters
    ----------
    results : case -> its dataset (:func:`run_cases`)
    """
    fig, axes = _axes(2)
    for case, ds in results.items():
        style = STYLES.get(case, {})
        axes[0].plot(ds["time"], 1e3 * ds["body_disp"],
                     label=_label(case, results, "body_disp", 1e3, "mm"), **style)
        axes[1].plot(ds["time"], ds["body_acc"],
                     label=_label(case, results, "body_acc", 1.0, "m/s^2"), **style)
    axes[0].set_ylabel("body displacement [mm]")
    axes[1].set_ylabel("body acceleration [m/s^2]")
    for ax in axes:
        _leaves(ax, next(iter(results.values())))
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    axes[0].set_title(f"Vehicle body, v = {SPEED:g} m/s (cf. paper Fig. 9)")
    return fig


def figure_bridge(results: dict[str, xr.Dataset], tmd_case: str = "tmd_fuzzy") -> Figure:
    """Mid-span deflection of each case and the TMD displacements of one (Fig. 10a-b).

    Parameters
    ----------
    results : case -> its dataset (:func:`run_cases`)
    tmd_case : the case whose TMD displacements are drawn
    """
    fig, axes = _axes(2)
    for case, ds in results.items():
        axes[0].plot(ds["time"], 1e3 * ds["midspan_disp"],
                     label=_label(case, results, "midspan_disp", 1e3, "mm"),
                     **STYLES.get(case, {}))
    ds = results[tmd_case]
    names = {0: "Left L/4", 1: "Mid L/2", 2: "Right 3L/4"}
    for k in ds["tmd_index"].values:
        axes[1].plot(ds["time"], 1e3 * ds["tmd_disp"].sel(tmd_index=k), label=names.get(int(k)))
    axes[0].set_ylabel("mid-span deflection [mm]")
    axes[1].set_ylabel("TMD displacement [mm]")
    axes[1].set_title(f"TMDs, {LEGEND[tmd_case]}")
    for ax in axes:
        _leaves(ax, ds)
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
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
