"""Search for spurious stationary points of the closed loop (the LaSalle step of both proofs).

Both proofs end with "the largest invariant set in {V' = 0} contains only e = 0". We look for states
where the closed loop does not move although max_ij |e_ij| >= delta:

* every agent at rest: v_i = omega_i = 0, equivalently H_i G_i^T = 0 (o_i, o_i^perp span R^2);
* every edge either at rest (e_ij = 0, s_ij inside its range) or with s_ij **at a bound** and e_ij of the
  matching sign -- the limit d_ij -> +-infinity of the ASP, where s saturates and K = ds/dd -> 0.

To express that limit, s_ij is the unknown, not d_ij: :func:`s_direct_model` swaps the model's policy for
one whose "d" *is* s (s(d) = d) and keeps its d-dot, so :func:`analysis.system.build_system` composes the
same generated kernels with s as the edge state. On the s-scale the ASP reads s' = K_s(s) tanh(e/2) with
K_s = ds/dd expressed in s (derived by sympy from the policy, :func:`s_rate_factor`), which vanishes
smoothly at the bounds: s at a bound is then an ordinary equilibrium of the compactified system.

The parts: :mod:`proofs_numeric.equilibria.stationary_model` (the s-scale model and the problem),
:mod:`proofs_numeric.equilibria.stationary_search` (multi-start IPOPT with float64 re-checks),
:mod:`proofs_numeric.equilibria.stationary_analysis` (Jacobians, LMI, attraction by simulation). This module analyses
the points found and turns them into verdicts.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from flexflock_base.settings import settings_type
from proofs_numeric.core.profiles import RunProfile, StationaryProfile
from proofs_numeric.core.verdict import Evidence, Kind, Verdict
from proofs_numeric.equilibria.feasibility import reference_lambda
from proofs_numeric.equilibria.stationary_analysis import (
    Attraction,
    Character,
    StationaryAnalysisOptions,
    attraction,
    characterise,
)
from proofs_numeric.equilibria.stationary_model import (
    StationaryProblem,
    compact_dynamics,
    make_problem,
    radius_edges,
    s_direct_model,
    s_inverse,
    s_rate_factor,
)
from proofs_numeric.equilibria.stationary_search import StationaryPoint, StationarySearchOptions, search

__all__ = [
    "CHECKER",
    "FAILED_STEP",
    "RADIUS_PROBLEMS",
    "AnalysedPoint",
    "ProblemAnalysis",
    "RadiusProblemOptions",
    "StationaryAnalysisOptions",
    "StationaryProblem",
    "StationarySearchOptions",
    "analyse_problem",
    "compact_dynamics",
    "make_problem",
    "profile_problems",
    "radius_edges",
    "s_direct_model",
    "s_inverse",
    "s_rate_factor",
    "search",
    "stationary_verdicts",
    "verdict_from_analysis",
]

CHECKER = "proofs_numeric.equilibria.stationary"

#: which proof step a mechanism breaks (keys: substrings of StationaryPoint.mechanisms())
FAILED_STEP = {
    "saturation": "boundedness: d_ij is not in the Lyapunov state z and runs to +-inf, so LaSalle does not apply "
                  "to the full state; in the limit K_ij = ds/dd -> 0, so H_ij K_ij -> 0 with e_ij != 0 "
                  "(the step 'H K = 0 only when e = 0' needs K > 0, i.e. bounded d)",
    "singular Hessian": "Case 1/Case 2: H_i G_i^T = 0 with G_i != 0 gives v_i = omega_i = 0 for every heading, "
                        "so Case 2's 'omega_i != 0' is false and the agent rests with e != 0",
    "critical point": "Case 1: dP_i/dX_i = 0 does not imply dP_i/de_ij = 0 -- edge forces can cancel "
                      "(and a potential with explicit mu-dependence, e.g. the log-barrier, has dp/dmu = 0 at e != 0)",
}


def _failed_steps(pt: StationaryPoint, policy_adaptive: bool) -> list[str]:
    out = [text for key, text in FAILED_STEP.items() if any(key in m for m in pt.mechanisms())]
    if not policy_adaptive:
        out.append("no adaptive spacing: the H K term of V' is absent, nothing forces e = 0 (not Theorem 1's setting)")
    return out


@dataclass(frozen=True)
class AnalysedPoint:
    """A stationary point with its local character, its attraction test(s) and the proof steps it breaks.

    ``attracting_verified``: a positive eigenvalue of the true (unicycle) linearisation means unstable,
    whatever a finite simulation shows; otherwise both simulations (rtol and tight_rtol) must stay captured.
    """

    point: StationaryPoint
    character: Character
    attraction: Attraction
    attraction_tight: Attraction | None
    failed_proof_steps: tuple

    @property
    def attracting_verified(self) -> bool:
        return bool(self.character.full_jacobian.n_pos == 0 and self.attraction.attracting
                    and self.attraction_tight is not None and self.attraction_tight.attracting)

    def to_dict(self) -> dict:
        return {"point": self.point.to_dict(), "character": self.character.to_dict(),
                "attraction": self.attraction.to_dict(),
                "attraction_tight": None if self.attraction_tight is None else self.attraction_tight.to_dict(),
                "attracting_verified": self.attracting_verified, "failed_proof_steps": list(self.failed_proof_steps)}


@dataclass(frozen=True)
class ProblemAnalysis:
    """Search statistics and the analysed points of one problem."""

    problem: StationaryProblem
    n_starts: int
    n_success: int
    n_accepted: int
    n_points: int
    points: tuple
    search_config: StationarySearchOptions
    analysis_config: StationaryAnalysisOptions

    def to_dict(self) -> dict:
        return {"problem": self.problem.label(), "edges": [list(e) for e in self.problem.edges],
                "n_starts": self.n_starts, "n_success": self.n_success, "n_accepted": self.n_accepted,
                "n_points": self.n_points, "n_analysed": len(self.points),
                "points": [p.to_dict() for p in self.points],
                "search_config": asdict(self.search_config), "analysis_config": asdict(self.analysis_config)}


def analyse_problem(prob: StationaryProblem, scfg: StationarySearchOptions, acfg: StationaryAnalysisOptions,
                    max_points: int = 6) -> ProblemAnalysis:
    """Search, then characterise and simulate the (at most ``max_points``) points found."""
    res = search(prob, scfg)
    points = []
    for pt in res.points[:max_points]:
        at = attraction(prob, pt, acfg)
        at_tight = attraction(prob, pt, acfg, rtol=acfg.tight_rtol, seed_offset=1) if at.attracting else None
        points.append(AnalysedPoint(pt, characterise(prob, pt, acfg), at, at_tight,
                                    tuple(_failed_steps(pt, prob.adaptive))))
    return ProblemAnalysis(prob, res.n_starts, res.n_success, res.n_accepted, len(res.points), tuple(points),
                           scfg, acfg)


def verdict_from_analysis(an: ProblemAnalysis, scfg: StationarySearchOptions) -> Verdict:
    lab = an.problem.label()
    acfg = an.analysis_config
    params = {k: lab[k] for k in ("field", "potential", "policy", "n", "graph", "lambda")}
    domain = (f"positions uniform in [-{scfg.box}, {scfg.box}]^2, log s uniform in its range, half the starts "
              f"after the reduced flow; seed {scfg.seed}; |e_k| >= {scfg.delta} d_nom")
    tol = {"residual_tol": scfg.residual_tol, "tight_residual_tol": scfg.tight_residual_tol,
           "edge_tol": scfg.edge_tol, "attract_dist": acfg.attract_dist, "rtol": acfg.rtol,
           "tight_rtol": acfg.tight_rtol}
    rerun = (f"flexflock stationary --field {lab['field']} --potential {lab['potential']} --policy {lab['policy']} "
             f"--n {lab['n']} --lambda {lab['lambda']!r} --starts {an.n_starts} --seed {scfg.seed} --json")
    attracting = [p for p in an.points if p.attracting_verified]
    details = {"n_points": an.n_points, "n_success": an.n_success, "n_accepted": an.n_accepted,
               "characters": [p.character.character for p in an.points],
               "max_abs_e": [p.point.max_abs_e for p in an.points]}
    if attracting:
        best = attracting[0].to_dict()
        kind, reason = Kind.FALSIFIED, ""
        summary = (f"attracting stationary point with max|e| = {best['point']['max_abs_e']:.4f} "
                   f"({'; '.join(best['point']['mechanisms'])}), re-verified at rtol {acfg.tight_rtol}")
        witness = {"point": best["point"], "character": best["character"], "attraction": best["attraction"],
                   "attraction_tight": best["attraction_tight"], "failed_proof_steps": best["failed_proof_steps"],
                   "rerun": rerun}
    elif an.n_success == 0:
        kind, summary, reason, witness = Kind.INCONCLUSIVE, "IPOPT failed at every start", "IPOPT failed everywhere", {}
    elif an.points:
        kind, witness = Kind.INCONCLUSIVE, {}
        reason = (f"{an.n_points} stationary point(s) with e != 0 found, none attracting: the claim is false as "
                  "stated (they lie in {V' = 0}), but only an attracting point counts as a falsification of convergence")
        summary = f"{an.n_points} non-attracting e != 0 stationary point(s)"
    else:
        kind, reason, witness = Kind.SUPPORTED, "", {}
        summary = f"no stationary point with max|e| >= {scfg.delta} d_nom in {an.n_starts} starts"
    ev = Evidence("multi-start CasADi+IPOPT stationary search, AD Jacobians, Lyapunov LMI (Clarabel), "
                  "simulation (CVODES)", summary, samples=an.n_starts, domain=domain, tolerances=tol,
                  witness=witness, reason=reason, details=details)
    return Verdict("invariant_set_only_e0", params, kind, ev, CHECKER)


@settings_type("stationary_radius_problems")
@dataclass(frozen=True)
class RadiusProblemOptions:
    """The radius-graph problems: positions uniform in [-box, box]^2 from ``seed``, edges closer than r."""

    seed: int = 20240505
    box: float = 2.0
    r: float = 2.5


RADIUS_PROBLEMS = RadiusProblemOptions()


def profile_problems(prof: StationaryProfile) -> list[StationaryProblem]:
    """The problems of a profile's stationary part: per field and potential, ASP at lambda = 1 and lambda*/2,
    the fixed law, and random radius graphs."""
    probs = []
    for fld in ("quadratic", "cubic"):
        for pot in ("quadratic", "log_barrier"):
            for n in prof.ns:
                probs.append(make_problem(fld, "asp", pot, n, lam=1.0))
                lam_star = reference_lambda(n)
                if lam_star:
                    probs.append(make_problem(fld, "asp", pot, n, lam=0.5 * lam_star))
                probs.append(make_problem(fld, "fixed", pot, n, lam=1.0))
    rp = RADIUS_PROBLEMS
    rng = np.random.default_rng(rp.seed)
    for n in prof.radius_ns:
        pos = rng.uniform(-rp.box, rp.box, (n, 2))
        edges = radius_edges(pos, rp.r)
        if edges:
            probs.append(make_problem("quadratic", "asp", "log_barrier", n, edges, lam=1.0, graph="radius"))
    return probs


def stationary_verdicts(profile: RunProfile) -> list[Verdict]:
    """One "invariant_set_only_e0" verdict per (field, potential, policy, N, lambda, graph) of the profile."""
    prof = profile.stationary
    scfg, acfg = StationarySearchOptions(n_starts=prof.n_starts), StationaryAnalysisOptions()
    return [verdict_from_analysis(analyse_problem(pr, scfg, acfg, prof.max_points), scfg)
            for pr in profile_problems(prof)]
