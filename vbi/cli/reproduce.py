"""``vbi-reproduce``: the source paper's cases as figures and tables.

Usage::

    vbi-reproduce [--out DIR] [--modes 2]

Writes into DIR (default ``results/reproduce``): ``fig3_mode_count.png`` (n = 2, 3, 8),
``fig9_vehicle.png`` and ``fig10_bridge.png`` (neither / TMD / TMD + fuzzy at 90 m/s, in
the manner of the paper's Fig. 9-10), ``comparison.csv`` / ``comparison.md`` (our peaks
beside the paper's) and ``controllers.csv`` / ``controllers.md`` (every controller with
and without TMDs). docs/reproduction.md explains the differences.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from vbi.analysis import markdown_table
from vbi.analysis.paper import (
    comparison_table,
    controller_table,
    figure_bridge,
    figure_mode_count,
    figure_vehicle,
    mode_count_study,
    run_cases,
)
from vbi.errors import ConfigError


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``vbi-reproduce``: the paper's cases, figures and tables.

    Parameters
    ----------
    argv : the arguments after the program name (None: ``sys.argv``)
    """
    parser = argparse.ArgumentParser(prog="vbi-reproduce", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/reproduce", help="output folder")
    parser.add_argument("--modes", type=int, default=2, help="modes for Fig. 8-10 (default 2)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    try:
        results = run_cases(args.modes)
        studies = mode_count_study()
    except ConfigError as err:
        print(f"vbi-reproduce: error: {err}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    figure_mode_count(studies).savefig(out / "fig3_mode_count.png", dpi=120)
    figure_vehicle(results).savefig(out / "fig9_vehicle.png", dpi=120)
    figure_bridge(results).savefig(out / "fig10_bridge.png", dpi=120)
    comp = comparison_table(results)
    comp.to_csv(out / "comparison.csv", index=False)
    (out / "comparison.md").write_text(markdown_table(comp) + "\n")
    ctrl = controller_table()
    ctrl.to_csv(out / "controllers.csv", index=False)
    (out / "controllers.md").write_text(markdown_table(ctrl) + "\n")
    print(markdown_table(comp))
    print(f"\nvbi-reproduce: wrote figures and tables to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
