"""Witness figures (issue 27 item 6): a witness of non-convergence shows s_ij against its bounds e^(+-lambda) and
d_ij beside max|e_ij| -- the claimed mechanism -- and its caption states what those panels show."""
from __future__ import annotations

import numpy as np

from proofs_numeric.artifacts import SavedTrajectory
from reports.witnessfigs import WitnessView, mechanism_panels, witness_figure

LAM = 0.3


def _saturated_run(with_sd: bool = True) -> SavedTrajectory:
    """Three agents, three edges: two s_ij end at e^lambda and e^-lambda, the third in between; d drifts."""
    t = np.linspace(0.0, 10.0, 60)
    arrays = {"t": t, "x": np.outer(1 + 0 * t, [0.0, 1.0, 0.5]), "y": np.outer(1 + 0 * t, [0.0, 0.0, 0.9]),
              "theta": np.zeros((60, 3)), "edges": np.array([[0, 1], [0, 2], [1, 2]]),
              "active": np.ones((60, 3), bool), "e": np.outer(0.2 + 0 * t, [1.0, -1.0, 0.5]),
              "V": 1.0 + 0 * t}
    if with_sd:
        arrays["s"] = np.stack([np.exp(LAM) * np.ones(60), np.exp(-LAM) * np.ones(60), np.ones(60)], axis=1)
        arrays["d"] = np.stack([0.5 * t, -0.5 * t, 0 * t], axis=1)
    return SavedTrajectory(arrays, {"params": {"lambda": LAM}})


def test_a_non_convergence_witness_gets_the_s_and_d_panels():
    for claim in ("thm1_convergence", "thm2_convergence", "repair_thm1_feasible", "repair_thm2_rational_convergence"):
        assert mechanism_panels(WitnessView(claim, _saturated_run(), {"conv_tol": 1e-3}))
    fig = witness_figure("w", WitnessView("repair_thm1_feasible", _saturated_run(), {"conv_tol": 1e-3}), "head.")
    assert "final max|e_ij|" in fig.caption
    assert "2 of 3 active edges end with s_ij within 1 % of a bound" in fig.caption
    assert "fastest d_ij drift over the last third 0.5 per unit time" in fig.caption


def test_other_witnesses_and_runs_without_s_or_d_get_two_panels():
    assert not mechanism_panels(WitnessView("thm2_V_nonincreasing_across", _saturated_run(), {}))
    assert not mechanism_panels(WitnessView("thm1_convergence", _saturated_run(with_sd=False), {}))
    fig = witness_figure("w", WitnessView("thm1_convergence", _saturated_run(with_sd=False), {"conv_tol": 1e-3}), "h.")
    assert "s_ij" not in fig.caption and "final max|e_ij|" in fig.caption
