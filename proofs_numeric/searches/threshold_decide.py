"""One lambda of the lambda_c bisection (:mod:`.thresholds`) decided: the carried trapped points, the uniform
screen, the targeted and class-seeded searches, each candidate through the witness decider."""
from __future__ import annotations

import math

import numpy as np

from proofs_numeric.searches.class_seeded import class_search
from proofs_numeric.searches.targeted import targeted_search
from proofs_numeric.searches.threshold_decider import decide_witness, replay_best
from proofs_numeric.searches.threshold_ends import classify_undecided
from proofs_numeric.searches.threshold_outcome import Decision
from proofs_numeric.searches.threshold_rule import DecisionRule
from proofs_numeric.searches.threshold_seeded import seeded_near_classes

__all__ = ["decide"]


def decide(problem, lam: float, rule: DecisionRule, rng: np.random.Generator, seeds: list, classes=(),
           known: list | None = None, ends_out: dict | None = None) -> Decision:
    """Decide one lambda: uniform starts first, then (no hit) the targeted search from ``seeds``. The uniform
    starts the trap rule calls trapped at the screening tolerances are appended to ``seeds`` (for the targeted
    search at higher lambda only: a seed is never a witness until it is replayed)."""
    known = [] if known is None else known
    carried_sims = 0
    if seeds and rule.n_carried:
        C = np.asarray(seeds[-rule.n_carried:], float)
        c_scores, c_status = problem.evaluate(lam, C)
        carried_sims = len(C) + int(np.sum(~(c_scores < math.log10(problem.rule.conv_tol))))
        u, n_rep, w, _lam = replay_best(problem, lam, C, c_scores, c_status, rule, known)
        if u is not None:
            return Decision(lam, True, 0, 0, 0, 0, carried_sims + n_rep, u.tolist(), w)
        carried_sims += n_rep
    U = rng.uniform(size=(rule.n_uniform, problem.dim))
    classified, first = None, None
    if rule.undecided is not None and hasattr(problem, "evaluate_ends"):
        scores, status, _Z, ends = problem.evaluate_ends(lam, U)
        classified, first = classify_undecided(problem, lam, status, ends, rule, known)
        if ends_out is not None:     # the undecided starts' end states, to classify again when classes are found later
            ends_out["Z"] = ends[:, np.asarray(status) == "undecided"]
    else:
        scores, status = problem.evaluate(lam, U)
    seeds.extend(U[k] for k in np.flatnonzero(status == "trapped"))
    # the screens, plus one continuation to 10 T (and 30 T if undecided there) for each start not converged at T
    sims = carried_sims + len(U) + int(np.sum(~(scores < math.log10(problem.rule.conv_tol))))
    hit = replay_best(problem, lam, U, scores, status, rule, known, first if rule.by_class else None)
    sims += hit[1]
    n_und, n_fail = int(np.sum(status == "undecided")), int(np.sum(status == "failed"))
    if hit[0] is not None:
        return Decision(lam, True, len(U), n_und, n_fail, 0, sims, hit[0].tolist(), hit[2], classified)
    n_t = 0
    if rule.targeted is not None:  # without seeds the cross-entropy search starts from uniform points
        out = targeted_search(problem, lam, seeds, rng, rule.targeted, replay=lambda u: decide_witness(problem, lam, u, rule, known=known))
        n_t = out.n_sims
        sims += out.n_sims + out.n_replays
        if out.witness_u is not None:
            return Decision(lam, True, len(U), n_und, n_fail, n_t, sims, list(out.witness_u), out.witness, classified)
    # the witnesses' classes alive at lam, and the screens' classes that attract there (a saddle's starts escape)
    screened = [kc.seed for kc in known or [] if (kc.at(lam) or ("",))[0] == "trapped"]
    alive = [c for c in [*classes, *screened] if c.at(lam) is not None] if rule.classes is not None else []
    if alive:
        out = class_search(problem, lam, alive, rng, rule.classes, replay=lambda u: decide_witness(problem, lam, u, rule, known=known))
        n_t += out.n_sims
        sims += out.n_sims + out.n_replays
        if out.witness_u is not None:
            return Decision(lam, True, len(U), n_und, n_fail, n_t, sims, list(out.witness_u), out.witness, classified)
    if rule.by_class is not None and rule.by_class.seeded and known:
        # own random stream (spawned: the bisection's draws stay those of a run without this search)
        u, n_starts, n_s, n_r, w = seeded_near_classes(problem, lam, rule, rng.spawn(1)[0], known)
        n_t += n_starts
        sims += n_s + n_r
        if u is not None:
            return Decision(lam, True, len(U), n_und, n_fail, n_t, sims, list(u), w, classified)
    return Decision(lam, False, len(U), n_und, n_fail, n_t, sims, classified=classified)
