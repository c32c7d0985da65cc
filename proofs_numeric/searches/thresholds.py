"""lambda_c of a repaired claim by bisection on lambda, each side decided by a stated rule.

lambda_c = inf { lambda : no start converges to a trapping state } (some runs fail, i.e. e does not -> 0,
for lambda below it). The search keeps a bracket [lo, hi]:

* **lo** starts at lambda*_N, the closed-form feasibility threshold (below it and at it no configuration with
  e = 0 exists: every start fails; :mod:`proofs_numeric.equilibria.feasibility`); it moves up only to a lambda with a
  **witness**: a start whose screening run (batched, horizon T) is not converged, whose continuation to
  10 T passes the trap rule (:mod:`.trapped_runs`, the rule :class:`proofs_numeric.core.rules.TrapRule`), and whose replay by the reference simulator at 100x tighter
  tolerances on [0, 30 T] passes it again, as does a replay on [0, 300 T] (``confirm_factor``: metastable states
  sat near max|e| = 0.009 past 30 T and converged by 116 T). The candidates of a lambda are the latest trapped
  points of lower lambda (``n_carried``), then its screen's trapped starts, then its undecided ones.
* the search gallops up from lambda* (steps doubling while each lambda has a witness, each step's trapped
  starts seeding the targeted search of the next) and bisects from the first lambda without one;
* **hi** starts at ``lam_hi`` (which must itself be decided "no hit", else the result is INCONCLUSIVE); it
  moves down to a lambda where ``n_uniform`` independent uniform starts (the claim's sampling distribution)
  plus the targeted search (:mod:`.targeted`, seeded with the trapped starts of lower lambda) gave no witness
  and at most ``max_undecided`` of the starts are *undecided* (neither converged nor trapped by 30 T); a lambda
  with more undecided starts moves neither end ("floor": the search goes on above it). Failure probabilities are
  bounded by the one-sided Clopper-Pearson bound at ``confidence`` with the undecided starts counted as
  failures: 1 - 0.05^(1/n) ~ 3/n at 95 % when none is undecided.

Bisection assumes the failure set shrinks as lambda grows (stated in every result's ``rule``). The reported
bound does not: it comes from a final sample of ``n_above`` starts, each with lambda uniform in [hi, lam_hi] and a
uniform initial state (a witness there makes the result inconclusive, with lo moved to it). A statement
"convergence for lambda >= hi" is therefore SUPPORTED with that bound, never PROVED.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np
from scipy.stats import beta

from flexflock_base.errors import InvalidArgument
from proofs_numeric.searches import undecided as static_ends
from proofs_numeric.searches.class_confirm import (
    ClassConfirm,
    ClassConfirmed,
    attracting_alive,
    class_end_row,
    confirm_by_class,
    pair_states_of,
)
from proofs_numeric.searches.class_seeded import ClassSearch, class_search, class_starts, witness_classes
from proofs_numeric.searches.targeted import CrossEntropy, targeted_search
from proofs_numeric.searches.undecided import KINDS, UndecidedRule

__all__ = ["Decision", "DecisionRule", "Threshold", "bisect_threshold", "failure_bound", "recheck_clear_end", "seeded_near_classes"]


@dataclass(frozen=True)
class DecisionRule:
    """How one lambda is decided (module docstring).

    Attributes
    ----------
    n_uniform : int
        Independent uniform starts per lambda.
    rel_width : float
        Stop when (hi - lo) <= rel_width x hi.
    confidence : float
        Of the failure-probability bound.
    max_replays : int
        Candidates replayed at tight tolerances per lambda before giving up on them: the screen's trapped starts,
        then its undecided ones (on the long replay alone), highest score first.
    targeted : CrossEntropy or None
        The targeted search run at each lambda when the uniform starts found no witness (None: none).
    max_steps : int
    n_carried : int
        The latest this many trapped points of lower lambda (witnesses and starts the screen called trapped) are
        run again at each lambda before its uniform starts: a trapping basin shrinks as lambda grows, and a rare
        failure a fresh sample misses is found where it was last seen (without this two seeds bracketed N = 4 at
        [0.2672, 0.2714] and [0.2714, 0.2757]: one cleared the lambda the other had a witness at).
    confirm_factor : float
        A candidate the tight replay on [0, replay_factor T] calls trapped is a witness only if a replay on
        [0, confirm_factor T] does too (the rule's windows on [T, confirm_factor T]); else it counts as
        undecided. 0: no such check. Why 300: an N = 5 witness at
        lambda = 0.3412 passed the rule on 30 T (m = 0.0089 at 28 T), sat at 0.0087 until 72 T and converged by
        116 T (a metastable state); an N = 4 witness at 0.2714 moved from m = 0.0095 to a second plateau at
        0.0075 between 45 T and 72 T and stayed there to 300 T, which the plateau test on [50 T, 100 T] rejects.
    classes : ClassSearch or None
        The class-seeded search (:mod:`.class_seeded`) run at each lambda still without a witness, from the
        trapping classes of the witnesses of lower lambda (each witness classified once, its reference run
        counted) that exist at that lambda (None: none).
    max_undecided : float
        A lambda without a witness is *clear* (hi moves there) only if at most this fraction of its uniform
        starts is undecided; otherwise it is *undecided* and moves neither end.
    undecided : UndecidedRule or None
        Undecided starts classified against the trapping classes (:mod:`.undecided`; classes found from the
        end states of the screen's trapped starts, Newton only): a start near a saddle class ("metastable") or
        past a class's end ("ghost") no longer counts towards ``max_undecided`` (it still counts as a failure
        in every bound); None: no classification.
    by_class : ClassConfirm or None
        A candidate whose long replay the trap rule leaves undecided is still a witness when it stays on a
        certified attracting member of a known class whose max|e*| is at least conv_tol
        (:mod:`.class_confirm`; near a class's end e* is below the rule's margin); such candidates (undecided
        starts near a class that holds runs) are replayed first among the undecided ones. None: the trap rule
        alone.
    n_above : int
        Starts of the final sample above the bracket (lambda uniform in [hi, lam_hi]).
    seed_fraction : float
        The first lambda decided after the upper end is lo + seed_fraction (hi - lo), close to lambda* where
        failures are common; the steps then double while each has a witness (galloping), and bisection
        starts at the first without.
    """

    n_uniform: int = 48
    rel_width: float = 0.02
    confidence: float = 0.95
    max_replays: int = 16
    targeted: CrossEntropy | None = field(default_factory=CrossEntropy)
    max_steps: int = 40
    seed_fraction: float = 0.02
    n_above: int = 48
    max_undecided: float = 0.25
    n_carried: int = 8
    confirm_factor: float = 300.0
    classes: ClassSearch | None = None
    undecided: UndecidedRule | None = None
    by_class: ClassConfirm | None = None

    def __post_init__(self):
        if self.n_uniform < 1 or not (0 < self.rel_width < 1) or not (0 < self.confidence < 1) or self.max_replays < 1:
            raise InvalidArgument(f"DecisionRule: bad settings {asdict(self)}")
        if self.by_class is not None and (self.undecided is None or not self.confirm_factor):
            raise InvalidArgument("DecisionRule: by_class needs undecided (the known classes) and confirm_factor > 0")

    def text(self) -> str:
        t = self.targeted
        long = (f" and a replay on [0, {self.confirm_factor:g} T] passes it too (metastable states)"
                if self.confirm_factor else "")
        return (f"hit: a start not converged at T whose continuation to 10 T and whose replay at 100x tighter "
                f"tolerances on [0, 30 T] both pass the trap rule (decay bound on max|e| at geometrically spaced "
                f"times){long}; up to {self.max_replays} candidates per lambda are replayed, the screen's trapped "
                f"starts first, then its undecided ones; clear (no hit): the latest {self.n_carried} trapped points "
                f"of lower lambda run again, {self.n_uniform} independent uniform starts"
                + (f" and a cross-entropy search of {t.budget} simulations seeded at the trapped starts of lower "
                   "lambda" if t else "")
                + (f" plus {self.classes.budget} starts near the trapping classes of the witnesses of lower lambda "
                   "that exist at lambda" if self.classes else "")
                + f" without a hit, at most {self.max_undecided:.0%} of the uniform starts undecided"
                + (f"; {self.by_class.text()}" if self.by_class else "")
                + (f" (a start whose end lies near a saddle trapping class that escapes by {self.undecided.escape_efolds:g} "
                   "e-folds within the long replay, or past a class's end, is decided as not "
                   "trapped there for this count, and still counted as a failure in the bounds; a start near a class that "
                   "holds runs at lambda makes it undecided; a replay that passes the trap "
                   "rule but ends near such a class is metastable, not a witness)" if self.undecided else "")
                + f" (bisection assumes "
                f"the failure set shrinks as lambda grows); bound: {self.n_above} final starts with lambda uniform in "
                f"[lambda_c_hi, upper end] and uniform states, one-sided Clopper-Pearson at {self.confidence:.0%} "
                "with undecided starts counted as failures (a hit there makes the result inconclusive)")


def failure_bound(failures: int, n: int, confidence: float = 0.95) -> float:
    """One-sided Clopper-Pearson upper bound on a probability after ``failures`` in ``n`` (1 - a^(1/n) at 0)."""
    if n <= 0:
        return 1.0
    if failures >= n:
        return 1.0
    return float(beta.ppf(confidence, failures + 1, n - failures))


@dataclass(frozen=True)
class Decision:
    """One lambda decided: ``hit`` (a replayed witness) or not, with what it cost."""

    lam: float
    hit: bool
    n_uniform: int
    n_undecided: int
    n_failed: int
    n_targeted: int
    simulations: int
    witness_u: list | None = None
    witness: dict | None = None
    classified: dict | None = None

    @property
    def n_open(self) -> int:
        """Undecided starts that no trapping class decides (``classified``: {class id: {kind: count}})."""
        done = sum(c for kinds in (self.classified or {}).values() for k, c in kinds.items() if KINDS[k])
        return self.n_undecided - done

    @property
    def n_class_trapped(self) -> int:
        """Undecided starts near a class that holds runs at this lambda (an attracting or slow trap)."""
        return sum(kinds.get("trapped", 0) for kinds in (self.classified or {}).values())

    def is_open(self, rule: DecisionRule) -> bool:
        """Too many undecided starts to call the lambda clear, or any near a class that holds runs here."""
        return self.n_open > rule.max_undecided * self.n_uniform or self.n_class_trapped > 0

    def bound(self, confidence: float) -> float:
        return failure_bound(self.n_undecided, self.n_uniform - self.n_failed, confidence)


@dataclass(frozen=True)
class Threshold:
    """Outcome of :func:`bisect_threshold`: the bracket [lo, hi] of lambda_c, its evidence and its cost.

    ``status`` "bracketed" or "inconclusive" (``reason`` says why). ``lo_source``: "feasibility theorem" or
    "witness". ``simulations``: every simulation spent (screens, continuations, replays, targeted search).
    ``class_ends``: the certified attracting classes whose end lies in (or next to) the bracket
    (:func:`.class_confirm.class_end_row`): lambda_c then rests on a computed object.
    """

    status: str
    lo: float
    hi: float
    lo_source: str
    decisions: tuple
    simulations: int
    failure_bound: float
    confidence: float
    rule: str
    reason: str = ""
    above: Decision | None = None
    undecided_classes: tuple = ()
    class_ends: tuple = ()

    def classified_totals(self) -> dict:
        """{class id: {kind: count}} over every step: how many undecided starts each class decided."""
        out: dict = {}
        for d in self.decisions:
            for cid, kinds in (d.classified or {}).items():
                for k, c in kinds.items():
                    out.setdefault(cid, {}).setdefault(k, 0)
                    out[cid][k] += c
        return out

    @property
    def hi_decision(self) -> Decision | None:
        return next((d for d in self.decisions if not d.hit and d.lam == self.hi), None)

    def to_dict(self) -> dict:
        hd = self.hi_decision
        return {"status": self.status, "lambda_c_lo": self.lo, "lambda_c_hi": self.hi, "lo_source": self.lo_source,
                "simulations": self.simulations, "failure_bound": self.failure_bound, "confidence": self.confidence,
                "failure_bound_trapped": (failure_bound(0, self.above.n_uniform - self.above.n_failed, self.confidence)
                                          if self.above else 1.0),
                "uniform_at_hi": hd.n_uniform if hd else 0, "undecided_at_hi": hd.n_undecided if hd else 0,
                "failure_bound_at_hi": hd.bound(self.confidence) if hd else 1.0,
                "above": asdict(self.above) if self.above else None,
                "rule": self.rule, "reason": self.reason, "steps": [asdict(d) for d in self.decisions],
                "undecided_classes": list(self.undecided_classes), "undecided_classified": self.classified_totals(),
                "rests_on_class_end": list(self.class_ends)}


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
        u, n_rep, w, _lam = _replay_best(problem, lam, C, c_scores, c_status, rule, known)
        if u is not None:
            return Decision(lam, True, 0, 0, 0, 0, carried_sims + n_rep, u.tolist(), w)
        carried_sims += n_rep
    U = rng.uniform(size=(rule.n_uniform, problem.dim))
    classified, first = None, None
    if rule.undecided is not None and hasattr(problem, "evaluate_ends"):
        scores, status, _Z, ends = problem.evaluate_ends(lam, U)
        classified, first = _classify_undecided(problem, lam, status, ends, rule, known)
        if ends_out is not None:     # the undecided starts' end states, to classify again when classes are found later
            ends_out["Z"] = ends[:, np.asarray(status) == "undecided"]
    else:
        scores, status = problem.evaluate(lam, U)
    seeds.extend(U[k] for k in np.flatnonzero(status == "trapped"))
    # the screens, plus one continuation to 10 T (and 30 T if undecided there) for each start not converged at T
    sims = carried_sims + len(U) + int(np.sum(~(scores < math.log10(problem.rule.conv_tol))))
    hit = _replay_best(problem, lam, U, scores, status, rule, known, first if rule.by_class else None)
    sims += hit[1]
    n_und, n_fail = int(np.sum(status == "undecided")), int(np.sum(status == "failed"))
    if hit[0] is not None:
        return Decision(lam, True, len(U), n_und, n_fail, 0, sims, hit[0].tolist(), hit[2], classified)
    n_t = 0
    if rule.targeted is not None:  # without seeds the cross-entropy search starts from uniform points
        out = targeted_search(problem, lam, seeds, rng, rule.targeted, replay=lambda u: _decide_witness(problem, lam, u, rule, known=known))
        n_t = out.n_sims
        sims += out.n_sims + out.n_replays
        if out.witness_u is not None:
            return Decision(lam, True, len(U), n_und, n_fail, n_t, sims, list(out.witness_u), out.witness, classified)
    # the witnesses' classes alive at lam, and the screens' classes that attract there (a saddle's starts escape)
    screened = [kc.seed for kc in known or [] if (kc.at(lam) or ("",))[0] == "trapped"]
    alive = [c for c in [*classes, *screened] if c.at(lam) is not None] if rule.classes is not None else []
    if alive:
        out = class_search(problem, lam, alive, rng, rule.classes, replay=lambda u: _decide_witness(problem, lam, u, rule, known=known))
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


def seeded_near_classes(problem, lam: float, rule: DecisionRule, rng: np.random.Generator, known: list, *,
                        starts: int | None = None, replays: int | None = None):
    """The class-seeded targeted search: ``rule.by_class.seeded`` starts near the member at ``lam`` of each certified
    attracting class alive there (:func:`.class_confirm.attracting_alive`), inside the campaigns' sampling box
    (:func:`.class_seeded.class_starts`: the member's configuration scaled, turned, moved, jittered; headings
    uniform), screened like uniform starts; the screen's trapped starts and the undecided ones near a class that
    holds runs are replayed (up to ``seeded_replays``) through the same decider (:func:`_decide_witness`: trap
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
    near = [int(k) for k, g in zip(und, _labels(problem, lam, ends[:, und], rule.undecided, known))
            if g is not None and g[1] == "trapped"]
    order = np.argsort(-np.nan_to_num(scores, nan=-np.inf))
    near_set = set(near)
    cand = ([k for k in order if status[k] == "trapped"] + [k for k in order if k in near_set])[:n_replay]
    for j, k in enumerate(cand):
        a = _decide_witness(problem, lam, U[k], rule, long_only=status[k] == "undecided", known=known)
        if a.status == "trapped":
            return U[k].tolist(), len(U), n_sims, j + 1, a.to_dict()
    return None, len(U), n_sims, len(cand), None


def end_states_of(problem):
    """The end-state classifier of ``problem``: its ``end_states`` (a switching run ends on its own final graph,
    :mod:`.switching_end_states`), else :mod:`.undecided`'s for runs on K_N; both with the signatures of
    :func:`.undecided.classify_runs` and :func:`.undecided.discover`."""
    return getattr(problem, "end_states", None) or static_ends


def _sigma_min(problem, rule: DecisionRule) -> float:
    """The slowest unstable rate that makes a saddle metastable on the long replay (UndecidedRule.escape_efolds)."""
    return rule.undecided.escape_efolds / (max(rule.confirm_factor, problem.rule.replay_factor) * problem.T)


def _classify_undecided(problem, lam: float, status, ends, rule: DecisionRule, known: list) -> tuple[dict, list]:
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
            known.extend(end_states_of(problem).discover(ends[:, fresh], n, fld, lam, d_nom, known, sigma_min=_sigma_min(problem, rule)))
    und = np.flatnonzero(np.asarray(status) == "undecided")
    got = end_states_of(problem).classify_runs(ends[:, und], n, fld, lam, d_nom, known, ur) if und.size else []
    open_ = [k for k, g in zip(und, got) if g is None or not KINDS[g[1]]]
    if len(open_) > rule.max_undecided * len(status) and ur.max_polish:
        # too many open to clear this lambda: polish a few of them too (a new class, or a new member of a known
        # family that exists here when the one followed down in lambda does not)
        # the screen's trapped starts first (nearer their critical points than starts still on their way)
        pick = [*trapped[:ur.max_polish_open], *[k for k, g in zip(und, got) if g is None][:ur.max_polish]]
        if pick:
            known.extend(end_states_of(problem).discover(ends[:, pick], n, fld, lam, d_nom, known, sigma_min=_sigma_min(problem, rule)))
    labels = _labels(problem, lam, ends[:, und], ur, known)
    return _tally(labels), [int(k) for k, g in zip(und, labels) if g is not None and g[1] == "trapped"]


def _labels(problem, lam: float, Z: np.ndarray, ur: UndecidedRule, known: list) -> list:
    """(class id, kind) or None per end state of Z (nz, K)."""
    return end_states_of(problem).classify_runs(Z, problem.n, problem.field, lam, problem.batch.base.d_nom, known, ur) if Z.shape[1] else []


def _tally(labels: list) -> dict:
    out: dict = {}
    for g in labels:
        if g is not None:
            kinds = out.setdefault(g[0], {})
            kinds[g[1]] = kinds.get(g[1], 0) + 1
    return out


def _counts(problem, lam: float, Z: np.ndarray, ur: UndecidedRule, known: list) -> dict:
    """{class id: {kind: count}} of the end states Z (nz, K) near a known class."""
    return _tally(_labels(problem, lam, Z, ur, known))


def _decide_witness(problem, lam: float, u, rule: DecisionRule, *, long_only: bool = False, known=None):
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
    by_class = _by_class_here(problem, lam, rule, known)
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
        own = end_states_of(problem).discover(z[:, None], n, fld, lam, d_nom, [], sigma_min=_sigma_min(problem, rule))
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


def _by_class_here(problem, lam: float, rule: DecisionRule, known) -> bool:
    """Can a class confirm a witness at ``lam`` (rule.by_class set, a certified attracting class alive there)?"""
    if rule.by_class is None or not known or not hasattr(problem, "replay_path"):
        return False
    return bool(attracting_alive(known, problem.n, lam, problem.rule.conv_tol))


def _replay_best(problem, lam, U, scores, status, rule, known=None, first=None):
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
        a = _decide_witness(problem, float(lams[k]), U[k], rule, long_only=status[k] == "undecided", known=known)
        if a.status == "trapped":
            return U[k], j + 1, a.to_dict(), float(lams[k])
    return None, len(cand), None, None


def bisect_threshold(problem, lam_hi: float, rule: DecisionRule = DecisionRule(), *, seed: int = 0) -> Threshold:
    """Bracket lambda_c of ``problem`` between its lambda_star and ``lam_hi`` (module docstring)."""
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
                    decisions[j] = replace(decisions[j], classified=_counts(problem, decisions[j].lam, Z, rule.undecided,
                                                                            known))
                open_ = [x.lam for x in decisions if not x.hit and x.is_open(rule)]
                cleared = [x.lam for x in decisions[:-1] if not x.hit and lo < x.lam < hi and x.lam not in open_]
                if cleared:
                    hi, climbing = min(cleared), False
                floor = max([lo] + [v for v in open_ if v < hi])
            if d.hit:
                lo, floor, lo_source, step = mid, mid, "witness", 2 * step
                _add_classes(problem, d, rule, classes, class_sims)
                seeds.append(np.asarray(d.witness_u, float))
                del seeds[:-rule.targeted.population if rule.targeted else len(seeds)]  # keep the latest seeds
            elif d.is_open(rule):
                floor, step = mid, 2 * step
            else:
                hi, climbing = mid, False
        # a lambda cleared before a class alive there was known (at N = 7 the 5/7/9 class was found at a lower
        # step than the one that cleared 0.46605, and class-seeded starts are trapped on it at 0.468 and 0.471):
        # the clear end is decided again by the class-seeded search; a hit there moves the lower end up and the
        # bisection goes on above it
        again = recheck_clear_end(problem, hi, rule, rng, known)
        if again is None:
            break
        decisions.append(again)
        if not again.hit:
            break
        lo, floor, lo_source = hi, hi, "witness"
        hi = min([x.lam for x in decisions if not x.hit and x.lam > lo and not x.is_open(rule)] + [float(lam_hi)])
        climbing = False
        if steps >= rule.max_steps:   # every pass of the inner loop takes a step: this ends
            break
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
    return Threshold(status, lo, hi, lo_source, tuple(decisions), sims, above.bound(rule.confidence), rule.confidence,
                     rule.text(), reason=reason, above=above, undecided_classes=tuple(_class_row(k) for k in known),
                     class_ends=ends)


def recheck_clear_end(problem, hi: float, rule: DecisionRule, rng: np.random.Generator, known: list) -> Decision | None:
    """The class-seeded search (:func:`seeded_near_classes`) at the clear end ``hi`` once the bisection has
    stopped, for the certified attracting classes alive there (found, possibly, only after ``hi`` was cleared);
    None where it does not apply (no ``rule.by_class.seeded``, no such class). Its starts are never part of a
    bound, so a miss leaves ``hi`` as it was; a hit is a confirmed witness at ``hi``."""
    bc = rule.by_class
    if bc is None or not bc.recheck_starts or not known or not hasattr(problem, "evaluate_ends"):
        return None
    if not attracting_alive(known, problem.n, hi, problem.rule.conv_tol):
        return None
    u, n_starts, n_s, n_r, w = seeded_near_classes(problem, hi, rule, rng.spawn(1)[0], known,
                                                   starts=bc.recheck_starts, replays=bc.recheck_replays)
    return Decision(hi, u is not None, 0, 0, 0, n_starts, n_s + n_r, u, w)


def _class_row(kc) -> dict:
    """What the ledger records of a class the undecided starts were classified against."""
    if kc.row:
        return kc.row
    p = kc.seed.problem
    return {"id": kc.seed.id, "n": p.n, "potential": p.potential, "lambda": kc.seed.lam,
            "edges": [list(e) for e in p.edges], "modes": list(p.modes),
            "critical_point_X": [list(map(float, x)) for x in kc.seed.X], "lambda_vanish": kc.vanish}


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
    u, n_rep, w, lam_w = _replay_best(problem, lams, U, scores, status, rule, known)
    n_und, n_fail = int(np.sum(status == "undecided")), int(np.sum(status == "failed"))
    return Decision(hi if lam_w is None else lam_w, u is not None, len(U), n_und, n_fail, 0, sims + n_rep,
                    None if u is None else u.tolist(), w)
