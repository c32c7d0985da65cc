"""Replaying a witness to confirm that it is trapped: :func:`confirm_trapped` applies the trapped-run rule
(:class:`proofs_numeric.core.rules.TrapRule`, whose docstring gives the rule) to a long replay at tight
tolerances.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from proofs_numeric.core.rules import TRAP, TrapAssessment, TrapRule, assess_trap, max_abs_e_series

__all__ = ["ReplayPath", "confirm_trapped", "confirm_trapped_end", "confirm_trapped_path"]


def confirm_trapped(sc, T: float, rule: TrapRule = TRAP) -> TrapAssessment:
    """Replay the scenario ``sc`` with the reference simulator on [0, replay_factor T] at tight tolerances
    and apply the rule (windows on [T, replay_factor T]) to its samples at the window ends (the decider of a
    witness)."""
    return confirm_trapped_end(sc, T, rule)[0]


def confirm_trapped_end(sc, T: float, rule: TrapRule = TRAP, *, state_of=None
                        ) -> tuple[TrapAssessment, np.ndarray | None]:
    """:func:`confirm_trapped` and the replay's state at its end in the batch layout (x, y, theta, d on the
    run's pairs in sorted order; shape (3N + M,)), None for a failed run: what a trapping class is matched
    against (:mod:`.undecided`). ``state_of(trajectory, sample index)``: another layout (a switching batch's,
    with its graph: :meth:`.switching_end_states.SwitchingEnds.batch_state`)."""
    a, path = confirm_trapped_path(sc, T, rule, 1, state_of=state_of)
    return a, None if path is None else path.Z[:, -1]


@dataclass(frozen=True)
class ReplayPath:
    """States of a replay on the second half of its window in time, [(1 + replay_factor) T / 2, replay_factor T].

    Attributes
    ----------
    t : ndarray, shape (S,)
    Z : ndarray, shape (3N + M, S)
        Batch layout (x, y, theta, d on the run's pairs in sorted order); the last column is the replay's end.
    m_min : float
        min max|e| over the whole window [T, replay_factor T].
    """

    t: np.ndarray
    Z: np.ndarray
    m_min: float


def confirm_trapped_path(sc, T: float, rule: TrapRule = TRAP, n_path: int = 5, *, state_of=None
                         ) -> tuple[TrapAssessment, ReplayPath | None]:
    """:func:`confirm_trapped` and the replay's states at ``n_path`` equally spaced times of the second half of
    its window (the last one its end), None for a failed run: what a run that *stays* near a trapping class is
    judged on (:mod:`.class_confirm`)."""
    from flexflock_ref import simulate

    rule = replace(rule, horizon_factor=rule.replay_factor)
    times = rule.sample_times(T)
    long = sc.with_overrides(t_end=float(times[-1]), samples=round(rule.horizon_factor * 4) + 1,
                             rtol=sc.rtol / rule.tight_factor, atol=sc.atol / rule.tight_factor)
    t_plateau = rule.plateau_start(T)
    t_path = np.linspace(t_plateau, times[-1], max(1, n_path)) if n_path > 1 else np.array([times[-1]])
    tr = simulate(long, t_eval=np.unique(np.concatenate([np.linspace(0.0, times[-1], long.samples), times,
                                                         [t_plateau], t_path])))
    if tr.status == "failed":
        return TrapAssessment("undecided", math.nan, math.nan, math.nan, math.inf, -math.inf, float(times[-1])), None
    series = max_abs_e_series(tr)
    idx = [int(np.argmin(np.abs(tr.t - t))) for t in times]
    window = tr.t >= T - 1e-9 * T
    m_plateau = float(series[int(np.argmin(np.abs(tr.t - t_plateau)))])
    m_min = float(np.min(series[window]))
    k = [int(np.argmin(np.abs(tr.t - t))) for t in t_path]
    Z = (np.vstack([tr.x[k].T, tr.y[k].T, tr.theta[k].T, tr.d[k].T]) if state_of is None
         else np.column_stack([state_of(tr, j) for j in k]))
    return (assess_trap(series[idx], m_min, float(tr.t[-1]), rule, m_plateau=m_plateau),
            ReplayPath(np.asarray(tr.t[k], float), Z, m_min))
