"""Replaying a witness to confirm that it is trapped: :func:`confirm_trapped` applies the trapped-run rule
(:class:`proofs_numeric.core.rules.TrapRule`, whose docstring gives the rule) to a long replay at tight
tolerances.
"""
from __future__ import annotations

import math

import numpy as np

from proofs_numeric.core.rules import TRAP, TrapAssessment, TrapRule, assess_trap, max_abs_e_series

__all__ = ["confirm_trapped", "confirm_trapped_end"]


def confirm_trapped(sc, T: float, rule: TrapRule = TRAP) -> TrapAssessment:
    """Replay the scenario ``sc`` with the reference simulator on [0, replay_factor T] at tight tolerances
    and apply the rule (windows on [T, replay_factor T]) to its samples at the window ends (the decider of a
    witness)."""
    return confirm_trapped_end(sc, T, rule)[0]


def confirm_trapped_end(sc, T: float, rule: TrapRule = TRAP, *, end_of=None
                        ) -> tuple[TrapAssessment, np.ndarray | None]:
    """:func:`confirm_trapped` and the replay's state at its end in the batch layout (x, y, theta, d on the
    run's pairs in sorted order; shape (3N + M,)), None for a failed run: what a trapping class is matched
    against (:mod:`.undecided`). ``end_of(trajectory)``: another layout (a switching batch's, with its graph)."""
    from dataclasses import replace

    from flexflock_ref import simulate

    rule = replace(rule, horizon_factor=rule.replay_factor)
    times = rule.sample_times(T)
    long = sc.with_overrides(t_end=float(times[-1]), samples=round(rule.horizon_factor * 4) + 1,
                             rtol=sc.rtol / rule.tight_factor, atol=sc.atol / rule.tight_factor)
    t_plateau = rule.plateau_start(T)
    tr = simulate(long, t_eval=np.unique(np.concatenate([np.linspace(0.0, times[-1], long.samples), times,
                                                         [t_plateau]])))
    if tr.status == "failed":
        return TrapAssessment("undecided", math.nan, math.nan, math.nan, math.inf, -math.inf, float(times[-1])), None
    series = max_abs_e_series(tr)
    idx = [int(np.argmin(np.abs(tr.t - t))) for t in times]
    window = tr.t >= T - 1e-9 * T
    m_plateau = float(series[int(np.argmin(np.abs(tr.t - t_plateau)))])
    end = np.r_[tr.x[-1], tr.y[-1], tr.theta[-1], tr.d[-1]] if end_of is None else end_of(tr)
    return assess_trap(series[idx], float(np.min(series[window])), float(tr.t[-1]), rule, m_plateau=m_plateau), end
