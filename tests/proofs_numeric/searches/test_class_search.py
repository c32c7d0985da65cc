"""The class-seeded search: a planted class is found, no class gives no advantage, every simulation counts."""
import math

import numpy as np
import pytest

from flexflock_base.errors import InvalidArgument
from proofs_numeric.core.profiles import Horizon
from proofs_numeric.equilibria.critical import HI, LO, TrapProblem
from proofs_numeric.searches.class_seeded import ClassSearch, ClassSeed, class_search, class_starts
from proofs_numeric.searches.problems import FrozenEdgeProblem, StaticProblem
from proofs_numeric.searches.targeted import uniform_search

EDGES = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


def triangle_with_centre(lam: float) -> ClassSeed:
    """The N = 4 class in closed form (agent 0 the centre): spoke a = (D_lo + sqrt3 D_hi)/4."""
    a = (2.0 * math.exp(-lam) + math.sqrt(3) * 2.0 * math.exp(lam)) / 4
    X = ((0.0, 0.0),) + tuple((a * math.cos(t), a * math.sin(t)) for t in (0.0, 2 * math.pi / 3, 4 * math.pi / 3))
    return ClassSeed("planted-triangle", TrapProblem(4, EDGES, (LO, LO, LO, HI, HI, HI), "quadratic"), lam, X)


def test_continuation_keeps_the_closed_form_and_ends_where_the_class_ends():
    cls = triangle_with_centre(0.2)
    X = cls.at(0.26)
    spokes = sorted(np.hypot(*(X[1:] - X[0]).T))
    assert np.allclose(spokes, triangle_with_centre(0.26).X[1][0], rtol=1e-9)
    assert cls.at(0.5 * math.log(3) / 2 + 1e-3) is None      # e_side = 0 at ln(3)/4: the class is gone


def test_starts_lie_in_the_unit_cube_and_keep_the_shape():
    pr = StaticProblem(4, "quadratic", Horizon(60.0, 121))
    sp = pr.batch.space
    X = triangle_with_centre(0.26).at(0.26)
    U = class_starts(X, "quadratic", sp.variants[0].box, sp.theta_range, np.random.default_rng(0), [1.0] * 5, [0.0] * 5)
    assert U.shape == (5, 12) and np.all((U >= 0) & (U <= 1))
    p = np.column_stack([-2 + 4 * U[0, :4], -2 + 4 * U[0, 4:8]])
    mu = np.sort([np.hypot(*(2 * (p[i] - p[j]))) for i, j in EDGES])      # X = -2 p for the quadratic field
    assert np.allclose(mu, np.sort([np.hypot(*(X[i] - X[j])) for i, j in EDGES]), rtol=1e-8)


def test_without_a_class_it_is_uniform_search_draw_for_draw():
    pr = FrozenEdgeProblem()
    for k in range(4):
        a = class_search(pr, 0.29, [], np.random.default_rng(k), ClassSearch(budget=48, population=16))
        b = uniform_search(pr, 0.29, np.random.default_rng(k), 48, batch=16)
        assert (a.sims_to_hit, a.n_sims, a.n_replays) == (b.sims_to_hit, b.n_sims, b.n_replays)


def test_a_malformed_ledger_class_is_refused():
    with pytest.raises(InvalidArgument, match="malformed"):
        ClassSeed.from_ledger({"id": "x", "n": 4, "potential": "quadratic", "active_bounds": {}})


@pytest.mark.slow
def test_finds_a_planted_trap_on_the_real_model_with_a_small_budget():
    pr = StaticProblem(4, "quadratic", Horizon(60.0, 121))
    calls = []

    def counted(u):
        calls.append(u)
        return pr.replay(0.262, u)
    res = class_search(pr, 0.262, [triangle_with_centre(0.2)], np.random.default_rng(1),
                       ClassSearch(budget=16, population=8), replay=counted)
    assert res.sims_to_hit is not None and res.sims_to_hit <= res.n_sims <= 16
    assert res.witness["status"] == "trapped" and res.n_replays == len(calls)


@pytest.mark.slow
def test_the_thresholds_decision_runs_it_from_a_class_and_counts_it():
    from dataclasses import replace

    from proofs_numeric.searches.thresholds import DecisionRule, decide
    pr = StaticProblem(4, "quadratic", Horizon(60.0, 121))
    rule = DecisionRule(n_uniform=1, targeted=None, classes=ClassSearch(budget=16, population=8))
    cls = [triangle_with_centre(0.2)]
    # a seed whose one uniform start is no witness (without the class option that is the whole decision)
    seed = next(k for k in range(20)
                if not decide(pr, 0.262, replace(rule, classes=None), np.random.default_rng(k), [], cls).hit)
    d = decide(pr, 0.262, rule, np.random.default_rng(seed), [], cls)
    assert d.hit and d.n_targeted > 0 and d.simulations >= d.n_uniform + d.n_targeted
