"""``vbi-report``: figures, a critical-speed table and a Markdown summary for a sweep store.

Usage::

    vbi-report STORE [--out DIR] [--var daf midspan_acc_max ...] [--speed-dim speed]
               [--map X Y] [--sel DIM=VALUE ...] [--min-prominence 0.01]

Writes into DIR (default ``<store parent>/report/<store name without .zarr>``):

- ``curves_<var>.png``: response versus speed, analytic critical speeds marked;
- ``map_<var>_<x>_<y>.png``: peak maps (speed x first other dim; first two non-speed
  dims, max over speed) - or the one map given with ``--map``;
- ``reduction_<var>_<dim>_<on>_vs_<off>.png``: percent reduction against the
  ``passive`` controller and the ``none`` TMD layout, where those dims exist;
- ``critical_speeds.csv``: every detected peak (``vbi.analysis.critical_speed_table``);
- ``summary.md``: store facts, the critical-speed table, the figure list.

Bad input (not a store, missing variable, unknown dimension or label) prints one
line on stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import pandas as pd
import xarray as xr

from vbi.analysis import (
    StoreError,
    critical_speed_table,
    markdown_table,
    open_store,
    peak_response_map,
    reduction_map,
)
from vbi.analysis._validate import match_label, require_dim, require_var, sweep_dims
from vbi.analysis.plots import (
    plot_critical_speed_curves,
    plot_map,
    plot_reduction_map,
    save_figure,
)

PROG = "vbi-report"
MAIN_VARIABLES = ("daf", "midspan_acc_max", "body_acc_max")
#: Baseline option per group dimension, for reduction maps.
BASELINES = {"controller": "passive", "tmd": "none"}
MAX_SUMMARY_ROWS = 200


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line on stderr, exit status 2."""

    def error(self, message: str) -> NoReturn:
        _fail(message)


def _fail(message: str) -> NoReturn:
    text = " ".join(str(message).split())
    print(f"{PROG}: error: {text}", file=sys.stderr)
    raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface of ``vbi-report``."""
    parser = _Parser(
        prog=PROG, description="Figures, critical-speed table and summary for a vbi sweep store."
    )
    parser.add_argument("store", type=Path, help="sweep store (Zarr directory)")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output directory (default: <store parent>/report/<store name>)",
    )
    parser.add_argument(
        "--var",
        nargs="+",
        default=None,
        metavar="VAR",
        help=f"variables to report (default: those of {', '.join(MAIN_VARIABLES)}"
        " present in the store)",
    )
    parser.add_argument(
        "--speed-dim",
        default=None,
        help="speed dimension (default: speed; curves and critical speeds are "
        "skipped if the store has none)",
    )
    parser.add_argument(
        "--map",
        nargs=2,
        default=None,
        metavar=("X", "Y"),
        help="draw only this peak map (x and y dimensions)",
    )
    parser.add_argument(
        "--sel",
        action="append",
        default=[],
        metavar="DIM=VALUE",
        help="select one label of a dimension everywhere (repeatable)",
    )
    parser.add_argument(
        "--min-prominence",
        type=float,
        default=0.01,
        help="ignore local maxima whose prominence is below this fraction of "
        "the curve's maximum (default: 0.01)",
    )
    parser.add_argument("--dpi", type=int, default=120, help="PNG resolution (default: 120)")
    return parser


def default_out_dir(store: Path) -> Path:
    """``<store parent>/report/<store name>`` with a ``.zarr`` suffix dropped."""
    store = Path(store).resolve()
    name = store.stem if store.suffix == ".zarr" else store.name
    return store.parent / "report" / name


def _parse_sel(items: Sequence[str]) -> dict[str, str]:
    sel: dict[str, str] = {}
    for item in items:
        dim, sep, value = item.partition("=")
        if not sep or not dim or not value:
            raise ValueError(f"--sel expects DIM=VALUE, got {item!r}")
        sel[dim.strip()] = value.strip()
    return sel


def _slug(*parts: Any) -> str:
    return "_".join(re.sub(r"[^A-Za-z0-9._-]+", "-", str(p)).strip("-") for p in parts)


@dataclass
class Plan:
    """What the report will draw, validated against the store before any work starts."""

    variables: list[str]
    speed_dim: str | None
    sel: dict[str, Any]
    maps: list[tuple[str, str]]
    reductions: list[tuple[str, Any, Any]]
    dims: list[str] = field(default_factory=list)


def make_plan(
    ds: xr.Dataset,
    variables: Sequence[str] | None,
    speed_dim: str,
    speed_dim_given: bool,
    map_dims: Sequence[str] | None,
    sel: dict[str, str],
) -> Plan:
    """Check every name against the store and decide which figures to draw.

    Raises
    ------
    ValueError
        For an unknown variable, dimension or label (one line, naming it).
    """
    if variables is None:
        variables = [v for v in MAIN_VARIABLES if v in ds.data_vars]
        if not variables:
            raise StoreError(
                f"the store has none of the main variables {', '.join(MAIN_VARIABLES)}"
                f"; pass --var (it has: {', '.join(map(str, ds.data_vars))})"
            )
    first = require_var(ds, variables[0])
    for var in variables:
        require_var(ds, var)
    dims = sweep_dims(ds)
    labels = {}
    for dim, value in sel.items():
        require_dim(first, dim)
        labels[dim] = match_label(first, dim, value)
    if speed_dim in labels:
        raise ValueError(f"--sel cannot select the speed dimension {speed_dim!r}")
    if speed_dim not in first.dims:
        if speed_dim_given:
            require_dim(first, speed_dim)
        speed: str | None = None
    else:
        speed = speed_dim
    free = [d for d in dims if d in first.dims and d not in labels and d != speed]
    # numerical-resolution dims go last: they are selected at their best value in maps
    free.sort(key=lambda d: d == "n_modes")
    maps: list[tuple[str, str]] = []
    if map_dims is not None:
        x, y = map_dims
        for d in (x, y):
            require_dim(first, d)
        if x == y or x in labels or y in labels:
            raise ValueError(f"--map needs two different, unselected dimensions, got {x} {y}")
        maps.append((x, y))
    else:
        if speed is not None and free:
            maps.append((speed, free[0]))
        if len(free) >= 2:
            maps.append((free[0], free[1]))
    reductions = []
    for dim, base in BASELINES.items():
        if dim in free:
            options = [str(v) for v in first[dim].values]
            if base in options:
                reductions.extend((dim, opt, base) for opt in options if opt != base)
    return Plan(list(variables), speed, labels, maps, reductions, dims)


def _auto_sel(ds: xr.Dataset, var: str, keep: Sequence[str], plan: Plan) -> dict[str, Any]:
    """User selection plus n_modes at its largest value when n_modes is not drawn."""
    sel = dict(plan.sel)
    da = ds[var]
    if "n_modes" in da.dims and "n_modes" not in keep and "n_modes" not in sel:
        sel["n_modes"] = int(np.max(da["n_modes"].values))
    return sel


def _reduction_axes(ds: xr.Dataset, var: str, dim: str, plan: Plan) -> list[str]:
    others = [
        d
        for d in ds[var].dims
        if d in plan.dims and d != dim and d not in plan.sel and d != "n_modes"
    ]
    axes = []
    if plan.speed_dim is not None:
        axes.append(plan.speed_dim)
    preferred = [d for d in others if d in BASELINES] + [d for d in others if d not in BASELINES]
    axes.extend(d for d in preferred if d not in axes)
    return axes[:2]


def write_figures(ds: xr.Dataset, plan: Plan, out: Path, dpi: int = 120) -> list[Path]:
    """Draw and save every planned figure; returns the PNG paths in order."""
    files: list[Path] = []
    for var in plan.variables:
        if plan.speed_dim is not None:
            fig = plot_critical_speed_curves(ds, var, plan.speed_dim, sel=plan.sel or None)
            files.append(save_figure(fig, out / f"curves_{_slug(var)}.png", dpi))
        for x, y in plan.maps:
            sel = _auto_sel(ds, var, (x, y), plan)
            da = peak_response_map(ds, var, x, y, **sel)
            files.append(save_figure(plot_map(da), out / f"map_{_slug(var, x, y)}.png", dpi))
        for dim, on, off in plan.reductions:
            axes = _reduction_axes(ds, var, dim, plan)
            keep = [dim, *axes]
            sel = _auto_sel(ds, var, keep, plan)
            x, y = [*axes, None, None][:2]
            red = reduction_map(ds, var, dim, on, off, x=x, y=y, **sel)
            if red.ndim == 0:
                continue
            name = f"reduction_{_slug(var, dim, on)}_vs_{_slug(off)}.png"
            files.append(save_figure(plot_reduction_map(red), out / name, dpi))
    return files


def critical_speeds(ds: xr.Dataset, plan: Plan, min_prominence: float) -> pd.DataFrame:
    """The critical-speed table of every reported variable, concatenated."""
    if plan.speed_dim is None:
        return pd.DataFrame()
    view = ds.sel(plan.sel) if plan.sel else ds
    tables = [
        critical_speed_table(view, var, plan.speed_dim, min_prominence=min_prominence)
        for var in plan.variables
    ]
    return pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()


def _status_line(ds: xr.Dataset) -> str:
    if "status" not in ds.variables:
        return "- scenarios: no `status` variable (a single result?)"
    status = np.asarray(ds["status"].values)
    counts = {
        name: int(np.sum(status == code)) for code, name in enumerate(("pending", "done", "failed"))
    }
    return (
        f"- scenarios: {status.size} ({counts['done']} done, {counts['failed']} failed, "
        f"{counts['pending']} pending)"
    )


def _summary_rows(ds: xr.Dataset, table: pd.DataFrame, var: str, speed_dim: str) -> pd.DataFrame:
    part = table[table["variable"] == var]
    dims = [c for c in part.columns if c in ds.dims and c != speed_dim]
    units = ds[var].attrs.get("units", "")

    def nearest(row: pd.Series, d: str) -> str:
        if pd.isna(row[f"{d}_mode"]):
            return ""
        return (
            f"j={row[f'{d}_mode']}: {row[f'{d}_speed']:.2f} m/s ({100 * row[f'{d}_offset']:+.1f} %)"
        )

    return pd.DataFrame(
        {
            **{d: part[d] for d in dims},
            f"{speed_dim} [m/s]": part[speed_dim],
            "alpha": part["alpha"],
            f"peak [{units}]" if units else "peak": part["value"],
            "global max": part["is_global"],
            "nearest 2 f_j L": [nearest(r, "paper") for _, r in part.iterrows()],
            "nearest 2 f_j L / j": [nearest(r, "resonance") for _, r in part.iterrows()],
            "at range end": part["at_edge"],
        }
    )


def write_summary(
    ds: xr.Dataset, store: Path, plan: Plan, table: pd.DataFrame, figures: Sequence[Path], out: Path
) -> Path:
    """Write ``summary.md``: store facts, critical speeds per variable, figure list."""
    lines = [
        f"# vbi report: {store.name}",
        "",
        f"- store: `{store}`",
        f"- vbi version: {ds.attrs.get('vbi_version', 'unknown')}",
        f"- fingerprint: `{ds.attrs.get('fingerprint', 'unknown')}`",
        "- dimensions: " + (", ".join(f"{d} ({ds.sizes[d]})" for d in plan.dims) or "none"),
        _status_line(ds),
    ]
    if plan.sel:
        lines.append("- selection: " + ", ".join(f"{k}={v}" for k, v in plan.sel.items()))
    lines += [
        "",
        "Maps take the maximum over dimensions not drawn (worst case), except "
        "`n_modes`, which is taken at its largest value. Failed and pending scenarios "
        "are left out.",
        "",
        "## Critical speeds",
        "",
    ]
    if plan.speed_dim is None or table.empty:
        lines += ["No speed dimension or no peaks: no critical speeds detected.", ""]
        scalars = [v for v in ds.data_vars if ds[v].ndim == 0 and v != "status"]
        if scalars:
            lines += [
                "## Peak values",
                "",
                markdown_table(
                    pd.DataFrame(
                        {
                            "variable": scalars,
                            "value": [float(ds[v].values) for v in scalars],
                            "units": [ds[v].attrs.get("units", "") for v in scalars],
                            "meaning": [ds[v].attrs.get("long_name", "") for v in scalars],
                        }
                    )
                ),
            ]
    else:
        lines += [
            "Local maxima of each response versus speed (3-point parabola refinement), "
            "with alpha = v / (2 f1 L) and the nearest analytic critical speed by both "
            "definitions: the paper's 2 f_j L and the single-load resonance 2 f_j L / j. "
            "All peaks are in `critical_speeds.csv`.",
            "",
        ]
        for var in plan.variables:
            rows = _summary_rows(ds, table, var, plan.speed_dim)
            long_name = ds[var].attrs.get("long_name", var)
            lines += [f"### `{var}` ({long_name})", ""]
            if rows.empty:
                lines += ["No peaks (all scenarios failed or pending?).", ""]
                continue
            shown = rows.head(MAX_SUMMARY_ROWS)
            lines.append(markdown_table(shown))
            if len(rows) > len(shown):
                lines += [f"({len(rows) - len(shown)} more rows in `critical_speeds.csv`)", ""]
    lines += ["## Figures", ""]
    lines += [f"- [{f.name}]({f.name})" for f in figures] or ["(none)"]
    lines += ["", "## Files", "", "- `critical_speeds.csv`: every detected peak", ""]
    path = out / "summary.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def run(args: argparse.Namespace) -> Path:
    """Validate everything, then write the report; returns the output directory."""
    ds = open_store(args.store)
    speed_dim = args.speed_dim if args.speed_dim is not None else "speed"
    plan = make_plan(
        ds, args.var, speed_dim, args.speed_dim is not None, args.map, _parse_sel(args.sel)
    )
    out = args.out if args.out is not None else default_out_dir(args.store)
    out.mkdir(parents=True, exist_ok=True)
    table = critical_speeds(ds, plan, args.min_prominence)
    table.to_csv(out / "critical_speeds.csv", index=False)
    figures = write_figures(ds, plan, out, args.dpi)
    write_summary(ds, Path(args.store), plan, table, figures, out)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``vbi-report``.

    Returns 0 on success; raises ``SystemExit(2)`` after one line on stderr for bad
    input (not a store, missing variable, unknown dimension or label, unwritable
    output directory).
    """
    args = build_parser().parse_args(None if argv is None else list(argv))
    try:
        out = run(args)
    except (ValueError, OSError) as exc:  # StoreError is a ValueError
        _fail(str(exc))
    print(f"{PROG}: wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
