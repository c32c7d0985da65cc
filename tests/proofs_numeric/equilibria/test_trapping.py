"""Trapping states (issue 22 item 2): planted classes with known closed forms are recovered.

The square of N = 4 below lambda*_4 (sides at the lower bound, diagonals at the upper) vanishes exactly at
ln(sqrt 2)/2; the equilateral triangle with its centre survives above lambda*_4 and vanishes at ln(3)/4 (force
balance at a vertex: e_spoke + sqrt3 e_side = 0 gives e_side = (sqrt3 D_lo - D_hi)/4).
"""
import math

import numpy as np
import pytest

from flexflock_ref import load_scenario, simulate
from proofs_numeric.equilibria.critical import TrapProblem, conditions, gauge, krawczyk, solve
from proofs_numeric.equilibria.trapping import asymptotic_state, canonical_key, classify

SQ = math.log(math.sqrt(2)) / 2
TRI = math.log(3) / 4


def _run(x, y, lam, t_end=120.0):
    sc = load_scenario("paper_static_asp_quadratic").with_overrides(
        x=x, y=y, theta=[0.3, 1.0, 2.0, -1.0][: len(x)], lam=lam, t_end=t_end, samples=241, d=None)
    tr = simulate(sc)
    params = {"lam": sc.lam, "d_nom": sc.d_nom, "r": 10.0, "field": sc.field, "potential": sc.potential,
              "graph": sc.graph}
    return asymptotic_state(tr, params, {"claim": "planted"})


@pytest.fixture(scope="module")
def square_state():
    return _run([0.0, 0.9, 0.95, 0.05], [0.0, 0.05, 0.9, 0.95], 0.1)


def test_planted_square_is_recovered(square_state):
    assert square_state is not None
    classes, notes = classify([square_state])
    assert notes == [] and len(classes) == 1
    c = classes[0].to_dict()
    assert c["active_bounds"]["counts"] == {"upper": 2, "lower": 4, "rest": 0}
    assert np.allclose(c["ratios"], [1, 1, 1, 1, math.sqrt(2), math.sqrt(2)], atol=1e-9)
    assert c["certificate"]["status"] == "PROVED"
    lo, hi = c["lambda_vanish"]["lambda_vanish_lo"], c["lambda_vanish"]["lambda_vanish_hi"]
    # the float bracket is of the lambda where e passes the sign margin (1e-9 d_nom): within 1e-8 of the closed form
    assert abs(lo - SQ) < 1e-8 and abs(hi - SQ) < 1e-8 and lo < hi
    assert "feasibility threshold" in c["explains"]
    assert "square" in c["description"]
    # the closed form of the side: a = (D_hi + sqrt2 D_lo)/(2 sqrt2)
    a = (2 * math.exp(0.1) + math.sqrt(2) * 2 * math.exp(-0.1)) / (2 * math.sqrt(2))
    X = np.array(c["critical_point_X"])
    assert min(np.linalg.norm(X[i] - X[j]) for i in range(4) for j in range(i + 1, 4)) == pytest.approx(a, rel=1e-9)


def test_planted_triangle_with_centre_survives_above_lambda_star():
    st = _run([0.0, 1.0, 0.5, 0.5], [0.0, 0.0, 0.87, 0.29], 0.2, t_end=160.0)
    assert st is not None
    classes, _notes = classify([st])
    assert len(classes) == 1
    c = classes[0].to_dict()
    assert c["active_bounds"]["counts"] == {"upper": 3, "lower": 3, "rest": 0}
    assert abs(c["lambda_vanish"]["lambda_vanish_lo"] - TRI) < 1e-6
    assert c["lambda_vanish"]["lambda_vanish_lo"] > SQ          # above lambda*_4: the 'lambda > lambda*' repair fails
    assert c["certificate"]["status"] == "PROVED"
    lin = c["linearisation"]
    assert lin["at_lambda"]["attracting_holonomic"] and lin["near_vanish"]["attracting_holonomic"]
    assert lin["at_lambda"]["n_zero"] == 3 and "lambda_c >=" in c["explains"]


def test_converged_run_has_no_trapping_state():
    assert _run([0.0, 0.9, 0.95, 0.05], [0.0, 0.05, 0.9, 0.95], 0.6) is None


def test_square_class_fails_above_its_threshold(square_state):
    prob = TrapProblem(4, ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)), (-1, 1, -1, -1, 1, -1), "quadratic")
    X = np.array([[0, 0], [1.7, 0], [1.7, 1.7], [0, 1.7]], float)
    u = solve(prob, gauge(X), 0.1)
    assert u is not None and conditions(prob, u, 0.1)[0]
    v = solve(prob, u, SQ + 0.02)
    assert v is None or not conditions(prob, v, SQ + 0.02)[0]
    if v is not None:
        assert krawczyk(prob, v, SQ + 0.02).status == "INCONCLUSIVE"


def test_canonical_key_is_label_free():
    edges = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
    modes = (-1, 1, -1, -1, 1, -1)
    k1, _ = canonical_key(4, edges, modes)
    perm = (2, 0, 3, 1)
    e2 = [tuple(sorted((perm[i], perm[j]))) for i, j in edges]
    order = sorted(range(6), key=lambda k: e2[k])
    k2, _ = canonical_key(4, tuple(e2[k] for k in order), tuple(modes[k] for k in order))
    assert k1 == k2
    assert canonical_key(4, edges, (1, 1, -1, -1, 1, -1))[0] != k1
