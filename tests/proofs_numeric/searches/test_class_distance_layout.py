"""The class search's "distance" score reads d on the class's edges in both batch layouts (static 3N + M, switching
3N + 2M with the mask): the switching layout raised IndexError before (boolean index of M against 2M entries)."""
import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest

from proofs_numeric.equilibria.critical import HI, LO, TrapProblem
from proofs_numeric.searches.class_seeded import ClassSeed, _distance_scores

N, D_NOM, LAM = 4, 2.0, 0.26
PAIRS = tuple(itertools.combinations(range(N), 2))
SHORT = 0.01          # 1 - mode ln(s)/lambda on every saturated edge of the planted state


def _triangle() -> ClassSeed:
    a = (D_NOM * math.exp(-LAM) + math.sqrt(3) * D_NOM * math.exp(LAM)) / 4
    X = ((0.0, 0.0),) + tuple((a * math.cos(t), a * math.sin(t)) for t in (0.0, 2 * math.pi / 3, 4 * math.pi / 3))
    return ClassSeed("planted-triangle", TrapProblem(N, PAIRS, (LO, LO, LO, HI, HI, HI), "quadratic"), LAM, X)


def _state(cls: ClassSeed, active=None) -> np.ndarray:
    p = -np.asarray(cls.X, float) / 2                     # X = -2 p for the quadratic field
    modes = np.asarray(cls.problem.modes, float)
    d = D_NOM + 2 * np.arctanh(modes * (1 - SHORT))
    z = np.r_[p[:, 0], p[:, 1], np.zeros(N), d]
    return z if active is None else np.r_[z, active]


def _problem(z):
    return SimpleNamespace(n=N, field="quadratic", batch=SimpleNamespace(base=SimpleNamespace(d_nom=D_NOM)),
                           evaluate_states=lambda lam, U: (None, ["undecided"], z[:, None]))


@pytest.mark.parametrize("layout", ["static", "switching"])
def test_the_distance_score_of_a_state_on_the_class_is_its_s_shortfall(layout):
    cls = _triangle()
    z = _state(cls, None if layout == "static" else np.ones(len(PAIRS)))
    out, _st = _distance_scores(_problem(z), LAM, [(cls, np.asarray(cls.X, float))], [0], np.zeros((1, 3 * N)))
    assert out[0] == pytest.approx(-SHORT, abs=1e-9)


def test_a_class_edge_inactive_in_a_switching_state_reads_s_one():
    cls = _triangle()
    act = np.ones(len(PAIRS))
    act[PAIRS.index((1, 2))] = 0.0
    out, _st = _distance_scores(_problem(_state(cls, act)), LAM, [(cls, np.asarray(cls.X, float))], [0],
                                np.zeros((1, 3 * N)))
    assert out[0] == pytest.approx(-1.0, abs=1e-9)      # that edge's s = 1: short of its bound by 1
