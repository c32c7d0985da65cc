"""The runs the report's figures redraw (the paper's Fig. 1 and Fig. 2) and the times they are sampled at.

Shared by the artifact writer (:mod:`proofs_numeric.artifacts`) and by a checker whose numbers a figure also
shows (the switching run of :mod:`proofs_numeric.measures.trace_checks`): both simulate the same scenario on
the same :func:`sample_times`, so the ledger and the figure state one number per quantity.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the paper's figure runs: role -> built-in scenario
FIGURE_SCENARIOS = {"fig1_flexible": "paper_static_asp_cubic", "fig1_standard": "paper_static_fixed_cubic",
                    "fig2_switching": "paper_switching_asp_cubic"}


@dataclass(frozen=True)
class SampleGrid:
    """Output times of an artifact run: the scenario's uniform grid plus log-spaced early samples.

    Switches of the radius graph happen within the first 1e-2 time units (the V jumps of Theorem 2's
    witnesses), far below the uniform spacing; the log-spaced samples resolve them on a log time axis.
    """

    early_from: float = 1e-6     #: first log-spaced sample (t_end units are the scenario's)
    early_count: int = 240


GRID = SampleGrid()


def sample_times(sc, grid: SampleGrid = GRID) -> np.ndarray:
    """Output times of an artifact run of ``sc``: its uniform grid plus the log-spaced early samples of ``grid``.

    A checker whose numbers the figures also show (the switching run's min/max mu_ij) samples its run on these
    times, so the ledger and the figure give one number from the same run."""
    uniform = np.linspace(0.0, sc.t_end, sc.samples)
    early = np.geomspace(grid.early_from, sc.t_end, grid.early_count)
    return np.unique(np.concatenate([uniform, early]))


__all__ = ["FIGURE_SCENARIOS", "GRID", "SampleGrid", "sample_times"]
