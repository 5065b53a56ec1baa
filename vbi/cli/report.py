"""``vbi-report``: figures, a critical-speed table and a Markdown summary for a sweep store.

Usage::

    vbi-report STORE [--out DIR] [--var daf midspan_acc_max ...] [--speed-dim speed]
               [--map X Y] [--sel DIM=VALUE ...] [--min-prominence 0.01]
               [--limit [VAR=]VALUE ...] [--format png,svg,pdf] [--dpi 120]

Writes into DIR (default ``<store parent>/report/<store name without .zarr>``), all
or nothing (a temporary folder beside DIR, renamed at the end):

- ``curves_<var>``: response versus speed, one panel per n_modes, critical speeds as
  top-axis ticks, an alpha axis, pending/failed scenarios shaded;
- ``envelope_<var>``: worst case over the other dims; ``convergence_<var>``: the peak
  against n_modes;
- ``map_<var>_speed_<d>``: speed x every swept numeric dim (n_modes first);
  ``map_<var>_<d1>_<d2>``: two option dims, values written in the cells - or the one
  map given with ``--map``;
- ``reduction_<var>_<dim>_<on>_vs_<off>``: change [%] against the ``passive``
  controller and the ``none`` TMD layout, where those dims exist;
- ``critical_speeds.csv``: every detected peak (``vbi.analysis.critical_speed_table``);
- ``summary.md``: store facts, coverage, the critical-speed table, the figure list;
- ``index.html``: every figure with its caption; ``figures.json``: what each shows.

Every decision lives in :mod:`vbi.analysis.report`; this module parses arguments and
prints. Bad input (not a store, missing variable, unknown dimension or label, a numeric axis
that cannot be drawn) prints one line on stderr and exits with status 2, before
anything is written.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from vbi.analysis import open_store
from vbi.analysis.report import (
    DEFAULT_LIMIT_VAR,
    FORMATS,
    MAIN_VARIABLES,
    default_out_dir,
    make_plan,
    parse_selection,
    write_report,
)

__all__ = ["build_parser", "default_out_dir", "main", "run"]

PROG = "vbi-report"


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line on stderr, exit status 2."""

    def error(self, message: str) -> NoReturn:
        _fail(message)


def _fail(message: str) -> NoReturn:
    text = " ".join(str(message).split())
    print(f"{PROG}: error: {text}", file=sys.stderr)
    raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface of ``vbi-report`` (argument parsing only)."""
    parser = _Parser(
        prog=PROG, description="Figures, critical-speed table and summary for a vbi sweep store."
    )
    parser.add_argument("store", help="sweep store (Zarr directory, or a URL: file://, "
                        "s3://, gs://)")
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
    parser.add_argument(
        "--limit",
        action="append",
        default=[],
        metavar="[VAR=]VALUE",
        help=f"draw a limit line, e.g. 3.5 (for {DEFAULT_LIMIT_VAR}, m/s^2) or "
        "daf=1.5 (repeatable)",
    )
    parser.add_argument(
        "--format",
        default="png",
        metavar="FMT[,FMT]",
        help=f"figure formats, comma-separated from {','.join(FORMATS)} (default: png)",
    )
    parser.add_argument("--dpi", type=int, default=120, help="PNG resolution (default: 120)")
    return parser


def run(args: argparse.Namespace) -> Path:
    """Validate everything, then write the report; returns the output directory.

    Parameters
    ----------
    args : the parsed command line (:func:`build_parser`)
    """
    ds = open_store(args.store)
    speed_dim = args.speed_dim if args.speed_dim is not None else "speed"
    plan = make_plan(
        ds, args.var, speed_dim, args.speed_dim is not None, args.map,
        parse_selection(args.sel), args.limit, args.format,
    )
    out = args.out if args.out is not None else default_out_dir(args.store)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: exists and is not a directory")
    return write_report(ds, Path(args.store), plan, out.resolve(), args.min_prominence, args.dpi)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``vbi-report``.

    Parameters
    ----------
    argv : the arguments after the program name (None: ``sys.argv``)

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
