"""The end-state wiring of the lambda_c bisection (:mod:`.thresholds`): a screen's end states classified against
the trapping classes by the problem's own classifier (:mod:`.switching_end_states` for switching runs, else
:mod:`.undecided`), and new classes found from its trapped starts."""
from __future__ import annotations

import numpy as np

from proofs_numeric.searches import undecided as static_ends
from proofs_numeric.searches.threshold_rule import DecisionRule
from proofs_numeric.searches.undecided import KINDS, UndecidedRule

__all__ = ["classify_undecided", "end_counts", "end_labels", "end_states_of", "sigma_min"]


def end_states_of(problem):
    """The end-state classifier of ``problem``: its ``end_states`` (a switching run ends on its own final graph,
    :mod:`.switching_end_states`), else :mod:`.undecided`'s for runs on K_N; both with the signatures of
    :func:`.undecided.classify_runs` and :func:`.undecided.discover`."""
    return getattr(problem, "end_states", None) or static_ends


def sigma_min(problem, rule: DecisionRule) -> float:
    """The slowest unstable rate that makes a saddle metastable on the long replay (UndecidedRule.escape_efolds)."""
    return rule.undecided.escape_efolds / (max(rule.confirm_factor, problem.rule.replay_factor) * problem.T)


def classify_undecided(problem, lam: float, status, ends, rule: DecisionRule, known: list) -> tuple[dict, list]:
    """({class id: {kind: count}} of the undecided starts (:mod:`.undecided`), indices of those near a class that
    holds runs at lam); ``known`` grows by the classes
    of up to ``ur.max_polish`` end states of the screen's trapped starts that no known class matches, and, when
    the open undecided starts are still too many to clear the lambda, of as many of those (Newton only: no
    simulation)."""
    n, d_nom, fld, ur = problem.n, problem.batch.base.d_nom, problem.field, rule.undecided
    trapped = np.flatnonzero(np.asarray(status) == "trapped")
    if trapped.size and ur.max_polish:
        got = end_states_of(problem).classify_runs(ends[:, trapped], n, fld, lam, d_nom, known, ur)
        fresh = [k for k, g in zip(trapped, got) if g is None][:ur.max_polish]
        if fresh:
            known.extend(end_states_of(problem).discover(ends[:, fresh], n, fld, lam, d_nom, known, sigma_min=sigma_min(problem, rule)))
    und = np.flatnonzero(np.asarray(status) == "undecided")
    got = end_states_of(problem).classify_runs(ends[:, und], n, fld, lam, d_nom, known, ur) if und.size else []
    open_ = [k for k, g in zip(und, got) if g is None or not KINDS[g[1]]]
    if len(open_) > rule.max_undecided * len(status) and ur.max_polish:
        # too many open to clear this lambda: polish a few of them too (a new class, or a new member of a known
        # family that exists here when the one followed down in lambda does not)
        # the screen's trapped starts first (nearer their critical points than starts still on their way)
        pick = [*trapped[:ur.max_polish_open], *[k for k, g in zip(und, got) if g is None][:ur.max_polish]]
        if pick:
            known.extend(end_states_of(problem).discover(ends[:, pick], n, fld, lam, d_nom, known, sigma_min=sigma_min(problem, rule)))
    labels = end_labels(problem, lam, ends[:, und], ur, known)
    return _tally(labels), [int(k) for k, g in zip(und, labels) if g is not None and g[1] == "trapped"]


def end_labels(problem, lam: float, Z: np.ndarray, ur: UndecidedRule, known: list) -> list:
    """(class id, kind) or None per end state of Z (nz, K)."""
    return end_states_of(problem).classify_runs(Z, problem.n, problem.field, lam, problem.batch.base.d_nom, known, ur) if Z.shape[1] else []


def _tally(labels: list) -> dict:
    out: dict = {}
    for g in labels:
        if g is not None:
            kinds = out.setdefault(g[0], {})
            kinds[g[1]] = kinds.get(g[1], 0) + 1
    return out


def end_counts(problem, lam: float, Z: np.ndarray, ur: UndecidedRule, known: list) -> dict:
    """{class id: {kind: count}} of the end states Z (nz, K) near a known class."""
    return _tally(end_labels(problem, lam, Z, ur, known))
