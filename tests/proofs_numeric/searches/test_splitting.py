"""Multilevel splitting: it finds a planted trap with fewer simulations than uniform starts, confirms no planted
non-trap, counts every simulation, and without a level >= 1 start draws what uniform search draws."""
import math
from dataclasses import replace

import numpy as np
import pytest

from flexflock_base.errors import InvalidArgument
from proofs_numeric.core.rules import TRAP
from proofs_numeric.searches.problems import FrozenEdgeProblem
from proofs_numeric.searches.splitting import Splitting, splitting_search
from proofs_numeric.searches.targeted import uniform_search

# lambda_c = 0.3 in closed form; failures (mu > d_nom e^lambda) are ~0.6 % of the starts at 0.2985
PLANT = FrozenEdgeProblem(mu_lo=2.0, mu_hi=2.0 * math.exp(0.3))
LONG = replace(TRAP, horizon_factor=100.0, replay_factor=300.0)
OPTS = Splitting(budget=160, population=8, keep=2, sigma=0.01, sigma_max=0.1)


def _cost(res, budget):
    return budget if res.sims_to_hit is None else res.sims_to_hit + res.n_replays


def test_finds_the_planted_trap_with_fewer_simulations_than_uniform():
    # judged by the long rule (both searches): on the stock 10 T / 30 T window these slow traps are undecided
    lam, pr = 0.2985, replace(PLANT, rule=LONG)
    assert 0.003 < pr.failure_probability(lam) < 0.01
    split = [splitting_search(pr, lam, np.random.default_rng(k), OPTS) for k in range(6)]
    rand = [uniform_search(pr, lam, np.random.default_rng(k), OPTS.budget, batch=8, max_replays=32)
            for k in range(6)]
    assert all(r.sims_to_hit is not None for r in split)
    for r in split:      # a hit is a start of the failure set, confirmed by the decider
        mu = PLANT.mu_lo + (PLANT.mu_hi - PLANT.mu_lo) * r.witness_u[0]
        assert mu > PLANT.d_nom * math.exp(lam) and r.witness["status"] == "trapped"
    assert sum(_cost(r, OPTS.budget) for r in split) * 2 < sum(_cost(r, OPTS.budget) for r in rand)


@pytest.mark.parametrize("rule", [TRAP, LONG], ids=["stock", "long"])
def test_a_planted_non_trap_is_not_confirmed(rule):
    # just above lambda_c = 0.3 every run converges, the ones near mu_hi like a power law (s creeps to its
    # bound with e -> 0): the score is highest there, the search crowds there, and nothing may be confirmed
    pr, lam = replace(PLANT, rule=rule), 0.3 * (1 + 1e-6)
    assert pr.failure_probability(lam) == 0.0
    assert pr.replay(lam, [1.0, 0.0]).status != "trapped" and pr.evaluate(lam, np.array([[1.0, 0.0]]))[1][0] != "trapped"
    calls = []

    def counted(u):
        calls.append(u)
        return pr.replay(lam, u)
    res = splitting_search(pr, lam, np.random.default_rng(0), replace(OPTS, budget=64), replay=counted)
    assert res.sims_to_hit is None and res.n_sims == 64 and res.n_replays == len(calls)


def test_seeds_are_simulated_first_and_counted():
    lam = 0.2985
    u_fail = [0.999, 0.5]                     # mu = mu_hi: trapped at 0.2985
    res = splitting_search(replace(PLANT, rule=LONG), lam, np.random.default_rng(0), OPTS, seeds=[u_fail])
    assert res.sims_to_hit == 1 and res.n_sims == 1 and res.witness_u == u_fail


def test_without_a_parent_it_is_uniform_search_draw_for_draw():
    lam = 0.2                                 # nothing fails, nothing is slow at T: no parent ever
    pr = FrozenEdgeProblem(mu_lo=2.0, mu_hi=2.1)
    a = splitting_search(pr, lam, np.random.default_rng(3), replace(OPTS, budget=32, population=16))
    b = uniform_search(pr, lam, np.random.default_rng(3), 32, batch=16, max_replays=32)
    assert (a.sims_to_hit, a.n_sims, a.n_replays) == (b.sims_to_hit, b.n_sims, b.n_replays) == (None, 32, 0)


def test_bad_settings_are_refused():
    with pytest.raises(InvalidArgument):
        Splitting(budget=4, population=8)


@pytest.mark.slow
def test_finds_the_closed_form_class_on_the_real_model():
    from proofs_numeric.core.profiles import Horizon
    from proofs_numeric.searches.class_seeded import class_sampler
    from proofs_numeric.searches.problems import StaticProblem
    from tests.proofs_numeric.searches.test_class_search import triangle_with_centre
    pr = StaticProblem(4, "quadratic", Horizon(60.0, 121))
    fresh = class_sampler(pr, 0.262, [triangle_with_centre(0.2)])
    res = splitting_search(pr, 0.262, np.random.default_rng(1), Splitting(budget=16), fresh=fresh)
    assert res.sims_to_hit is not None and res.witness["status"] == "trapped"
