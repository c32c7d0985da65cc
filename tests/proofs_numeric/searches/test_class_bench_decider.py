"""The falsification-power benchmark's decider (benchmarks/bench_class_search.py): a replay the trap rule passes
counts under ``--confirm class`` only when it ends at a class that exists and attracts at lambda. Classes from the
saved full thresholds run (computed by the toolkit); the replay is planted (no simulation)."""
from __future__ import annotations

import math
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from proofs_numeric.core.rules import TrapAssessment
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


def _problem(z: np.ndarray):
    trapped = TrapAssessment("trapped", 0.1, 0.02, 0.02, 0.0, 0.02, 18000.0)
    return SimpleNamespace(n=5, field="quadratic", batch=SimpleNamespace(base=SimpleNamespace(d_nom=D_NOM)),
                           replay_end=lambda lam, u: (trapped, z))


def test_a_replay_on_the_attracting_class_is_a_hit_and_records_its_class(entries):
    lam = 0.30
    dec = Decider(_problem(_end_at(next(c for c in entries if c["id"] == ATTRACTING), lam)), lam, entries,
                  require_class=True)
    assert dec(np.full(15, 0.5)).status == "trapped"
    assert dec.hit_at_class() is True
    assert dec.witness["class"] == [ATTRACTING, "trapped"] and len(dec.witness["u"]) == 15


def test_a_replay_on_a_saddle_passes_the_rule_but_is_refused_by_class(entries):
    lam = 0.3365453212768216                                    # the saddle's own lambda
    z = _end_at(next(c for c in entries if c["id"] == SADDLE), lam)
    strict = Decider(_problem(z), lam, entries, require_class=True)
    assert strict(np.full(15, 0.5)).status == "undecided" and strict.witness is None
    assert strict.ends[-1] == ("trapped", (SADDLE, "metastable"))
    plain = Decider(_problem(z), lam, entries)
    assert plain(np.full(15, 0.5)).status == "trapped" and plain.hit_at_class() is False
