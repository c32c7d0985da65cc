"""The class-seeded search of the lambda_c bisection (:mod:`.thresholds`): starts near the certified attracting
classes alive at a lambda (:mod:`.class_seeded`), decided by the same decider, and the clear end searched so again
once the bisection stops (:func:`recheck_clear_end`). Its starts are never part of a bound."""
from __future__ import annotations

import math

import numpy as np

from proofs_numeric.searches.class_confirm import attracting_alive
from proofs_numeric.searches.class_seeded import class_starts
from proofs_numeric.searches.threshold_decider import decide_witness
from proofs_numeric.searches.threshold_ends import end_labels
from proofs_numeric.searches.threshold_outcome import Decision
from proofs_numeric.searches.threshold_rule import DecisionRule

__all__ = ["lift_lower_end", "recheck_clear_end", "seeded_near_classes"]


def seeded_near_classes(problem, lam: float, rule: DecisionRule, rng: np.random.Generator, known: list, *,
                        starts: int | None = None, replays: int | None = None):
    """The class-seeded targeted search: ``rule.by_class.seeded`` starts near the member at ``lam`` of each certified
    attracting class alive there (:func:`.class_confirm.attracting_alive`), inside the campaigns' sampling box
    (:func:`.class_seeded.class_starts`: the member's configuration scaled, turned, moved, jittered; headings
    uniform), screened like uniform starts; the screen's trapped starts and the undecided ones near a class that
    holds runs are replayed (up to ``seeded_replays``) through the same decider (:func:`decide_witness`: trap
    rule or the class confirmation). Its starts are never part of a bound. Returns (witness u or None, starts,
    simulations of the screens and their continuations, replays, witness assessment); ``starts``, ``replays``:
    instead of ``rule.by_class.seeded`` and ``.seeded_replays``."""
    bc = rule.by_class
    n_seed = bc.seeded if starts is None else starts
    n_replay = bc.seeded_replays if replays is None else replays
    alive = attracting_alive(known, problem.n, lam, problem.rule.conv_tol)
    if not alive or not hasattr(problem, "evaluate_ends"):
        return None, 0, 0, 0, None
    space = problem.batch.space
    var = space.variants[0]
    U = np.vstack([class_starts(kc.at(lam)[1], var.field, var.box, space.theta_range, rng,
                                rng.uniform(*bc.seeded_scale, size=n_seed), np.full(n_seed, bc.seeded_jitter))
                   for kc in alive])
    scores, status, _Z, ends = problem.evaluate_ends(lam, U)
    n_sims = len(U) + int(np.sum(~(scores < math.log10(problem.rule.conv_tol))))
    und = np.flatnonzero(np.asarray(status) == "undecided")
    near = [int(k) for k, g in zip(und, end_labels(problem, lam, ends[:, und], rule.undecided, known))
            if g is not None and g[1] == "trapped"]
    order = np.argsort(-np.nan_to_num(scores, nan=-np.inf))
    near_set = set(near)
    cand = ([k for k in order if status[k] == "trapped"] + [k for k in order if k in near_set])[:n_replay]
    for j, k in enumerate(cand):
        a = decide_witness(problem, lam, U[k], rule, long_only=status[k] == "undecided", known=known)
        if a.status == "trapped":
            return U[k].tolist(), len(U), n_sims, j + 1, a.to_dict()
    return None, len(U), n_sims, len(cand), None


def recheck_clear_end(problem, hi: float, rule: DecisionRule, rng: np.random.Generator, known: list) -> Decision | None:
    """The class-seeded search (:func:`seeded_near_classes`) at the clear end ``hi`` once the bisection has
    stopped, for the certified attracting classes alive there (found, possibly, only after ``hi`` was cleared);
    None where it does not apply (no ``rule.by_class.recheck_starts``, no such class). Its starts are never part of a
    bound, so a miss leaves ``hi`` as it was; a hit is a confirmed witness at ``hi``."""
    return _searched_again(problem, hi, rule, rng, known)


def lift_lower_end(problem, lo: float, hi: float, rule: DecisionRule, rng: np.random.Generator,
                   known: list) -> Decision | None:
    """The class-seeded search at the lower end that would close the bracket, hi (1 - rel_width), once the
    bisection has stopped with [lo, hi] still too wide because the lambdas between are undecided (runs held near a
    class end, which the trap rule cannot confirm and the uniform bisection stops short of: Theorem 2 at N = 6),
    when a certified attracting class is confirmable there (:func:`.class_confirm.attracting_alive`); None where it
    does not apply. Its starts are never part of a bound; a hit is a confirmed witness there and moves the lower
    end up to it (the same starts and replays per class as :func:`recheck_clear_end`)."""
    lam = hi * (1.0 - rule.rel_width * (1.0 - 1e-6))
    return _searched_again(problem, lam, rule, rng, known) if lo < lam < hi else None


def _searched_again(problem, lam: float, rule: DecisionRule, rng: np.random.Generator, known: list) -> Decision | None:
    """The class-seeded search at ``lam`` with the recheck's budget (``recheck_starts``, ``recheck_replays`` per
    class) as a step of its own; None without that budget, without known classes or a problem that screens ends, or
    without a certified attracting class alive at ``lam``."""
    bc = rule.by_class
    if (bc is None or not bc.recheck_starts or not known or not hasattr(problem, "evaluate_ends")
            or not attracting_alive(known, problem.n, lam, problem.rule.conv_tol)):
        return None
    u, n_starts, n_s, n_r, w = seeded_near_classes(problem, lam, rule, rng.spawn(1)[0], known,
                                                   starts=bc.recheck_starts, replays=bc.recheck_replays)
    return Decision(lam, u is not None, 0, 0, 0, n_starts, n_s + n_r, u, w)
