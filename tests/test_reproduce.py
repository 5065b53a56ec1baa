"""vbi-reproduce writes the paper's figures (Fig. 3, 9, 10 manner) and a table of our
peaks beside the paper's; the table's rows are the engine's numbers for each case."""

import pandas as pd
import pytest

import vbi
from vbi.analysis.paper import PAPER_REPORTED, case_config
from vbi.cli.reproduce import main


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    assert main(["--out", str(out)]) == 0
    return out


def test_figures_and_tables_written(reproduced):
    for name in ("fig3_mode_count.png", "fig9_vehicle.png", "fig10_bridge.png",
                 "comparison.csv", "comparison.md", "controllers.csv", "controllers.md"):
        path = reproduced / name
        assert path.exists() and path.stat().st_size > 500, name


def test_comparison_table_has_engine_and_paper_numbers(reproduced):
    table = pd.read_csv(reproduced / "comparison.csv")
    neither = table[table.case == "neither"].set_index("quantity")
    ds = vbi.simulate(case_config("neither", histories=False))
    for q, paper in PAPER_REPORTED["neither"].items():
        assert neither.loc[q, "paper"] == paper
        assert neither.loc[q, "vbi"] == pytest.approx(float(ds[q]), rel=1e-9)
    ctrl = pd.read_csv(reproduced / "controllers.csv")
    assert len(ctrl) == 12 and set(ctrl.tmd) == {"none", "paper"}


def test_unknown_case_is_a_clear_error():
    with pytest.raises(ValueError, match="case='tmd_only'"):
        case_config("tmd_only")
