"""A class-seeded search that pays for its own class (searches/class_discovery.py): the discovery keeps a class only
when it is certified, attracting and above conv_tol at the target, and charges every screened start. Planted screen
end states on classes of the saved full thresholds run (computed by the toolkit); Newton and arb only, no
simulation."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from proofs_numeric.searches.class_discovery import Discovered, Discovery, PaidSearch, discover_alive
from proofs_numeric.searches.class_seeded import ClassSeed
from proofs_numeric.searches.targeted import SearchResult
from tests.paths import ROOT

SAVED = ROOT / "docs" / "results" / "thresholds_full.json"
ATTRACTING, SADDLE = "trap-N5-quadratic-1fac4005", "trap-N5-quadratic-283a01d6"   # 3/5/2 class; collinear triple
D_NOM, N = 2.0, 5


def _entry(cid: str) -> dict:
    import json

    doc = json.loads(SAVED.read_text())
    return next(c for t in doc["thresholds"] for c in (t.get("undecided_classes") or []) if c["id"] == cid)


def end_on(entry: dict, lam: float) -> np.ndarray:
    """A batch end state (x, y, theta, d on the sorted complete graph) on the class's member at lam (X = -2 p)."""
    seed = ClassSeed.from_ledger(entry)
    X = seed.at(lam)
    assert X is not None
    p = -X / 2
    modes = dict(zip(seed.problem.edges, seed.problem.modes))
    frac = [modes[(i, j)] * (1 - 1e-9) if modes[(i, j)] else math.log(math.hypot(*(X[i] - X[j])) / D_NOM) / lam
            for i, j in seed.problem.edges]
    return np.r_[p[:, 0], p[:, 1], np.zeros(N), D_NOM + 2 * np.arctanh(np.asarray(frac))]


class Screen:
    """A stub problem whose screen returns 'converged' for every start but the ``at``-th, which ends at ``z``."""

    def __init__(self, z: np.ndarray, at: int):
        self.z, self.at, self.seen = z, at, 0
        self.n, self.field, self.dim = N, "quadratic", 3 * N
        self.batch = SimpleNamespace(base=SimpleNamespace(d_nom=D_NOM))
        self.rule = SimpleNamespace(conv_tol=1e-3)

    def evaluate_ends(self, lam, U):
        k = len(U)
        status = np.array(["converged"] * k, dtype=object)
        ends = np.full((len(self.z), k), np.nan)
        if self.seen <= self.at < self.seen + k:
            status[self.at - self.seen] = "trapped"
            ends[:, self.at - self.seen] = self.z
        self.seen += k
        return np.zeros(k), status, np.zeros((len(self.z), k)), ends


@pytest.fixture(scope="module")
def attracting_end():
    return end_on(_entry(ATTRACTING), 0.30)


def test_the_discovery_keeps_the_attracting_class_alive_at_the_target_and_charges_every_screened_start(attracting_end):
    got = discover_alive(Screen(attracting_end, at=20), 0.30, 0.31, np.random.default_rng(1),
                         Discovery(budget=64, batch=16, polish=2))
    assert [kc.seed.id for kc in got.alive] == [ATTRACTING]
    assert got.simulations == 32 and got.polished == 1          # stopped after the batch that held the trapped end


def test_a_class_that_ends_below_the_target_is_not_kept_and_the_budget_is_spent(attracting_end):
    got = discover_alive(Screen(attracting_end, at=3), 0.30, 0.3160, np.random.default_rng(1),
                         Discovery(budget=48, batch=16, polish=2))    # the 3/5/2 class ends at 0.315472
    assert ATTRACTING in [kc.seed.id for kc in got.known] and not got.alive
    assert got.simulations == 48


def test_a_saddle_is_never_kept():
    lam = 0.3365453212768216                                    # the saddle's own lambda
    got = discover_alive(Screen(end_on(_entry(SADDLE), lam), at=0), lam, lam + 0.002, np.random.default_rng(1),
                         Discovery(budget=32, batch=16, polish=2))
    assert SADDLE in [kc.seed.id for kc in got.known] and not got.alive and got.simulations == 32


def test_the_paid_cost_adds_the_discovery_to_the_search():
    disc = Discovered((), (), 40, 0.30, 0.31, 1)
    assert PaidSearch(disc, None).sims_to_hit is None and PaidSearch(disc, None).simulations == 40
    hit = PaidSearch(disc, SearchResult(24, 3, 17, [0.5] * 15, {}))
    assert hit.sims_to_hit == 40 + 17 + 3 and hit.simulations == 40 + 24 + 3
