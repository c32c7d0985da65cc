"""What the lambda_c bisection (:mod:`.thresholds`) returns: one lambda decided (:class:`Decision`), the bracket
with its evidence (:class:`Threshold`), and the failure-probability bound they both state."""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from scipy.stats import beta

from flexflock_base.errors import InvalidArgument
from proofs_numeric.searches.threshold_rule import DecisionRule
from proofs_numeric.searches.undecided import KINDS

__all__ = ["Decision", "Threshold", "failure_bound"]


def failure_bound(failures: int, n: int, confidence: float = 0.95) -> float:
    """One-sided Clopper-Pearson upper bound on a probability after ``failures`` in ``n`` (1 - a^(1/n) at 0)."""
    if n <= 0:
        return 1.0
    if failures >= n:
        return 1.0
    return float(beta.ppf(confidence, failures + 1, n - failures))


@dataclass(frozen=True)
class Decision:
    """One lambda decided: ``hit`` (a replayed witness) or not, with what it cost.

    ``recheck``: the clear end's second search at this lambda (:func:`.threshold_seeded.recheck_clear_end`), folded
    into its step by :meth:`rechecked`, {"starts", "simulations", "hit"}; None when it was not searched again."""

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
    recheck: dict | None = None

    def rechecked(self, again: Decision) -> Decision:
        """This step with the second search ``again`` at the same lambda folded in: one step per lambda, whose
        ``hit`` and witness are the second search's when it hit, its starts counted in ``n_targeted`` and its cost
        in ``simulations`` (the uniform starts and their counts stay this step's)."""
        if again.lam != self.lam or self.hit:
            raise InvalidArgument(f"Decision.rechecked: a second search at {again.lam} folded into a step at {self.lam} "
                             f"(hit {self.hit})")
        hit = again.hit
        return replace(self, hit=hit, n_targeted=self.n_targeted + again.n_targeted,
                       simulations=self.simulations + again.simulations,
                       witness_u=again.witness_u if hit else self.witness_u, witness=again.witness if hit else self.witness,
                       recheck={"starts": again.n_targeted, "simulations": again.simulations, "hit": hit})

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
    (:func:`.class_confirm.class_end_row`): lambda_c then rests on a computed object. ``classes_above``: the
    certified attracting classes alive (max|e*| >= conv_tol) at the clear end and ending above the bracket
    (:func:`.class_confirm.class_above_row`): the bracket then holds for the sampled starts only.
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
    classes_above: tuple = ()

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
                "rests_on_class_end": list(self.class_ends), "attracting_above": list(self.classes_above)}
