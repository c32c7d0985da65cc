"""Theorem 2's thresholds on switching graphs (issue 22 item 1): a planted switching threshold known in closed form
is bracketed; the batched switching runs equal the reference simulator's, joins included."""
import math

import numpy as np
import pytest

from proofs_numeric.core.profiles import Horizon
from proofs_numeric.core.rules import max_abs_e_series
from proofs_numeric.searches.switching_problem import SwitchingProblem
from proofs_numeric.searches.thresholds import DecisionRule, bisect_threshold
from tests.planted.joining_edge import JoiningEdgeProblem


@pytest.mark.parametrize("lam_c", [0.3])
def test_a_planted_switching_threshold_is_bracketed(lam_c):
    """A pair outside the range at t0 joins (located event) and then follows the ASP law toward mu_f uniform in
    [d_nom, d_nom e^lam_c]: lambda_c = lam_c in closed form. The witness side is exact (lo < lambda_c); the clear
    side holds what it claims (the true failure probability at hi is below the bound) and lies within 0.02 of
    lambda_c: 0.01 of finite-horizon resolution of the trap rule (as for the static planted problem) plus the
    lambda-width of a failure fraction 1/n that n = 32 starts miss with good odds (about 0.3 x 0.7 / 2.7 / 10)."""
    pr = JoiningEdgeProblem(mu_hi=2.0 * math.exp(lam_c))
    assert np.all(pr.join_times(np.random.default_rng(0).uniform(size=(8, 2))) > 0)   # every run switches
    th = bisect_threshold(pr, 1.0, DecisionRule(n_uniform=32, n_above=32, rel_width=0.01, targeted=None), seed=5)
    assert th.status == "bracketed" and th.lo_source == "witness"
    assert th.lo < pr.lambda_c and abs(th.hi - pr.lambda_c) <= 0.02
    assert pr.failure_probability(th.hi) <= th.failure_bound


def test_the_switching_batch_equals_the_reference_simulator():
    """Starts whose initial radius graph is incomplete: the batch locates the same joins as the reference engine
    (max|e| over the active edges at four times agrees to 1e-5 relative) and ends on the graph it switched to."""
    from flexflock_ref import simulate
    pb = SwitchingProblem(5, "quadratic", Horizon(20.0, 2))
    b = pb.batch
    U = np.random.default_rng(3).uniform(size=(4, pb.dim))
    S0 = b.initial_states(U)
    edges0 = (S0[b.loop.nz:] > 0.5).sum(axis=0)
    assert np.any(edges0 < 10)                     # some start switches
    res = b.run(U, 0.3, 20.0, 4)
    assert not res.failed.any()
    for k in range(len(U)):
        tr = simulate(b.scenario(U[k], 0.3).with_overrides(t_end=20.0), t_eval=np.linspace(0, 20.0, 5))
        ref = max_abs_e_series(tr)[1:]
        assert np.allclose(res.max_abs_e[k], ref, rtol=1e-5), (k, res.max_abs_e[k], ref)
        joins = sum(1 for e in tr.events if e.kind == "join")
        assert (res.final_states[b.loop.nz:, k] > 0.5).sum() == edges0[k] + joins


def test_a_disconnected_start_is_outside_the_hypotheses():
    """G(t0) connected is the claim's hypothesis: a start whose agents are far apart is "failed" (not counted)."""
    pb = SwitchingProblem(4, "quadratic", Horizon(5.0, 2))
    u = np.zeros(pb.dim)
    u[:4] = [0.0, 1.0, 0.0, 1.0]                   # x at the box's ends, y too: mu up to 2 * 6 sqrt(2) > r
    u[4:8] = [0.0, 1.0, 1.0, 0.0]
    S0 = pb.batch.initial_states(u[None, :])
    if pb.batch.connected(S0)[0]:
        pytest.skip("this corner start is connected in this box")
    scores, status = pb.evaluate(0.3, u[None, :])
    assert status[0] == "failed" and np.isnan(scores[0])
