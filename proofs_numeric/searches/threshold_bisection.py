"""The lambda_c bisection (:mod:`.thresholds`, whose docstring states the method): galloping up from lambda*,
bisecting from the first clear lambda, the clear end searched again, and the final sample above the bracket."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from flexflock_base.errors import InvalidArgument
from proofs_numeric.searches.class_confirm import class_above_row, class_end_row
from proofs_numeric.searches.class_seeded import witness_classes
from proofs_numeric.searches.threshold_decide import decide
from proofs_numeric.searches.threshold_decider import replay_best
from proofs_numeric.searches.threshold_ends import end_counts
from proofs_numeric.searches.threshold_outcome import Decision, Threshold
from proofs_numeric.searches.threshold_rule import DecisionRule
from proofs_numeric.searches.threshold_seeded import lift_lower_end, recheck_clear_end

__all__ = ["bisect_threshold", "class_row", "verify_above"]


DEFAULT_RULE = DecisionRule()


def bisect_threshold(problem, lam_hi: float, rule: DecisionRule = DEFAULT_RULE, *, seed: int = 0) -> Threshold:
    """Bracket lambda_c of ``problem`` between its lambda_star and ``lam_hi`` (the method: :mod:`.thresholds`)."""
    lo = float(problem.lambda_star)
    if not lam_hi > lo:
        raise InvalidArgument(f"lam_hi = {lam_hi} must exceed lambda* = {lo}")
    rng = np.random.default_rng(seed)
    seeds: list = []
    classes: list = []
    known: list = []      # trapping classes the undecided starts are classified against (rule.undecided)
    pending: dict = {}    # decision index -> end states of its undecided starts (classified again as classes appear)
    class_sims = [0]      # reference runs of the witnesses classified for the class-seeded search
    decisions = []
    d = decide(problem, lam_hi, rule, rng, seeds, (), known)
    decisions.append(d)
    if d.hit:
        return Threshold("inconclusive", d.lam, math.inf, "witness", tuple(decisions), d.simulations, 1.0,
                         rule.confidence, rule.text(), reason=f"a witness at the upper end lambda = {lam_hi:.6g}")
    hi, lo_source = float(lam_hi), "feasibility theorem"
    # galloping, then bisection: climb from lambda* in steps that double while every step has a witness (each
    # step's trapped starts seed the targeted search of the next, a short way up), bisect once one is clear. An
    # undecided lambda (too many slow starts) moves neither end: the search goes on above it ("floor")
    step, climbing, floor = rule.seed_fraction * (hi - lo), True, lo
    steps = 0
    while True:
        while steps < rule.max_steps:
            steps += 1
            if hi - floor <= rule.rel_width * hi:
                break
            mid = min(floor + step, 0.5 * (floor + hi)) if climbing else 0.5 * (floor + hi)
            n_known, got = len(known), {}
            d = decide(problem, mid, rule, rng, seeds, classes, known, got)
            decisions.append(d)
            if "Z" in got and not d.hit:
                pending[len(decisions) - 1] = got["Z"]
            if len(known) > n_known and pending:
                # classes found now decide undecided starts of lambdas decided earlier: such a lambda may be clear
                for j, Z in pending.items():
                    decisions[j] = replace(decisions[j], classified=end_counts(problem, decisions[j].lam, Z, rule.undecided,
                                                                            known))
                open_ = [x.lam for x in decisions if not x.hit and x.is_open(rule)]
                cleared = [x.lam for x in decisions[:-1] if not x.hit and lo < x.lam < hi and x.lam not in open_]
                if cleared:
                    hi, climbing = min(cleared), False
                floor = max([lo] + [v for v in open_ if v < hi])
            if d.hit:
                lo, floor, lo_source, step = mid, mid, "witness", 2 * step
                _found(problem, d, rule, seeds, classes, class_sims)
            elif d.is_open(rule):
                floor, step = mid, 2 * step
            else:
                hi, climbing = mid, False
        # a lambda cleared before a class alive there was known (at N = 7 the 5/7/9 class was found at a lower
        # step than the one that cleared 0.46605, and class-seeded starts are trapped on it at 0.468 and 0.471):
        # the clear end is decided again by the class-seeded search; a hit there moves the lower end up and the
        # search climbs on from it
        # the clear end's own step gets the second search's outcome (one step per lambda: appended, the lambda
        # was in ``steps`` twice, first cleared, then hit or cleared again)
        again = recheck_clear_end(problem, hi, rule, rng, known)
        if again is None:
            break
        j = max(k for k, x in enumerate(decisions) if x.lam == hi and not x.hit)
        decisions[j] = decisions[j].rechecked(again)
        if not again.hit:
            break
        lo, floor, lo_source = hi, hi, "witness"
        _found(problem, decisions[j], rule, seeds, classes, class_sims)   # carried to the next lambdas, as any hit
        # the upper end goes back to the next lambda above that was cleared (by the same search that missed here:
        # should it end as the clear end, it is searched again too), and the search climbs from the new lower end
        # as it climbed from lambda*, in steps that double while each has a witness, from one bracket width:
        # lambda_c lies just above a clear end the second search hit at, and bisecting from the far upper end
        # cost N = 7 quadratic six clear steps between 1.2 and 0.4775 (~3200 simulations)
        hi = min([x.lam for x in decisions if not x.hit and x.lam > lo and not x.is_open(rule)] + [float(lam_hi)])
        climbing, step = True, rule.rel_width * lo
        if steps >= rule.max_steps:   # every pass of the inner loop takes a step: this ends
            break
    # still too wide, the lambdas between undecided (runs held near a class's end): the lower end that would close
    # the bracket is searched near the attracting classes confirmable there
    up = lift_lower_end(problem, lo, hi, rule, rng, known) if hi - lo > rule.rel_width * hi else None
    if up is not None:
        decisions.append(up)
        if up.hit:
            lo, lo_source = up.lam, "witness"
    sims = sum(x.simulations for x in decisions) + class_sims[0]
    above = verify_above(problem, hi, lam_hi, rule, rng, known)
    sims += above.simulations
    status = "bracketed" if hi - lo <= rule.rel_width * hi else "inconclusive"
    undecided = [x.lam for x in decisions if not x.hit and x.is_open(rule)]
    if status == "bracketed":
        reason = ""
    elif undecided:
        reason = (f"undecided lambdas (more than {rule.max_undecided:.0%} of the starts neither converged nor "
                  "trapped, or starts near a trapping class that holds runs there) between the witness and the clear "
                  f"end: {', '.join(f'{x:.4g}' for x in undecided)}")
    else:
        reason = f"{rule.max_steps} steps without the width"
    if above.hit:
        status, reason = "inconclusive", (f"a witness above the bracket, at lambda = {above.lam:.6g} (lambda drawn "
                                          f"uniformly in [hi, {lam_hi:.6g}]): the failure set does not shrink "
                                          "monotonically here, lambda_c >= that value")
        lo, lo_source = above.lam, "witness above the bracket"
    ends = tuple(r for kc in known if kc.seed.n == getattr(problem, "n", None) and math.isfinite(hi)
                 for r in [class_end_row(kc, lo, hi, conv_tol=problem.rule.conv_tol, abut=rule.rel_width * hi)]
                 if r is not None)
    outlive = tuple(r for kc in known if kc.seed.n == getattr(problem, "n", None)
                    for r in [class_above_row(kc, hi, conv_tol=problem.rule.conv_tol, abut=rule.rel_width * hi)]
                    if r is not None)
    return Threshold(status, lo, hi, lo_source, tuple(decisions), sims, above.bound(rule.confidence), rule.confidence,
                     rule.text(), reason=reason, above=above, undecided_classes=tuple(class_row(k) for k in known),
                     class_ends=ends, classes_above=outlive)


def class_row(kc) -> dict:
    """What the ledger records of a class the undecided starts were classified against."""
    if kc.row:
        return kc.row
    p = kc.seed.problem
    return {"id": kc.seed.id, "n": p.n, "potential": p.potential, "lambda": kc.seed.lam,
            "edges": [list(e) for e in p.edges], "modes": list(p.modes),
            "critical_point_X": [list(map(float, x)) for x in kc.seed.X], "lambda_vanish": kc.vanish}


def _found(problem, d: Decision, rule: DecisionRule, seeds: list, classes: list, cost: list) -> None:
    """A witness at ``d.lam``: its classes for the class-seeded search (:func:`_add_classes`), and its point run
    again at the next lambdas (``seeds``: the latest trapped points of lower lambda, ``rule.n_carried`` of them
    carried, the targeted search's population kept)."""
    _add_classes(problem, d, rule, classes, cost)
    seeds.append(np.asarray(d.witness_u, float))
    # keep the latest seeds: the targeted search's population, else all (``del seeds[:-k if t else len(seeds)]``
    # read as ``del seeds[:len(seeds)]`` without a targeted search: every seed was dropped at each hit)
    del seeds[:-(rule.targeted.population if rule.targeted else len(seeds))]


def _add_classes(problem, d: Decision, rule: DecisionRule, classes: list, cost: list) -> None:
    """Add the classes of the witness of ``d`` (one reference run, added to ``cost[0]``), as long as no known
    class exists at its lambda (a class alive there already seeds the search)."""
    if rule.classes is None or not hasattr(problem, "batch") or any(c.at(d.lam) is not None for c in classes):
        return
    got, n_ref, _notes = witness_classes(problem, d.lam, d.witness_u)
    cost[0] += n_ref
    classes.extend(got)


def verify_above(problem, hi: float, lam_hi: float, rule: DecisionRule, rng: np.random.Generator,
                 known=None) -> Decision:
    """``n_above`` starts, each with its own lambda uniform in [hi, lam_hi] and a uniform initial state: the sample
    the bound "above lambda_c_hi" rests on (no monotonicity assumed). ``lam`` of a hit is the witness's."""
    U = rng.uniform(size=(rule.n_above, problem.dim))
    lams = rng.uniform(hi, lam_hi, size=rule.n_above)
    scores, status = problem.evaluate(lams, U)
    sims = len(U) + int(np.sum(~(scores < math.log10(problem.rule.conv_tol))))
    u, n_rep, w, lam_w = replay_best(problem, lams, U, scores, status, rule, known)
    n_und, n_fail = int(np.sum(status == "undecided")), int(np.sum(status == "failed"))
    return Decision(hi if lam_w is None else lam_w, u is not None, len(U), n_und, n_fail, 0, sims + n_rep,
                    None if u is None else u.tolist(), w)
