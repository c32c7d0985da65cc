"""Theorem 2's thresholds for the ledger's ``"thresholds"`` section: ``repair_thm2_rational_feasible`` (radius
graph, rational barrier, finite join rule) bracketed by the same bisection and the same hit rule as Theorem 1's
(:mod:`.thresholds`), the runs batched with their switches (:mod:`.switching_batch`), the lower end's witness
shrunk (:mod:`.threshold_witness`).

Quick: N = 4, quadratic field, bracket <= 4 % relative (a switching run costs several static ones:
the joining edge's potential sets off stiff, fast motion), 48 uniform starts per lambda and 64 above the bracket,
a cross-entropy search of 16 simulations per clear lambda (N = 5, with 24 and 48, is in the full profile only:
the quick budget). Full: N = 4 ... 7, quadratic, <= 0.5 %, 96 and 192, on Theorem 1's full screening horizon
T = 60, undecided runs classified against the trapping classes of their final graph (:mod:`.switching_end_states`;
the quick profile does not classify); run on its own by ``flexflock thresholds --profile full --theorem 2`` (one Dask task per N,
:mod:`.threshold_run`).
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

from proofs_numeric.core.profiles import Horizon, RunProfile
from proofs_numeric.searches.class_confirm import ClassConfirm
from proofs_numeric.searches.shrink import ShrinkOptions
from proofs_numeric.searches.switching_problem import SwitchingProblem
from proofs_numeric.searches.targeted import CrossEntropy
from proofs_numeric.searches.threshold_witness import shrink_threshold_witness
from proofs_numeric.searches.thresholds import DecisionRule, bisect_threshold
from proofs_numeric.searches.undecided import UndecidedRule

__all__ = ["SWITCHING_PROFILES", "SwitchingThresholdProfile", "switching_entry", "switching_threshold_section"]


@dataclass(frozen=True)
class SwitchingThresholdProfile:
    """Which switching thresholds a profile brackets and how (``lam_hi``: upper end of the first bracket, below
    ln(r/d_nom) = 1.609 as the claim requires)."""

    cases: tuple                       # ((N, field), ...)
    rule: DecisionRule
    lam_hi: float = 0.6
    seed: int = 20261220
    shrink: ShrinkOptions = field(default_factory=ShrinkOptions)
    rule_by_n: tuple = ()              # ((N, DecisionRule), ...): a case's own rule where the default is too weak
    horizon: Horizon | None = None     # screening horizon T (None: the run profile's static campaign horizon)

    def screening_horizon(self, prof) -> Horizon:
        return self.horizon or prof.campaigns.horizon("static")

    def case_seed(self, n: int, field_name: str) -> int:
        return self.seed + 1000 * n + (field_name == "cubic")

    def rule_of(self, n: int) -> DecisionRule:
        return dict(self.rule_by_n).get(n, self.rule)

    def to_dict(self) -> dict:
        return asdict(self)


SWITCHING_PROFILES = {
    # quick: N = 4 only -- N = 5 cost 13.5 CPU s of the quick ledger's 37 s of thresholds (issue 22's budget: the
    # quick profile adds at most 45 s to a cold make verify); it is bracketed by the full profile (N = 4 ... 7), and
    # the ledger lists it under "thresholds_full_only" so that the report says where it is
    "quick": SwitchingThresholdProfile(((4, "quadratic"),),
                                       DecisionRule(n_uniform=24, n_above=48, rel_width=0.04, max_replays=2,
                                                    targeted=CrossEntropy(budget=16, population=8, elite=2,
                                                                          max_replays=2)),
                                       shrink=ShrinkOptions(max_checks=3),
                                       # N = 4 fails rarely between 0.2 and lambda_c (a few per cent of the starts):
                                       # twice the starts, at a third of N = 5's cost per start
                                       rule_by_n=((4, DecisionRule(n_uniform=48, n_above=64, rel_width=0.04,
                                                                   max_replays=2,
                                                                   targeted=CrossEntropy(budget=16, population=8,
                                                                                         elite=2, max_replays=2))),)),
    # full: undecided runs classified against the trapping classes of their final graph (the collinear triple of
    # the rational barrier held 26 of 96 N = 5 starts undecided at lambda = 0.3174, all metastable), which lets the
    # bracket reach Theorem 1's full width
    # N = 7 since session 25: 1958 simulations, 124 CPU s (about 2 min idle; 859 s wall at load ~20)
    "full": SwitchingThresholdProfile(tuple((n, "quadratic") for n in range(4, 8)),
                                      DecisionRule(n_uniform=96, n_above=192, rel_width=0.005,
                                                   targeted=CrossEntropy(budget=64), undecided=UndecidedRule(),
                                                   by_class=ClassConfirm(seeded=16, recheck=128)),
                                      lam_hi=1.2,
                                      # Theorem 1's full screening horizon: the trap rule's windows scale with T,
                                      # and the full campaigns' T = 150 would cost 2.5x per run for the same rule
                                      horizon=Horizon(60.0, 121)),
}


def switching_entry(n: int, field_name: str, tp: SwitchingThresholdProfile, horizon) -> dict:
    """One ledger entry (schema in docs/ledger.md), with the shrunk lower-end witness under ``witness_shrunk``."""
    t0 = time.perf_counter()
    problem = SwitchingProblem(n, field_name, horizon)
    rule = tp.rule_of(n)
    th = bisect_threshold(problem, tp.lam_hi, rule, seed=tp.case_seed(n, field_name)).to_dict()
    out = {**problem.describe(), "lambda_star": problem.lambda_star, "horizon": horizon.t_end,
           "seed": tp.case_seed(n, field_name),
           "trap_rule": asdict(problem.rule), "decision": asdict(rule), **th}
    out["witness_shrunk"] = shrink_threshold_witness(problem, th, tp.shrink)
    if out["witness_shrunk"]:
        out["simulations"] += out["witness_shrunk"]["checks"]
    out["wall_s"] = round(time.perf_counter() - t0, 2)
    return out


def switching_threshold_section(prof: RunProfile, tp: SwitchingThresholdProfile) -> list:
    """Theorem 2's thresholds ``tp`` brackets, at ``tp``'s screening horizon for ``prof``, in case order."""
    horizon = tp.screening_horizon(prof)
    return [switching_entry(n, f, tp, horizon) for n, f in tp.cases]
