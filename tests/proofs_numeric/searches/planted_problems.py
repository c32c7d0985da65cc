"""Stand-in problems for the bisection's class-confirmation tests (static and switching): no simulation.

:class:`OnClassProblem`'s uniform starts all converge; its later (class-seeded) starts are undecided at T and end
on a planted class; its long replay is undecided by the trap rule and follows ``path``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from proofs_numeric.core.rules import TRAP, TrapAssessment, TrapRule
from proofs_numeric.searches.class_confirm import ClassConfirm
from proofs_numeric.searches.trapped_runs import ReplayPath

__all__ = ["OnClassProblem", "class_rule"]


@dataclass
class OnClassProblem:
    """``state_rows``: rows of a batch end state (3N + M for the complete graph's layout, 3N + 2M for the
    switching layout with its mask); ``end_states``: a switching problem's own classifier (None: the complete
    graph's)."""

    path: ReplayPath
    n: int
    state_rows: int
    d_nom: float = 2.0
    rule: TrapRule = TRAP
    calls: int = 0
    field: str = "quadratic"
    T: float = 60.0
    lambda_star: float = 0.2
    end_states: object = None

    @property
    def dim(self) -> int:
        return 3 * self.n

    @property
    def batch(self):
        var = SimpleNamespace(box=((-5.0, 5.0), (-5.0, 5.0)), field="quadratic")
        return SimpleNamespace(base=SimpleNamespace(d_nom=self.d_nom),
                               space=SimpleNamespace(variants=[var], theta_range=(-math.pi, math.pi)))

    def evaluate_ends(self, lam, U):
        self.calls += 1
        K = len(U)
        if self.calls == 1:
            return (np.full(K, -6.0), np.array(["converged"] * K, dtype=object), None,
                    np.full((self.state_rows, K), np.nan))
        ends = np.tile(self.path.Z[:, -1:], (1, K))
        return np.full(K, -2.5), np.array(["undecided"] * K, dtype=object), ends, ends

    def evaluate(self, lam, U):
        return self.evaluate_ends(lam, U)[:2]

    def replay_path(self, lam, u, n_path):
        return TrapAssessment("undecided", 0.1, 0.004, 0.004, 1.4, -math.inf, 18000.0), self.path

    def replay_end(self, lam, u):
        a, p = self.replay_path(lam, u, 1)
        return a, p.Z[:, -1]

    def replay(self, lam, u):
        return self.replay_path(lam, u, 1)[0]


def class_rule(seeded: int):
    """A small DecisionRule with the class confirmation and ``seeded`` class-seeded starts per class."""
    from proofs_numeric.searches.thresholds import DecisionRule
    from proofs_numeric.searches.undecided import UndecidedRule
    return DecisionRule(n_uniform=8, n_above=8, max_replays=2, targeted=None, n_carried=0, undecided=UndecidedRule(),
                        by_class=ClassConfirm(seeded=seeded))
