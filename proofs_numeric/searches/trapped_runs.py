"""Replaying a witness to confirm that it is trapped: :func:`confirm_trapped` applies the trapped-run rule
(:class:`proofs_numeric.core.rules.TrapRule`, whose docstring gives the rule) to a long replay at tight
tolerances.
"""
from __future__ import annotations

import math

import numpy as np

from proofs_numeric.core.rules import TRAP, TrapAssessment, TrapRule, assess_trap, max_abs_e_series

__all__ = ["confirm_trapped"]


def confirm_trapped(sc, T: float, rule: TrapRule = TRAP) -> TrapAssessment:
    """Replay the scenario ``sc`` with the reference simulator on [0, replay_factor T] at tight tolerances
    and apply the rule (windows on [T, replay_factor T]) to its samples at the window ends (the decider of a
    witness)."""
    from dataclasses import replace

    from flexflock_ref import simulate

    rule = replace(rule, horizon_factor=rule.replay_factor)
    times = rule.sample_times(T)
    long = sc.with_overrides(t_end=float(times[-1]), samples=round(rule.horizon_factor * 4) + 1,
                             rtol=sc.rtol / rule.tight_factor, atol=sc.atol / rule.tight_factor)
    tr = simulate(long, t_eval=np.unique(np.concatenate([np.linspace(0.0, times[-1], long.samples), times])))
    if tr.status == "failed":
        return TrapAssessment("undecided", math.nan, math.nan, math.nan, math.inf, -math.inf, float(times[-1]))
    series = max_abs_e_series(tr)
    idx = [int(np.argmin(np.abs(tr.t - t))) for t in times]
    window = tr.t >= T - 1e-9 * T
    return assess_trap(series[idx], float(np.min(series[window])), float(tr.t[-1]), rule)
