"""The collinear-triple trapping class recovered from a planted state, and undecided runs classified against it
(issue 22 items 1 and 3). Newton only: no simulation."""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from dataclasses import field as dc_field
from types import SimpleNamespace

import numpy as np
import pytest

from proofs_numeric.core.rules import TRAP, TrapAssessment, TrapRule
from proofs_numeric.equilibria.critical import HI, LO, REST, positions
from proofs_numeric.equilibria.trapping import AsymptoticState, classify
from proofs_numeric.searches.class_seeded import ClassSeed
from proofs_numeric.searches.thresholds import DecisionRule, decide
from proofs_numeric.searches.undecided import KnownClass, UndecidedRule, classify_runs

LAM, DN, N = 0.33, 2.0, 5
EDGES = tuple(itertools.combinations(range(N), 2))


def _planted_X(lam: float = LAM) -> np.ndarray:
    """Gradient points of the collinear triple (agents 0, 1, 2 at 0, a, 2a; a = (D_lo + D_hi)/3) with agents 3
    and 4 at rest on every edge (distances inside (D_lo, D_hi))."""
    a = DN * (math.exp(-lam) + math.exp(lam)) / 3
    return np.array([[0, 0], [a, 0], [2 * a, 0], [a - 0.75, 1.6], [a + 0.75, 1.6]], float)


def _frac(X: np.ndarray, lam: float, modes) -> np.ndarray:
    """ln(s)/lambda: the bound on a saturated edge, mu/d_nom (e = 0) on a rest edge."""
    mu = np.array([math.hypot(*(X[i] - X[j])) for i, j in EDGES])
    return np.array([m if m != REST else math.log(v / DN) / lam for m, v in zip(modes, mu)])


def _state(X: np.ndarray, lam: float) -> AsymptoticState:
    mu = np.array([math.hypot(*(X[i] - X[j])) for i, j in EDGES])
    sat = {(0, 1): LO, (1, 2): LO, (0, 2): HI}
    modes = tuple(sat.get(e, REST) for e in EDGES)
    frac = _frac(X, lam, modes)
    e = mu - DN * np.exp(lam * frac)
    return AsymptoticState({"claim": "planted"}, N, lam, DN, 10.0, None, "quadratic", "quadratic", "complete", EDGES,
                           modes, X, mu, e, frac, np.zeros(len(EDGES)), 0.0, 0.0, float(np.max(np.abs(e))))


@pytest.fixture(scope="module")
def planted():
    classes, notes = classify([_state(_planted_X(), LAM)])
    assert len(classes) == 1, notes
    return classes[0]


def test_planted_collinear_class_recovered(planted):
    d = planted.to_dict()
    assert d["active_bounds"]["counts"] == {"upper": 1, "lower": 2, "rest": 7}
    assert d["ratios"][:2] == pytest.approx([1.0, 1.0]) and d["ratios"][-1] == pytest.approx(2.0)
    assert "collinear" in d["description"]
    assert d["closed_form"]["lambda_vanish"] == pytest.approx(math.log(2) / 2)
    v = d["lambda_vanish"]
    assert v["lambda_vanish_lo"] - 1e-8 <= math.log(2) / 2 <= v["lambda_vanish_hi"] + 1e-8
    assert d["certificate"]["status"] == "PROVED"
    # the buckling of the middle agent: the holonomic reduction has an unstable eigenvalue
    assert d["linearisation"]["at_lambda"]["n_positive"] >= 1
    assert "unstable rate" in d["explains"] and "ln(2)/2" in d["explains"]


def _Z(X: np.ndarray, frac: np.ndarray, perm) -> np.ndarray:
    """A batch state (x, y, theta, d on the sorted complete graph) for gradient points X (quadratic field: X = -2 p)
    with the agents relabelled by ``perm`` (new agent perm[k] is old agent k)."""
    p = -X / 2
    new = np.empty_like(p)
    new[list(perm)] = p
    f = {tuple(sorted((perm[i], perm[j]))): v for (i, j), v in zip(EDGES, frac)}
    d = DN + 2 * np.arctanh(np.clip([f[e] for e in EDGES], -1 + 1e-6, 1 - 1e-6))
    return np.r_[new[:, 0], new[:, 1], np.zeros(N), d]


def _known(planted) -> KnownClass:
    c = planted
    return KnownClass(ClassSeed(c.id, c.problem, c.lam, tuple(map(tuple, positions(c.u, N)))), c.vanish)


def test_undecided_run_near_the_class_is_classified_and_one_near_nothing_is_not(planted):
    kc = _known(planted)
    Xc = kc.at(LAM)[1]
    frac = _frac(Xc, LAM, kc.seed.problem.modes)     # the class's own labelling
    rng = np.random.default_rng(3)
    # near: the class's configuration moved by 0.01 d_nom, s a little short of its bounds, agents relabelled
    near = _Z(Xc + 0.01 * rng.standard_normal(Xc.shape), 0.99 * frac, (3, 0, 4, 1, 2))
    # nothing: a random configuration with every s at mid-range
    far = _Z(rng.uniform(-3, 3, size=(N, 2)), np.zeros(len(EDGES)), tuple(range(N)))
    got = classify_runs(np.column_stack([near, far]), N, "quadratic", LAM, DN, [kc], UndecidedRule())
    assert got == [(kc.seed.id, "metastable"), None]
    # a saddle too slow to escape on the horizon the runs are judged on holds them: trapped, not metastable
    slow = KnownClass(kc.seed, kc.vanish, sigma_min=1.0)
    assert classify_runs(near[:, None], N, "quadratic", LAM, DN, [slow], UndecidedRule()) == [(kc.seed.id, "trapped")]


def test_past_the_class_end_a_run_near_it_is_a_ghost(planted):
    kc = _known(planted)
    lam = 0.35     # > ln(2)/2: the class does not exist, the run is compared with the class at its end
    Xe = kc.at(lam)[1]
    frac = _frac(Xe, kc.vanish["lambda_vanish_lo"], kc.seed.problem.modes)
    z = _Z(Xe, 0.995 * frac, tuple(range(N)))
    assert classify_runs(z[:, None], N, "quadratic", lam, DN, [kc], UndecidedRule()) == [(kc.seed.id, "ghost")]
    # a looser saturation than sat_tol is not near
    z = _Z(Xe, 0.5 * frac, tuple(range(N)))
    assert classify_runs(z[:, None], N, "quadratic", lam, DN, [kc], UndecidedRule()) == [None]


# ---- the bracket rule: classification in `decide`, and a metastable replay that is not a witness ----------------


@dataclass(frozen=True)
class _NearSaddle:
    """A problem whose screen leaves 2 starts trapped and 3 undecided, all ending at the planted collinear
    triple (a saddle), and whose replays pass the trap rule there (no simulation)."""

    n: int = N
    field: str = "quadratic"
    rule: TrapRule = TRAP
    dim: int = 3 * N
    T: float = 60.0
    lambda_star: float = 0.2
    Z: tuple = dc_field(default=())

    @property
    def batch(self):
        return SimpleNamespace(base=SimpleNamespace(d_nom=DN))

    def evaluate_ends(self, lam, U):
        K = len(U)
        status = np.array(["trapped"] * 2 + ["undecided"] * 3 + ["converged"] * (K - 5), dtype=object)
        ends = np.tile(np.asarray(self.Z)[:, None], (1, K))
        return np.where(status == "converged", -6.0, -2.0), status, ends, ends

    def evaluate(self, lam, U):
        return self.evaluate_ends(lam, U)[:2]

    def replay_end(self, lam, u):
        return TrapAssessment("trapped", 0.05, 0.01, 0.01, 0.1, 0.009, 1800.0), np.asarray(self.Z)

    def replay(self, lam, u):
        return self.replay_end(lam, u)[0]


def test_decide_classifies_undecided_starts_and_refuses_a_metastable_witness(planted):
    kc = _known(planted)
    Xc = kc.at(LAM)[1]
    modes = np.array(kc.seed.problem.modes)
    frac = _frac(Xc, LAM, modes)
    z = tuple(_Z(Xc, np.where(modes != REST, 0.995, 1.0) * frac, tuple(range(N))))   # s a little short of its bounds
    prob = _NearSaddle(Z=z)
    base = DecisionRule(n_uniform=8, n_above=8, max_replays=2, targeted=None, n_carried=0)
    # without the classification the replayed start is a witness and the undecided starts stay undecided
    d0 = decide(prob, LAM, base, np.random.default_rng(0), [])
    assert d0.hit and d0.classified is None
    known: list = []
    d = decide(prob, LAM, DecisionRule(**{**base.__dict__, "undecided": UndecidedRule()}), np.random.default_rng(0),
               [], (), known)
    assert len(known) == 1 and "collinear" in known[0].row["description"]
    assert not d.hit                              # the replay ends at a saddle: metastable, not a witness
    assert d.classified == {known[0].seed.id: {"metastable": 3}} and d.n_open == 0 and d.n_undecided == 3


def test_threshold_classes_carried_into_the_trapping_section(planted):
    from proofs_numeric.trapping_section import threshold_classes

    row = planted.to_dict()
    t = {"claim": "repair_thm1_feasible", "n": N, "field": "quadratic", "undecided_classes": [row, {"id": "short"}],
         "undecided_classified": {row["id"]: {"metastable": 7}}}
    got = threshold_classes([t, dict(t)], set())
    assert [r["id"] for r in got] == [row["id"]]          # once, and rows without a description are not classes
    assert got[0]["undecided_decided"] == {"metastable": 7} and "N = 5" in got[0]["source"]
    assert threshold_classes([t], {row["id"]}) == []      # already a witness class


@pytest.mark.parametrize("bad", [{"match_tol": 0.0}, {"sat_tol": 1.0}, {"max_polish": -1}, {"escape_efolds": 0.0}])
def test_bad_undecided_rule_is_refused_naming_the_field(bad):
    from flexflock_base.errors import InvalidArgument
    from proofs_numeric.searches.undecided import UndecidedRule
    (name, _value), = bad.items()
    with pytest.raises(InvalidArgument, match=f"UndecidedRule: {name} must be"):
        UndecidedRule(**bad)


def _near_reference(kc, Xc, mu_run, frac, n, d_nom, rule) -> bool:
    """The match one placement of the class's core at a time (the plain loop the vectorised match replaced)."""
    prob = kc.seed.problem
    edges = [e for e, m in zip(prob.edges, prob.modes) if m != REST]
    modes = np.array([m for m in prob.modes if m != REST])
    core = sorted({a for e in edges for a in e})
    pos = {a: k for k, a in enumerate(core)}
    index = {e: k for k, e in enumerate(itertools.combinations(range(n), 2))}
    mu_c = np.array([math.hypot(*(Xc[i] - Xc[j])) for i, j in edges])
    for perm in itertools.permutations(range(n), len(core)):
        ks = [index[tuple(sorted((perm[pos[i]], perm[pos[j]])))] for i, j in edges]
        if np.max(np.abs(mu_run[ks] - mu_c)) <= rule.match_tol * d_nom and np.max(1 - modes * frac[ks]) <= rule.sat_tol:
            return True
    return False


def test_the_match_to_a_class_core_is_the_plain_loop_over_placements():
    """Random cores (2..6 agents of N = 4..6), runs that are the class relabelled with small or large noise and s
    near or off its bounds: the vectorised match says "near" exactly when the loop over placements does."""
    from proofs_numeric.searches.undecided import _near
    rng, rule, seen = np.random.default_rng(3), UndecidedRule(), set()
    for trial in range(40):
        n = int(rng.integers(4, 7))
        E = list(itertools.combinations(range(n), 2))
        core = sorted(rng.choice(n, int(rng.integers(2, n + 1)), replace=False).tolist())
        edges = [e for e in E if e[0] in core and e[1] in core]
        modes = [int(rng.choice([LO, HI])) if rng.random() < 0.6 else REST for _ in edges]
        modes[0] = modes[0] or HI
        kc = SimpleNamespace(seed=SimpleNamespace(problem=SimpleNamespace(modes=tuple(modes), edges=tuple(edges))))
        Xc, perm = rng.normal(size=(n, 2)) * 2, rng.permutation(n)
        Xr = np.empty_like(Xc)
        Xr[perm] = Xc
        Xr += rng.normal(size=Xr.shape) * (0.001 if trial % 2 else 0.05)
        mu = np.array([math.hypot(*(Xr[i] - Xr[j])) for i, j in E])
        frac = np.zeros(len(E))
        for (i, j), m in zip(edges, modes):
            frac[E.index(tuple(sorted((perm[i], perm[j]))))] = m * (0.99 if trial % 3 else 0.8)
        got = _near(kc, Xc, mu, frac, n, DN, rule)
        assert got == _near_reference(kc, Xc, mu, frac, n, DN, rule), trial
        seen.add(got)
    assert seen == {True, False}
