"""Switching runs' end states classified against the trapping classes of their final graph (issue 22, Theorem 2):
a planted end state of the rational-barrier radius setting (the collinear triple, the other agents at rest)
polished into its class, a relabelled run near it classified, runs elsewhere or on another final graph not.
Newton only: no simulation."""
from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest

from proofs_numeric.equilibria.critical import HI, LO
from proofs_numeric.searches.switching_end_states import SwitchingEnds
from proofs_numeric.searches.thresholds import end_states_of
from proofs_numeric.searches.undecided import KINDS, UndecidedRule

LAM, DN, N = 0.32, 2.0, 5
PAIRS = tuple(itertools.combinations(range(N), 2))
ENDS = SwitchingEnds(N, "rational_barrier", 10.0, 9.99)
SIGMA_MIN = 1.0 / (300 * 60.0)     # the bisection's: 1 e-fold on the 300 T replay at T = 60


def _X(lam: float = LAM) -> np.ndarray:
    """The collinear triple's gradient points near its critical point (agents 0, 1, 2 at 0, a, 2a; the quadratic
    potential's a = (D_lo + D_hi)/3, which Newton polishes for the barrier), agents 3 and 4 at rest on every edge."""
    a = DN * (math.exp(-lam) + math.exp(lam)) / 3
    return np.array([[0, 0], [a, 0], [2 * a, 0], [a - 0.75, 1.6], [a + 0.75, 1.6]], float)


def _column(X: np.ndarray, lam: float, perm=tuple(range(N)), active=None, *, saturated=True) -> np.ndarray:
    """A switching batch column [x, y, theta; d; active] (quadratic field: X = -2 p), the agents relabelled by
    ``perm`` (new agent perm[k] is old agent k): the core's s at its bounds (``saturated``; else e = 0 there too),
    the rest edges at e = 0."""
    sat = {(0, 1): LO, (1, 2): LO, (0, 2): HI} if saturated else {}
    mu = {e: math.hypot(*(X[e[0]] - X[e[1]])) for e in PAIRS}
    frac = {e: sat[e] if e in sat else math.log(mu[e] / DN) / lam for e in PAIRS}
    p = np.empty_like(X)
    p[list(perm)] = -X / 2
    f = {tuple(sorted((perm[i], perm[j]))): v for (i, j), v in frac.items()}
    d = DN + 2 * np.arctanh(np.clip([f[e] for e in PAIRS], -1 + 1e-6, 1 - 1e-6))
    act = np.ones(len(PAIRS)) if active is None else np.asarray(active, float)
    return np.r_[p[:, 0], p[:, 1], np.zeros(N), d, act]


@pytest.fixture(scope="module")
def known():
    got = ENDS.discover(_column(_X(), LAM)[:, None], N, "quadratic", LAM, DN, [], sigma_min=SIGMA_MIN)
    assert len(got) == 1
    return got


def test_planted_end_state_polished_into_the_barrier_class(known):
    kc = known[0]
    row = kc.row
    assert row["potential"] == "rational_barrier" and row["graph"] == "complete"
    assert row["active_bounds"]["counts"] == {"upper": 1, "lower": 2, "rest": 7}
    assert "collinear" in row["description"]
    assert row["certificate"]["status"] == "PROVED"
    # the collinear core ends where its e vanish on every saturated edge (2 D_lo = D_hi), whatever the potential
    assert kc.vanish["lambda_vanish_lo"] - 1e-8 <= math.log(2) / 2 <= kc.vanish["lambda_vanish_hi"] + 1e-8
    # a saddle (the middle agent buckles) fast enough to escape on the long replay
    assert kc.at(LAM)[0] == "metastable"


def test_relabelled_run_near_the_class_is_classified(known):
    rule = UndecidedRule()
    rng = np.random.default_rng(3)
    X = _X() + rng.normal(scale=0.01, size=(N, 2))            # a run on its way: within match_tol of mu*
    Z = np.column_stack([_column(X, LAM, perm) for perm in ((0, 1, 2, 3, 4), (4, 2, 0, 1, 3))])
    got = ENDS.classify_runs(Z, N, "quadratic", LAM, DN, known, rule)
    assert got == [(known[0].seed.id, "metastable")] * 2
    assert KINDS["metastable"]                                   # decided: no longer makes its lambda undecided
    # past the class's end the same structure is a ghost
    assert ENDS.classify_runs(_column(_X(0.35), 0.35)[:, None], N, "quadratic", 0.35, DN, known, rule) == [
        (known[0].seed.id, "ghost")]


def test_runs_elsewhere_or_on_another_final_graph_are_not_classified(known):
    rule = UndecidedRule()
    X = _X()
    bent = X.copy()
    bent[1, 1] += 0.7                                             # the middle agent well off the line
    rng = np.random.default_rng(5)
    random = rng.uniform(-1.5, 1.5, size=(N, 2))
    missing = np.ones(len(PAIRS))
    missing[PAIRS.index((3, 4))] = 0.0                           # same positions, one rest edge not in the graph
    Z = np.column_stack([_column(bent, LAM), _column(random, LAM), _column(X, LAM, active=missing),
                         np.full(3 * N + 2 * len(PAIRS), np.nan)])
    assert ENDS.classify_runs(Z, N, "quadratic", LAM, DN, known, rule) == [None] * 4


def test_batch_state_of_a_reference_trajectory_and_the_layout():
    # the reference trajectory's pairs are those ever edges; d NaN where not active
    tr = SimpleNamespace(x=np.ones((2, N)), y=2 * np.ones((2, N)), theta=np.zeros((2, N)),
                         edges=np.array([(0, 1), (1, 3), (2, 4)]), active=np.array([[1, 0, 1], [1, 1, 0]], bool),
                         d=np.array([[3.0, np.nan, 1.0], [4.0, 5.0, np.nan]]))
    z = ENDS.batch_state(tr, DN)
    zs, act = ENDS.split(z, DN)
    assert np.flatnonzero(act).tolist() == [PAIRS.index((0, 1)), PAIRS.index((1, 3))]
    d = zs[3 * N:]
    assert d[PAIRS.index((0, 1))] == 4.0 and d[PAIRS.index((1, 3))] == 5.0
    assert np.all(d[~act] == DN)                                 # an inactive pair is never at a bound
    first, _ = ENDS.split(ENDS.batch_state(tr, DN, 0), DN)         # another sample of the same replay
    assert first[3 * N + PAIRS.index((0, 1))] == 3.0 and first[3 * N + PAIRS.index((2, 4))] == 1.0
    with pytest.raises(ValueError):
        ENDS.split(z[:-1], DN)


def test_the_bisection_takes_the_problem_own_classifier():
    from proofs_numeric.searches import undecided

    assert end_states_of(SimpleNamespace(end_states=ENDS)) is ENDS
    assert end_states_of(SimpleNamespace()) is undecided


def test_a_run_on_another_member_of_the_family_is_classified():
    # the member found at 0.32 loses a rest edge's range by 0.29 (its free agents are too far out); a run at 0.29
    # whose free agents sit elsewhere is on another member of the same family, solved from the run's own state
    kc = ENDS.discover(_column(_X(), LAM)[:, None], N, "quadratic", LAM, DN, [], sigma_min=SIGMA_MIN)[0]
    lam = 0.29
    assert kc.at(lam) is None
    a = DN * (math.exp(-lam) + math.exp(lam)) / 3
    X = np.array([[0, 0], [a, 0], [2 * a, 0], [a - 0.76, 1.5], [a + 0.76, 1.5]], float)
    got = ENDS.classify_runs(_column(X, lam, (3, 0, 4, 2, 1))[:, None], N, "quadratic", lam, DN, [kc], UndecidedRule())
    assert got == [(kc.seed.id, "metastable")] and len(kc.members) == 1
    assert kc.at(lam) is not None


def test_a_ghost_run_whose_s_stopped_short_of_its_bound_is_classified(known):
    # past the class's end (ln(2)/2) a run in the slow passage sits at the end configuration with e = 0 on the core,
    # so s got no drive to its bound: at lambda = 0.40 ln(s)/lambda = -0.87 on the short edges (the s test alone
    # would miss it); the same state with the core's e far from 0 is not the ghost
    lam = 0.40
    col = _column(_X(math.log(2) / 2), lam, (2, 4, 1, 0, 3), saturated=False)
    assert ENDS.classify_runs(col[:, None], N, "quadratic", lam, DN, known, UndecidedRule()) == [
        (known[0].seed.id, "ghost")]
    off = _column(_X(math.log(2) / 2), lam, saturated=False)
    off[3 * N + PAIRS.index((0, 2))] = DN + 2 * np.arctanh(0.3)   # the long edge: s inside, e = mu - d_nom s >> 0
    assert ENDS.classify_runs(off[:, None], N, "quadratic", lam, DN, known, UndecidedRule()) == [None]
