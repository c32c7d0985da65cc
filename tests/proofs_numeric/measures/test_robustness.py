"""Robustness functions and search methods: the search finds a planted falsifiable claim; baselines reported."""

import numpy as np
import pytest

from flexflock_ref import load_scenario
from proofs_numeric.core.profiles import PROFILES
from proofs_numeric.core.rules import ConvergenceRule, ReplayRule, Rules
from proofs_numeric.core.search_space import Invalid, SearchSpace, Variant
from proofs_numeric.core.searchers import run_search
from proofs_numeric.measures.robustness import Measurement, confirm_nonconvergence, run_claim, settling_time
from proofs_numeric.model.claims import CLAIMS, Claim, ClaimSearch
from proofs_numeric.searches.campaign import TaskResult, method_statistics, search_objective


def test_settling_time_definition():
    t = np.linspace(0, 10, 101)
    E = np.exp(-t)
    # |e^-t - e^-10| <= 0.01 from t = ln(100) ~ 4.605 on: the first sample after the last one outside
    assert settling_time(t, E, 0.01) == pytest.approx(4.7)
    assert settling_time(t, np.ones_like(t), 0.01) == 0.0


def test_measurement_violated_needs_finite_negative_and_ok_status():
    assert Measurement(-1.0).violated
    assert not Measurement(0.5).violated
    assert not Measurement(-1.0, status="failed").violated
    assert not Measurement(float("nan")).violated


def test_decode_is_deterministic_and_checks_hypotheses():
    sp = CLAIMS["thm2_connectivity"].space(PROFILES["quick"].campaigns)
    u = np.full(sp.dim, 0.5)
    u[0] = 0.1
    a, b = sp.decode(u), sp.decode(u.copy())
    assert a == b
    # all agents far apart in a corner-to-corner spread: radius graph disconnected -> invalid
    far = sp.build("quadratic", [-30.0, 30.0, 0.0], [-30.0, 30.0, 0.0], [0.0, 0.0, 0.0], 1.0)
    assert isinstance(far, Invalid) and "connected" in far.reason
    assert isinstance(sp.build("quadratic", [0, 1, 2], [0, 0, 0], [0, 0, 0], 5.0), Invalid)  # lambda > ln 5


def test_v_switch_robustness_negative_at_a_join():
    sc = load_scenario("paper_switching_asp_cubic").with_overrides(t_end=0.5, samples=6)
    m = run_claim(CLAIMS["thm2_V_nonincreasing_across"], sc)
    assert m.violated and m.values["largest_V_jump"] > 0 and m.values["event"] == "join"


def test_nonconvergence_confirmed_below_feasibility_threshold_and_slow_is_not():
    claim = CLAIMS["thm1_convergence"]
    base = load_scenario("paper_static_asp_quadratic")
    # lambda = 0.1 < ln(golden ratio)/2: e cannot reach 0 (feasibility theorem)
    low = base.with_overrides(lam=0.1, t_end=30.0, samples=61, d=2.0)
    assert run_claim(claim, low).violated
    assert confirm_nonconvergence(low)["status"] == "non_convergent"
    # lambda = 1 converges, only slowly: violated at t = 5 but must be reported "slow"
    slow = base.with_overrides(t_end=5.0, samples=51)
    assert run_claim(claim, slow).violated
    assert confirm_nonconvergence(slow, rules=Rules(replay=ReplayRule(confirm_factor=20.0)))["status"] == "slow"


def _claim(cid, statement):
    """A test claim measured like a safety claim (no confirmation run) with the convergence measure."""
    return Claim(cid, "test", statement, (), "test", ("campaigns",), ClaimSearch(statement, "safety", "convergence",
                                                                               "static"))


def _planted_space():
    # lambda range includes values below lambda* ~ 0.2406 (N = 5 complete, quadratic field)
    return SearchSpace("paper_static_asp_quadratic", (Variant(5, "quadratic"),), (0.01, 1.0),
                       (("t_end", 15.0), ("samples", 31), ("d", 2.0)))


@pytest.mark.parametrize("method", ["nelder-mead", "random"])
def test_search_finds_planted_claim_and_reports_baseline(method):
    # planted false claim: "final max|e| < 1e-3 at t = 15" (safety-style: no confirmation)
    planted = _claim("planted", "final max|e| < 1e-3")
    space = _planted_space()
    measure, accept = search_objective(planted, space, Rules(convergence=ConvergenceRule(1e-3)))
    results = []
    for k, ss in enumerate(np.random.SeedSequence(7).spawn(2)):
        out = run_search(method, measure, accept, space.dim, 12, np.random.default_rng(ss))
        results.append(TaskResult(k, "planted", method, k, tuple(ss.spawn_key), out, 12))
    stats = method_statistics(results)["planted"][method]
    assert stats["K"] == 2 and stats["falsified"] == 2 and stats["rate"] == 1.0
    assert 1 <= stats["median_sims_to_falsify"] <= 12
    assert all(r.outcome.best_robustness < 0 for r in results)


def test_true_claim_is_not_falsified():
    honest = _claim("honest", "final max|e| < 100")
    space = _planted_space()
    measure, accept = search_objective(honest, space, Rules(convergence=ConvergenceRule(100.0)))
    out = run_search("random", measure, accept, space.dim, 4, np.random.default_rng(1))
    assert not out.falsified and out.n_sims == 4 and out.best_robustness > 0
