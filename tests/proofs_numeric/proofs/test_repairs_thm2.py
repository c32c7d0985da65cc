"""Repaired Theorem 2: the rational barrier's critical-point certificate (and its failure on the log barrier),
the repaired search spaces, the falsification-power summary, and a planted false repair that must be falsified."""
import math

import pytest
import sympy as sp

from analysis.potential import POTENTIALS, Potential
from proofs_numeric.assessment.theorem_ledger import falsification_power
from proofs_numeric.core.interval import Status
from proofs_numeric.core.profiles import PROFILES
from proofs_numeric.core.verdict import Kind
from proofs_numeric.equilibria.root_causes import critical_points
from proofs_numeric.proofs.critical_certificate import critical_point_certificate

QUICK = PROFILES["quick"].certificates


def test_rational_barrier_has_no_spurious_critical_point_on_the_whole_range():
    cert = critical_point_certificate("rational_barrier")
    res = cert["result"]
    assert res.status is Status.PROVED, res.summary()
    assert cert["scale_free"] and "q = D*/r in (0, 1)" in cert["domain"] and "(open)" in cert["domain"]
    assert cert["spurious"] == []
    # the affine route was taken: both end values proved on the open q interval
    assert any("affine in t" in p.argument for p in res.parts)


def test_log_barrier_fails_the_certificate_with_certified_spurious_points():
    cert = critical_point_certificate("log_barrier")
    assert cert["result"].status is Status.REFUTED
    w = cert["result"].witness
    assert 0.04 <= w["q"] <= 1 and 0 < w["t"] < 1
    spur = cert["spurious"]
    assert spur and all(s["certified"] for s in spur)
    assert all(abs(s["e"]) > 0.1 for s in spur)            # a rest point with e far from 0


def test_log_barrier_spurious_point_matches_the_trace_witness():
    """At lambda = 1, D* = 2e (s at its upper bound): a certified root of dp/dmu near mu = 9.8966, e = 4.46."""
    cps = critical_points(2 * math.e, 10.0, "log_barrier")
    near = [p for p in cps.spurious if abs(0.5 * (p.lo + p.hi) - 9.8966) < 1e-3]
    assert near and near[0].certified and abs(near[0].e - 4.46) < 0.01
    assert critical_points(2 * math.e, 10.0, "rational_barrier").spurious == ()


def test_planted_barrier_with_a_bump_is_refuted(monkeypatch):
    """A barrier that is rational but not of the repaired form (an extra factor with a minimum inside): the
    certificate must not prove it."""
    monkeypatch.setitem(POTENTIALS, "planted_bump", Potential(
        "planted_bump", lambda e, mu, r: e**2 * ((mu - r / 2) ** 2 / r**2 + sp.Rational(1, 100)) / (mu * (r - mu)),
        True, "-"))
    cert = critical_point_certificate("planted_bump")
    assert cert["result"].status is not Status.PROVED


def test_certificate_verdicts_include_the_repair_and_the_new_potential(quick_certificate_verdicts):
    vs = quick_certificate_verdicts
    crit = [v for v in vs if v.claim_id == "repair_thm2_barrier_critical_points"]
    assert len(crit) == 1 and crit[0].kind is Kind.PROVED and crit[0].evidence.domain
    for cid in ("H_ij_nonneg", "dPde_zero_iff_e_zero", "p_strictly_convex_in_e"):
        v = next(v for v in vs if v.claim_id == cid and v.params.get("potential") == "rational_barrier")
        assert v.kind is Kind.PROVED, (cid, v.evidence.summary)


def test_repaired_spaces_use_the_rational_barrier_and_the_floor():
    import numpy as np

    from proofs_numeric.core.search_space import Invalid
    from proofs_numeric.equilibria.feasibility import reference_lambda
    from proofs_numeric.model.claims import claim_named

    sp_conv = claim_named("repair_thm2_rational_convergence").space(PROFILES["quick"].campaigns)
    assert dict(sp_conv.overrides)["potential"] == "rational_barrier"
    sp_feas = claim_named("repair_thm2_rational_feasible").space(PROFILES["quick"].campaigns)
    assert dict(sp_feas.lam_above)[5] == pytest.approx(reference_lambda(5))
    x = np.linspace(-1, 1, 5)
    assert isinstance(sp_feas.build("quadratic", x, 0.3 * x, 0 * x, 0.5 * reference_lambda(5)), Invalid)
    assert claim_named("repair_thm2_rational_convergence").search.min_reps >= 10


def _stats(opt_sims, rnd_sims, budget, sims=None):
    def one(s):
        hits = [v for v in s if v is not None]
        return {"K": len(s), "falsified": len(hits), "median_sims_to_falsify": sorted(hits)[len(hits) // 2] if hits
                else None, "sims_to_falsify": s, "sims": sims or sum(v or budget for v in s), "budget": budget}
    return {"nelder-mead": one(opt_sims), "random": one(rnd_sims)}


def test_falsification_power_goal_met_and_missed():
    # random: 1 witness in 10 x 40 (rate < 5 %), optimiser: median 3 -> lower bound 40 / 3 >= 10: met
    fp = falsification_power(_stats([3] * 10, [None] * 9 + [35], 40))
    o = fp["optimisers"]["nelder-mead"]
    assert fp["goal_applies"] and o["goal_met"] and o["ratio_kind"].startswith("lower bound")
    assert o["ratio_random_over_optimiser"] == pytest.approx(40 / 3)
    # optimiser median 10, random beyond 40: only a lower bound of 4 is shown: not met
    fp = falsification_power(_stats([10] * 10, [None] * 10, 40))
    assert fp["goal_applies"] and fp["optimisers"]["nelder-mead"]["goal_met"] is False
    # optimiser no better than random on a rare violation: goal applies and is missed
    fp = falsification_power(_stats([None] * 9 + [30], [None] * 9 + [35], 40))
    assert fp["goal_applies"] and fp["optimisers"]["nelder-mead"]["goal_met"] is False
    # random finds it often: the goal does not apply
    fp = falsification_power(_stats([5] * 10, [4] * 10, 40))
    o = fp["optimisers"]["nelder-mead"]
    assert not fp["goal_applies"] and o["goal_met"] is None and o["ratio_random_over_optimiser"] == 0.8


def test_falsification_power_goal_not_judged_on_few_seeds():
    # the same clear win on K = 3 seeds (the quick profile) is reported, not judged
    fp = falsification_power(_stats([3] * 3, [None] * 3, 40))
    assert fp["goal_applies"] and not fp["goal_judged"] and "K = 3" in fp["goal_not_judged_because"]
    assert fp["optimisers"]["nelder-mead"]["goal_met"] is None
    assert falsification_power(_stats([3] * 10, [None] * 10, 40))["goal_judged"]


def test_only_the_full_profile_runs_the_power_study():
    from proofs_numeric.searches.campaign_tasks import plan
    rid = "repair_thm2_rational_convergence"
    k = {name: len({t.rep for t in plan([rid], PROFILES[name].campaigns, seed=1)}) for name in ("quick", "full")}
    assert k == {"quick": 3, "full": 10}


def test_a_planted_false_thm2_repair_is_falsified():
    """A plausible but false repair: the rational barrier with lambda > lambda*_N / 2 (below the feasibility
    threshold the complete final graph cannot reach e = 0, so d drifts). On the static family's horizon (60, confirmed
    on 180): near the threshold the drift is slow and the radius horizon (20) cannot confirm it."""
    from dataclasses import replace

    from proofs_numeric.equilibria.feasibility import reference_lambda
    from proofs_numeric.model.claims import Claim, ClaimSearch, register_claim
    from proofs_numeric.model.spaces import radius_rational_space
    from proofs_numeric.searches.campaign import run_campaign, verdicts_of

    def half_floor(h):
        sp_ = replace(radius_rational_space(h), lam=(0.01, 0.24))
        return replace(sp_, lam_above=tuple((n, 0.5 * reference_lambda(n)) for n in (4, 5)))

    planted = Claim("planted_thm2_half_threshold", "test", "rational barrier, lambda > lambda*_N / 2: e -> 0", (),
                    "theorem2", ("campaigns",), ClaimSearch("planted", "convergence", "convergence",
                                                            "planted_thm2_half", horizon="static"))
    register_claim(planted, half_floor)
    res = run_campaign([planted.id], profile=PROFILES["quick"], seed=1, budget=8, reps=1, methods=("random",), serial=True,
                       progress=False)
    (v,) = verdicts_of(res)
    assert v.kind is Kind.FALSIFIED, v.evidence.summary
    assert v.evidence.witness["confirmation"]["status"] == "non_convergent"


def test_cma_es_method_finds_a_small_violation_region_within_budget():
    """The CMA-ES search method (cma library) on a planted objective: violated only in a small ball."""
    import numpy as np

    from proofs_numeric.core.searchers import OPTIONS, run_search

    centre = np.array([0.8, 0.2, 0.6])

    def measure(u):
        rho = float(np.linalg.norm(np.asarray(u) - centre)) - 0.05
        return rho, rho < 0, False

    out = run_search("cma-es", measure, lambda u: (True, 0), 3, 200, np.random.default_rng(0), OPTIONS)
    assert out.falsified and out.sims_to_falsify <= 200
    again = run_search("cma-es", measure, lambda u: (True, 0), 3, 200, np.random.default_rng(0), OPTIONS)
    assert again.sims_to_falsify == out.sims_to_falsify          # reproducible from the seed


def test_plan_raises_K_and_adds_methods_for_the_repaired_claims_only():
    from proofs_numeric.searches.campaign_tasks import plan

    tasks = plan(["thm2_convergence", "repair_thm2_rational_convergence"], PROFILES["full"].campaigns, seed=0)
    orig = [t for t in tasks if t.claim_id == "thm2_convergence"]
    rep = [t for t in tasks if t.claim_id == "repair_thm2_rational_convergence"]
    assert {t.method for t in orig} == {"nelder-mead", "random"} and len(orig) == 2 * 10
    assert {t.method for t in rep} == {"nelder-mead", "random", "cma-es"} and len(rep) == 3 * 10
    # quick: the extra method, not the power study's K
    rep_q = [t for t in plan(["repair_thm2_rational_convergence"], PROFILES["quick"].campaigns, seed=0)]
    assert {t.method for t in rep_q} == {"nelder-mead", "random", "cma-es"} and len(rep_q) == 3 * 3
    # the original claim's tasks (hence seeds) are those of a plan without the repair
    alone = plan(["thm2_convergence"], PROFILES["full"].campaigns, seed=0)
    assert [t.seed.spawn_key for t in alone] == [t.seed.spawn_key for t in orig]
    # explicit reps / methods are taken as given
    assert len(plan(["repair_thm2_rational_convergence"], PROFILES["quick"].campaigns, 0, reps=2, methods=("random",))) == 2
