"""Assemble and integrate batches of scenarios."""

from vbi.engine.batch import HISTORY_NAMES, PEAK_NAMES, BatchResult, run_batch
from vbi.engine.scenario import Scenario, Solver

__all__ = ["HISTORY_NAMES", "PEAK_NAMES", "BatchResult", "Scenario", "Solver", "run_batch"]
