"""The witness decider of the lambda_c bisection (:mod:`.thresholds`): a candidate replayed at tight tolerances,
confirmed by the trap rule on the long replay or by the certified class it stays on (:mod:`.class_confirm`), and
the replay of a screen's best candidates through it."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from proofs_numeric.searches.class_confirm import (
    ClassConfirmed,
    attracting_alive,
    confirm_by_class,
    pair_states_of,
)
from proofs_numeric.searches.threshold_ends import end_states_of, sigma_min
from proofs_numeric.searches.threshold_rule import DecisionRule
from proofs_numeric.searches.undecided import KINDS

__all__ = ["by_class_here", "decide_witness", "replay_best"]


def decide_witness(problem, lam: float, u, rule: DecisionRule, *, long_only: bool = False, known=None):
    """The decider of a witness: the problem's tight replay on [0, replay_factor T] and, when that says trapped,
    the replay on [0, confirm_factor T] (``rule.confirm_factor``), whose assessment is then the verdict
    (``long_only``: that replay alone, for a start the screen left undecided). With ``rule.undecided`` (and
    ``known``, the classes so far), the end of a trapped replay is polished into its own critical point (its
    class joins ``known``), else matched against the known classes; a trapped verdict whose replay ends at a
    saddle fast enough to escape on the long replay (``UndecidedRule.escape_efolds``), or near a class past
    its end, is *undecided* instead: a metastable state is not a witness (:mod:`.undecided`). With
    ``rule.by_class``, a long replay the trap rule leaves undecided is confirmed by the class it stays on
    (:func:`.class_confirm.confirm_by_class`: certified, attracting, max|e*| >= conv_tol), and the short replay
    saying undecided goes on to the long one when such a class exists at lambda."""
    by_class = by_class_here(problem, lam, rule, known)
    if not long_only or not rule.confirm_factor:
        a = problem.replay(lam, u)
        if not rule.confirm_factor or not (a.status == "trapped" or (by_class and a.status == "undecided")):
            return a
    # a copy of the problem whose trap rule replays longer (a frozen dataclass with a ``rule``; building the
    # copy compiles nothing: the scenario of u is all a replay needs)
    long = replace(problem, rule=replace(problem.rule, replay_factor=float(rule.confirm_factor)))
    if rule.undecided is None or known is None or not hasattr(long, "replay_end"):
        return long.replay(lam, u)
    path = None
    if by_class:
        a, path = long.replay_path(lam, u, rule.by_class.samples)
        z = None if path is None else path.Z[:, -1]
    else:
        a, z = long.replay_end(lam, u)
    n, fld, d_nom = problem.n, problem.field, problem.batch.base.d_nom
    if a.status == "trapped" and z is not None:
        # the replay's own end polished into its critical point (Newton): a family's members can differ in
        # stability, so the witness is judged by its own member, else by the known class it is near
        own = end_states_of(problem).discover(z[:, None], n, fld, lam, d_nom, [], sigma_min=sigma_min(problem, rule))
        known.extend(c for c in own if c.seed.id not in {k.seed.id for k in known})
        kind = next((got[0] for c in own for got in [c.at(lam)] if got is not None), None)
        if kind is None:
            g = end_states_of(problem).classify_runs(z[:, None], n, fld, lam, d_nom, known, rule.undecided)[0]
            kind = g[1] if g is not None else None
        if kind is not None and KINDS[kind]:
            return replace(a, status="undecided")
    elif a.status == "undecided" and path is not None:
        v = confirm_by_class(path, n, fld, lam, d_nom, known, rule.by_class, conv_tol=problem.rule.conv_tol,
                             pair_states=pair_states_of(problem))
        if v.confirmed:
            return ClassConfirmed(a, v)
    return a


def by_class_here(problem, lam: float, rule: DecisionRule, known) -> bool:
    """Can a class confirm a witness at ``lam`` (rule.by_class set, a certified attracting class alive there)?"""
    if rule.by_class is None or not known or not hasattr(problem, "replay_path"):
        return False
    return bool(attracting_alive(known, problem.n, lam, problem.rule.conv_tol))


def replay_best(problem, lam, U, scores, status, rule, known=None, first=None):
    """(witness u or None, replays spent, replay assessment, its lambda) over the trapped candidates, best score
    first (``lam``: a number or one per point; ``first``: indices of undecided starts replayed before the other
    undecided ones, the starts near a class that holds runs)."""
    lams = np.broadcast_to(np.asarray(lam, float), (len(U),))
    order = np.argsort(-np.nan_to_num(scores, nan=-np.inf))
    # the screen's trapped points first, then its undecided ones (a metastable-looking start that is trapped
    # after all: at N = 5, lambda = 0.3233 the screen of 64 had 9 trapped and 14 undecided, and replaying only
    # the best 2 cleared a lambda below a confirmed witness of another seed); both best score first
    front = set() if first is None else {int(k) for k in first}
    cand = ([k for k in order if status[k] == "trapped"] + [k for k in order if k in front and status[k] == "undecided"]
            + [k for k in order if k not in front and status[k] == "undecided"])[:rule.max_replays]
    for j, k in enumerate(cand):
        a = decide_witness(problem, float(lams[k]), U[k], rule, long_only=status[k] == "undecided", known=known)
        if a.status == "trapped":
            return U[k], j + 1, a.to_dict(), float(lams[k])
    return None, len(cand), None, None
