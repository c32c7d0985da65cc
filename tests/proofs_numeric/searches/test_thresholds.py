"""Thresholds lambda_c by bisection (proofs_numeric.searches): a planted threshold known in closed form is
bracketed, each side of the decision rule is taken where it must be, the trap rule tells a plateau from a
decay, the batched runs equal the reference simulator's, and the quick ledger carries "thresholds"."""
import math

import numpy as np
import pytest

from proofs_numeric.core.profiles import Horizon
from proofs_numeric.core.rules import TRAP, assess_trap
from proofs_numeric.searches import section
from proofs_numeric.searches.problems import FrozenEdgeProblem, StaticProblem
from proofs_numeric.searches.targeted import CrossEntropy, targeted_search, uniform_search
from proofs_numeric.searches.thresholds import DecisionRule, bisect_threshold, decide, failure_bound

KEYS = {"claim", "graph", "n", "field", "potential", "lambda_star", "lambda_c_lo", "lambda_c_hi", "simulations",
        "failure_bound", "confidence", "sampling", "rule"}


@pytest.mark.parametrize("lam_c", [0.3, 0.12])
def test_a_planted_threshold_is_bracketed(lam_c):
    """Frozen edges with mu uniform in [d_nom, d_nom e^lam_c]: lambda_c = lam_c in closed form. The witness side is
    exact (lo < lambda_c); the clear side holds what it claims (the true failure probability at hi is below the
    bound) and resolves lambda_c to 0.01: just below lambda_c a failing edge keeps |e| -> mu - d_nom e^lambda,
    which tends to 0, and d drifts at tanh(e/2) ~ e/2: the plateau is reached within 10 T only for |e| of order
    0.02, i.e. lambda_c - lambda of order 0.02 / (d_nom e^lambda_c) ~ 0.01 (no finite-horizon rule tells a
    smaller plateau from convergence)."""
    pr = FrozenEdgeProblem(mu_hi=2.0 * math.exp(lam_c))
    th = bisect_threshold(pr, 1.0, DecisionRule(n_uniform=32, rel_width=0.005), seed=3)
    assert th.status == "bracketed" and th.lo_source == "witness"
    assert th.lo < pr.lambda_c and abs(th.hi - pr.lambda_c) <= 0.01
    assert th.hi - th.lo <= 0.005 * th.hi
    assert pr.failure_probability(th.hi) <= th.failure_bound


def test_a_planted_threshold_above_the_first_bracket_is_inconclusive():
    pr = FrozenEdgeProblem(mu_hi=2.0 * math.exp(0.7))
    th = bisect_threshold(pr, 0.5, DecisionRule(n_uniform=16), seed=0)
    assert th.status == "inconclusive" and th.hi == math.inf and "upper end" in th.reason


def test_the_decision_rule_takes_both_sides():
    """Below lambda_c (failure probability 1/3) a replayed witness; above it none, with the 3/n bound."""
    pr = FrozenEdgeProblem()
    rule = DecisionRule(n_uniform=40, targeted=None)
    rng = np.random.default_rng(1)
    below = decide(pr, 0.2, rule, rng, [])
    assert below.hit and below.witness["status"] == "trapped"
    assert abs(math.log(pr._mu(below.witness_u)[0] / pr.d_nom)) >= 0.2   # the witness really fails
    above = decide(pr, 0.4, rule, rng, [])
    assert not above.hit and above.n_undecided == 0
    assert above.bound(0.95) == pytest.approx(1 - 0.05 ** (1 / 40)) and above.bound(0.95) < 3 / 40
    assert failure_bound(2, 40) > failure_bound(0, 40)   # undecided starts count as failures


def test_the_trap_rule_tells_a_plateau_from_a_decay():
    t = TRAP.sample_times(60.0)
    plateau = 0.1 + 0.05 * np.exp(-(t - 60.0) / 50.0)
    assert assess_trap(plateau, plateau.min(), t[-1]).status == "trapped"
    decay = 0.5 * np.exp(-(t - 60.0) / 300.0)          # geometric decay to 0: the bound is ~0
    a = assess_trap(decay, decay.min(), t[-1])
    assert a.status == "undecided" and a.limit_bound < 1e-9
    assert assess_trap(decay * 1e-3, 0.0, t[-1]).status == "converged"
    stall = np.array([0.2, 0.2, 0.2, 0.1, 0.05, 0.04, 0.039])   # the second half falls more than the first
    assert assess_trap(stall, stall.min(), t[-1]).status == "undecided"
    wander = np.array([0.1886, 0.1599, 0.1619, 0.1565, 0.1513, 0.1524, 0.1523])  # a trapped run (N = 5, 30 T)
    assert assess_trap(wander, wander.min(), t[-1]).status == "trapped"
    escape = np.array([0.0704, 0.0239, 0.0229, 0.0226, 0.0220, 0.0212, 0.0201])  # metastable: converged by 100 T
    assert assess_trap(escape, escape.min(), t[-1]).status == "undecided"


def test_targeted_search_seeded_near_a_failure_beats_uniform():
    """At lambda = 0.29 (failure probability 3.8 %, fewer detectable), cross-entropy seeded at a witness of higher
    mu finds a replayed witness in a few simulations on every seed; uniform search needs several times more
    (a miss counted at the budget)."""
    pr = FrozenEdgeProblem()
    seed_u = [np.array([0.999, 0.5])]     # mu = 2.699: fails for every lambda < 0.2995
    ce = [targeted_search(pr, 0.29, seed_u, np.random.default_rng(k), CrossEntropy(budget=60)) for k in range(8)]
    uni = [uniform_search(pr, 0.29, np.random.default_rng(k), 60) for k in range(8)]
    assert all(o.sims_to_hit is not None and o.witness["status"] == "trapped" for o in ce)
    mean_ce = np.mean([o.sims_to_hit for o in ce])
    mean_uni = np.mean([o.sims_to_hit or 60 for o in uni])
    assert mean_uni >= 3 * mean_ce


def test_batched_runs_equal_the_reference_simulator():
    from flexflock_ref import simulate
    from proofs_numeric.core.rules import max_abs_e_series

    pr = StaticProblem(4, "quadratic", Horizon(20.0, 41))
    U = np.random.default_rng(5).uniform(size=(3, pr.dim))
    res = pr.batch.run(U, 0.3, 20.0, 4)
    for k in range(3):
        tr = simulate(pr.batch.scenario(U[k], 0.3).with_overrides(t_end=20.0, samples=5))
        assert np.allclose(res.max_abs_e[k], max_abs_e_series(tr)[1:], rtol=1e-7, atol=1e-10)


def test_the_quick_profile_brackets_n4_and_n5_to_two_percent():
    tp = section.THRESHOLD_PROFILES["quick"]
    assert tp.cases == ((4, "quadratic"), (5, "quadratic")) and tp.rule.rel_width <= 0.02
    full = section.THRESHOLD_PROFILES["full"]
    assert {n for n, _f in full.cases} == set(range(4, 9)) and full.rule.rel_width <= 0.005


def test_the_cases_of_the_full_profile_only_are_listed_for_the_quick_ledger():
    quick, full = section.THRESHOLD_PROFILES["quick"], section.THRESHOLD_PROFILES["full"]
    rows = section.full_only_cases(quick)
    got = {(r["claim"], r["n"], r["field"]) for r in rows}
    assert ("repair_thm2_rational_feasible", 5, "quadratic") in got          # moved out of quick (budget)
    assert ("repair_thm1_feasible", 8, "cubic") in got
    assert not {("repair_thm1_feasible", n, f) for n, f in quick.cases} & got
    assert not {("repair_thm2_rational_feasible", n, f) for n, f in quick.switching.cases} & got
    assert all(r["profile"] == "full" for r in rows) and section.full_only_cases(full) == []


@pytest.mark.slow
def test_the_quick_ledger_carries_thresholds(monkeypatch):
    """run_ledger with the campaigns (stubbed) writes the section with the agreed keys, lambda* beside lambda_c
    (a small planted profile: the real one costs about 25 s)."""
    from proofs_numeric import ledger
    from proofs_numeric.checkers import Checker, RunContext
    from proofs_numeric.core.profiles import PROFILES

    small = section.ThresholdProfile(((4, "quadratic"),), DecisionRule(n_uniform=6, rel_width=0.3, targeted=None))
    # no switching profile: Theorem 2's entries are tested in tests/proofs_numeric/proofs/test_threshold_claims.py
    monkeypatch.setattr(ledger, "needed_checkers", lambda ids: ["campaigns"])
    monkeypatch.setitem(ledger.CHECKERS, "campaigns", Checker("campaigns", lambda ctx: [], background=True))
    out = ledger.run_ledger(RunContext(PROFILES["quick"], small), ["repair_thm1_feasible"], command="test")
    (entry,) = out["thresholds"]
    assert KEYS <= set(entry) and entry["n"] == 4 and entry["claim"] == "repair_thm1_feasible"
    assert entry["lambda_star"] == pytest.approx(0.5 * math.log(math.sqrt(2)))
    assert entry["lambda_star"] <= entry["lambda_c_lo"] < entry["lambda_c_hi"] <= small.lam_hi
    assert entry["simulations"] > 0 and 0 < entry["failure_bound"] <= 1
