"""The ledger's ``"thresholds"`` section: lambda_c(N) beside lambda*(N) for the repaired claims (the phase
diagram of issue 22), per profile.

Quick: Theorem 1's repair (``repair_thm1_feasible``) on K_4 and K_5, quadratic field, bracket <= 2 %
relative, 64 uniform starts per lambda and 96 above the bracket. Full: K_4 ... K_8, quadratic and cubic
fields, <= 0.5 %, 200 starts per lambda and 400 above, on the quick screening horizon (T = 60: the trap rule's
windows scale with T, so the full campaigns' T = 150 would cost 2.5x per run for the same rule). The full profile's
Theorem 1 cases run on their own, on Dask (:mod:`.threshold_run`, ``flexflock thresholds``).
Theorem 2's rational-barrier repair (switching radius graph) follows, from :mod:`.switching_section`. Each
entry's lower-end witness is shrunk (``witness_shrunk``, :mod:`.threshold_witness`).
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

from proofs_numeric.core.profiles import Horizon, RunProfile
from proofs_numeric.searches.class_confirm import ClassConfirm
from proofs_numeric.searches.problems import StaticProblem
from proofs_numeric.searches.shrink import ShrinkOptions
from proofs_numeric.searches.switching_section import (
    SWITCHING_PROFILES,
    SwitchingThresholdProfile,
    switching_threshold_section,
)
from proofs_numeric.searches.targeted import CrossEntropy
from proofs_numeric.searches.threshold_witness import shrink_threshold_witness
from proofs_numeric.searches.thresholds import DecisionRule, bisect_threshold
from proofs_numeric.searches.undecided import UndecidedRule

#: how the lower-end witness of each Theorem 1 threshold is shrunk (each check a tight replay on 30 T)
SHRINK = ShrinkOptions(max_checks=3)

__all__ = ["THRESHOLD_PROFILES", "ThresholdProfile", "full_only_cases", "threshold_section"]


@dataclass(frozen=True)
class ThresholdProfile:
    """Which thresholds a profile brackets and how (``lam_hi``: upper end of the first bracket; ``horizon``: the
    screening horizon T, None for the profile's static campaign horizon; ``switching``: Theorem 2's switching
    thresholds, None for none)."""

    cases: tuple                       # ((N, field), ...)
    rule: DecisionRule
    lam_hi: float = 0.6
    seed: int = 20261219
    horizon: Horizon | None = None
    switching: SwitchingThresholdProfile | None = None

    def screening_horizon(self, prof) -> Horizon:
        return self.horizon or prof.campaigns.horizon("static")

    def case_seed(self, n: int, field_name: str) -> int:
        return self.seed + 1000 * n + (field_name == "cubic")

    def to_dict(self) -> dict:
        return asdict(self)


THRESHOLD_PROFILES = {
    "quick": ThresholdProfile(((4, "quadratic"), (5, "quadratic")),
                              DecisionRule(n_uniform=64, n_above=96, rel_width=0.02, max_replays=8,
                                           targeted=CrossEntropy(budget=32, max_replays=2), undecided=UndecidedRule()),
                              lam_hi=0.6,
                              switching=SWITCHING_PROFILES["quick"]),
    "full": ThresholdProfile(tuple((n, f) for f in ("quadratic", "cubic") for n in range(4, 9)),
                             DecisionRule(n_uniform=200, n_above=400, rel_width=0.005,
                                          targeted=CrossEntropy(budget=160), undecided=UndecidedRule(),
                                          by_class=ClassConfirm(seeded=16, recheck=128)), lam_hi=1.2,
                             horizon=Horizon(60.0, 121), switching=SWITCHING_PROFILES["full"]),
}


def threshold_entry(n: int, field_name: str, tp: ThresholdProfile, horizon) -> dict:
    """One ledger entry (schema in docs/ledger.md)."""
    t0 = time.perf_counter()
    problem = StaticProblem(n, field_name, horizon)
    th = bisect_threshold(problem, tp.lam_hi, tp.rule, seed=tp.case_seed(n, field_name))
    out = {**problem.describe(), "lambda_star": problem.lambda_star, "horizon": horizon.t_end,
           "seed": tp.case_seed(n, field_name),
           "trap_rule": asdict(problem.rule), "decision": asdict(tp.rule), **th.to_dict()}
    out["witness_shrunk"] = shrink_threshold_witness(problem, out, SHRINK)
    out["simulations"] += (out["witness_shrunk"] or {}).get("checks", 0)
    out["wall_s"] = round(time.perf_counter() - t0, 2)
    return out


def threshold_section(prof: RunProfile, tp: ThresholdProfile) -> list:
    """The thresholds ``tp`` brackets, at ``tp``'s screening horizon for ``prof``, in case order."""
    horizon = tp.screening_horizon(prof)
    switching = switching_threshold_section(prof, tp.switching) if tp.switching is not None else []
    return [threshold_entry(n, f, tp, horizon) for n, f in tp.cases] + switching


def _cases(tp: ThresholdProfile) -> set:
    out = {("repair_thm1_feasible", n, f) for n, f in tp.cases}
    if tp.switching is not None:
        out |= {("repair_thm2_rational_feasible", n, f) for n, f in tp.switching.cases}
    return out


def full_only_cases(tp: ThresholdProfile, full: ThresholdProfile | None = None) -> list:
    """The ledger's ``"thresholds_full_only"``: the cases the full profile brackets and ``tp`` does not, as
    {claim, n, field, profile, command} in a stable order (so that a report of a quick ledger says where the others
    are instead of leaving them out silently); [] for the full profile itself."""
    full = THRESHOLD_PROFILES["full"] if full is None else full
    if tp is full:
        return []
    return [{"claim": c, "n": n, "field": f, "profile": "full",
             "command": "flexflock thresholds --profile full" + ("" if c == "repair_thm1_feasible" else " --theorem 2")}
            for c, n, f in sorted(_cases(full) - _cases(tp))]
