"""The falsification-power benchmark's decider (benchmarks/bench_class_search.py): under ``--confirm class`` a
replay is a hit only by the thresholds' own class rule (:func:`proofs_numeric.searches.class_confirm.
confirm_by_class`: it stays on a member certified and attracting at lambda, max|e*| >= conv_tol), whatever the
trap rule says. Classes from the saved full thresholds run (computed by the toolkit); the replay path is planted (no
simulation)."""
from __future__ import annotations

import math
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from proofs_numeric.core.rules import TrapAssessment
from proofs_numeric.searches.trapped_runs import ReplayPath
from tests.paths import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_class_search import Decider, load_classes

SAVED = ROOT / "docs" / "results" / "thresholds_full.json"
ATTRACTING, SADDLE = "trap-N5-quadratic-1fac4005", "trap-N5-quadratic-283a01d6"   # 3/5/2 class; collinear triple
D_NOM = 2.0


@pytest.fixture(scope="module")
def entries():
    got = [c for c in load_classes([SAVED]) if int(c["n"]) == 5]
    assert len({c["id"] for c in got}) == len(got)              # one entry per class id across cases
    assert {ATTRACTING, SADDLE} <= {c["id"] for c in got}
    return got


def _end_at(entry: dict, lam: float) -> np.ndarray:
    """A batch end state (x, y, theta, d on the sorted complete graph) sitting on the class's member at lam."""
    from proofs_numeric.searches.class_seeded import ClassSeed

    seed = ClassSeed.from_ledger(entry)
    X = seed.at(lam)
    assert X is not None
    p = -X / 2                                                  # quadratic field: X = grad J(p) = -2 p
    modes = dict(zip(seed.problem.edges, seed.problem.modes))
    frac = []
    for i, j in seed.problem.edges:
        mu = math.hypot(*(X[i] - X[j]))
        frac.append(modes[(i, j)] * (1 - 1e-9) if modes[(i, j)] else math.log(mu / D_NOM) / lam)
    d = D_NOM + 2 * np.arctanh(np.asarray(frac))
    return np.r_[p[:, 0], p[:, 1], np.zeros(5), d]


def _problem(z: np.ndarray, status: str = "undecided", m_min: float = 0.02):
    """A stub problem whose long replay stays at the end state z on the second half of its window."""
    a = TrapAssessment(status, 0.1, 0.02, 0.02, 0.0, 0.02, 18000.0)
    path = ReplayPath(np.linspace(9030.0, 18000.0, 5), np.tile(z[:, None], (1, 5)), m_min)
    return SimpleNamespace(n=5, field="quadratic", batch=SimpleNamespace(base=SimpleNamespace(d_nom=D_NOM)),
                           rule=SimpleNamespace(conv_tol=1e-3), replay_path=lambda lam, u, k: (a, path))


def test_a_replay_staying_on_the_attracting_class_is_a_hit_by_the_thresholds_class_rule(entries):
    lam = 0.30
    z = _end_at(next(c for c in entries if c["id"] == ATTRACTING), lam)
    known: list = []
    dec = Decider(_problem(z), lam, known)                     # the rule polishes the class from the replay's end
    got = dec(np.full(15, 0.5))
    assert got.status == "trapped" and got.verdict.class_id == ATTRACTING
    assert dec.witness["class"] == ATTRACTING and len(dec.witness["u"]) == 15
    assert [kc.seed.id for kc in known] == [ATTRACTING]


def test_a_converged_or_too_small_replay_is_not_a_hit(entries):
    lam = 0.30
    z = _end_at(next(c for c in entries if c["id"] == ATTRACTING), lam)
    assert Decider(_problem(z, "converged"), lam, []).__call__(np.full(15, 0.5)).status == "converged"
    low = Decider(_problem(z, m_min=5e-4), lam, [])             # max|e| falls below conv_tol on the window
    assert low(np.full(15, 0.5)).status == "undecided" and low.witness is None


def test_a_replay_on_a_saddle_passes_the_trap_rule_but_is_refused_by_the_class_rule(entries):
    lam = 0.3365453212768216                                    # the saddle's own lambda
    z = _end_at(next(c for c in entries if c["id"] == SADDLE), lam)
    strict = Decider(_problem(z, "trapped"), lam, [])
    assert strict(np.full(15, 0.5)).status == "undecided" and strict.witness is None
    assert "not attracting" in strict.ends[-1][1]
    plain = Decider(SimpleNamespace(replay=lambda lam, u: TrapAssessment("trapped", 0.1, 0.02, 0.02, 0.0, 0.02,
                                                                         18000.0)), lam, [], confirm="rule")
    assert plain(np.full(15, 0.5)).status == "trapped" and plain.hit_at_class() is True
