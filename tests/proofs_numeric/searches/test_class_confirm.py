"""A witness confirmed by the certified attracting class it stays on (issue 22 item 1, near a class's end), and
refused on a saddle, past conv_tol, or moving away. Planted paths, Newton and arb only: no simulation."""
from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest

from proofs_numeric.core.rules import TRAP
from proofs_numeric.equilibria.critical import REST, edge_mu, gauge, positions
from proofs_numeric.equilibria.trapping import AsymptoticState, classify
from proofs_numeric.searches.class_confirm import (
    ClassConfirm,
    ClassConfirmed,
    attracting_alive,
    class_above_row,
    class_end_row,
    confirm_by_class,
    max_e_star,
)
from proofs_numeric.searches.class_seeded import ClassSeed
from proofs_numeric.searches.trapped_runs import ReplayPath
from proofs_numeric.searches.undecided import KnownClass

from .planted_problems import OnClassProblem, class_rule

DN, N, CONV = 2.0, 5, 1e-3
EDGES = tuple(itertools.combinations(range(N), 2))
#: the N = 5 class with 3 edges at the upper bound, 5 at the lower, 2 at rest (a planted state: its gradient points
#: at lambda = 0.2598, from a full-profile witness); classify() polishes, certifies and follows it itself
X_352 = np.array([[0.0, 0.0], [1.5014474830856126, 0.0], [0.7353348740465745, 1.309055830541627],
                  [0.4122360899359674, -1.3228178585470418], [-0.9514224595250949, 1.0072641084878864]])
LAM_352 = 0.2597937942792057
MODES_352 = {(0, 1): -1, (0, 2): -1, (0, 3): -1, (0, 4): -1, (1, 2): -1, (1, 3): 0, (2, 4): 0, (1, 4): 1, (2, 3): 1,
             (3, 4): 1}


def _state(X, lam, modes) -> AsymptoticState:
    mu = np.array([math.hypot(*(X[i] - X[j])) for i, j in EDGES])
    md = tuple(modes.get(e, REST) for e in EDGES)
    frac = np.array([m if m != REST else math.log(v / DN) / lam for m, v in zip(md, mu)])
    e = mu - DN * np.exp(lam * frac)
    return AsymptoticState({"claim": "planted"}, N, lam, DN, 10.0, None, "quadratic", "quadratic", "complete", EDGES,
                           md, X, mu, e, frac, np.zeros(len(EDGES)), 0.0, 0.0, float(np.max(np.abs(e))))


def _known(c) -> KnownClass:
    return KnownClass(ClassSeed(c.id, c.problem, c.lam, tuple(map(tuple, positions(c.u, N)))), c.vanish)


@pytest.fixture(scope="module")
def attracting():
    classes, notes = classify([_state(X_352, LAM_352, MODES_352)])
    assert len(classes) == 1, notes
    return _known(classes[0])


@pytest.fixture(scope="module")
def saddle():
    lam = 0.33
    a = DN * (math.exp(-lam) + math.exp(lam)) / 3
    X = np.array([[0, 0], [a, 0], [2 * a, 0], [a - 0.75, 1.6], [a + 0.75, 1.6]], float)
    classes, notes = classify([_state(X, lam, {(0, 1): -1, (1, 2): -1, (0, 2): 1})])
    assert len(classes) == 1, notes
    return _known(classes[0])


def _path(kc, lam, *, perm=(2, 4, 0, 1, 3), offsets=(0.004, 0.003, 0.002, 0.001, 0.0005), short=0.01,
          m_min=None) -> ReplayPath:
    """States on the class's member at ``lam``, moved by ``offsets`` (units of d_nom, one per sample) and with s
    ``short`` of its bounds, agents relabelled (new agent perm[k] is the class's agent k); quadratic field
    X = -2 p."""
    X = kc.at(lam)[1]
    prob = kc.seed.problem
    mu = edge_mu(prob, gauge(X))
    frac = {e: (m * (1 - short) if m != REST else math.log(v / DN) / lam) for e, m, v in zip(prob.edges, prob.modes, mu)}
    rng = np.random.default_rng(7)
    cols = []
    for off in offsets:
        Xs = X + off * DN * rng.uniform(-0.5, 0.5, size=X.shape) / math.sqrt(2)
        p = -Xs / 2
        new = np.empty_like(p)
        new[list(perm)] = p
        f = {tuple(sorted((perm[i], perm[j]))): frac[(i, j)] for i, j in prob.edges}
        d = DN + 2 * np.arctanh(np.clip([f[e] for e in EDGES], -1 + 1e-9, 1 - 1e-9))
        cols.append(np.r_[new[:, 0], new[:, 1], np.zeros(N), d])
    e_star = float(np.max(np.abs([v - DN * math.exp(m * lam) for v, m in zip(mu, prob.modes) if m != REST])))
    return ReplayPath(np.linspace(9030.0, 18000.0, len(offsets)), np.column_stack(cols),
                      e_star if m_min is None else m_min)


def _confirm(kc, lam, path, rule=None):
    return confirm_by_class(path, N, "quadratic", lam, DN, [kc], rule or ClassConfirm(), conv_tol=CONV)


def test_a_run_staying_on_the_certified_attracting_class_is_confirmed(attracting):
    lam = 0.3140        # max|e*| = 0.0040: above conv_tol, below the trap rule's reach near the end (0.315472)
    v = _confirm(attracting, lam, _path(attracting, lam))
    assert v.confirmed, v.reason
    ev = v.evidence
    assert ev["certificate"]["status"] == "PROVED" and ev["certificate"]["margins"]["sat_e_max_lower"] >= CONV
    assert ev["attracting_holonomic"] and ev["max_real_nonzero"] < 0
    # the class has a symmetry, so the relabelling found need not be the planted one; it matches on every sample
    assert sorted(ev["relabelling"]) == list(range(N)) and max(ev["distance_on_path"]) <= 0.01 * DN
    assert ClassConfirmed(_Assessment(), v).to_dict()["status"] == "trapped"
    assert attracting_alive([attracting], N, lam, CONV) == [attracting]


def test_the_same_path_on_a_saddle_is_refused(saddle):
    lam = 0.33
    v = _confirm(saddle, lam, _path(saddle, lam, short=0.01))
    assert not v.confirmed and "not attracting" in v.reason
    assert attracting_alive([saddle], N, lam, CONV) == []


def test_refused_when_moving_away_or_off_the_member_or_converged(attracting):
    lam = 0.3140
    away = _path(attracting, lam, offsets=(0.0005, 0.001, 0.002, 0.003, 0.004))
    v = _confirm(attracting, lam, away)
    assert not v.confirmed and "moves away" in v.reason
    # leaves in the middle and comes back: the end nearer than the first sample, the samples between farther
    back = _path(attracting, lam, offsets=(0.002, 0.001, 0.004, 0.003, 0.0009))
    v = _confirm(attracting, lam, back)
    assert not v.confirmed and "moves away" in v.reason
    off = _path(attracting, lam, offsets=(0.004, 0.003, 0.03, 0.001, 0.0005))    # one sample 0.03 d_nom off
    assert not _confirm(attracting, lam, off).confirmed
    low = _path(attracting, lam, m_min=0.5 * CONV)      # max|e| dipped below conv_tol on the window
    assert "below conv_tol" in _confirm(attracting, lam, low).reason
    unsat = _path(attracting, lam, short=0.2)           # s far from its bounds: not at the trapping state
    assert not _confirm(attracting, lam, unsat).confirmed


def test_refused_where_the_certified_error_is_below_conv_tol_and_past_the_end(attracting):
    lam = 0.3153        # max|e*| ~ 5e-4 < conv_tol: such a state counts as converged by the campaigns' rule
    v = _confirm(attracting, lam, _path(attracting, lam, m_min=2 * CONV))
    assert not v.confirmed and "below conv_tol" in v.reason
    end = attracting.end
    assert 0.3154 < end < 0.3156
    assert not _confirm(attracting, end + 1e-4, _path(attracting, end - 1e-6, m_min=2 * CONV)).confirmed


class _Assessment:
    status = "undecided"

    def to_dict(self):
        return {"status": self.status}


def test_a_bracket_around_the_class_end_rests_on_it_and_one_away_from_it_does_not(attracting, saddle):
    end = attracting.end
    row = class_end_row(attracting, 0.3140, 0.3160, conv_tol=CONV, abut=0.0016)
    assert row["relation"] == "inside" and row["lambda_vanish_hi"] == end and row["certificate"] == "PROVED"
    assert row["closed_form_match"] == "ln(2 cos(pi/9))/2"
    # max|e*| = 0.0040 at 0.3140, 0.0014 at 0.31496, 7e-4 at 0.3152: conv_tol is crossed in between
    assert 0.31496 < row["lambda_e_conv"] < 0.3152
    assert max_e_star(attracting, row["lambda_e_conv"]) == pytest.approx(CONV, rel=1e-3)
    assert class_end_row(attracting, 0.3157, 0.3170, conv_tol=CONV, abut=0.0016)["relation"] == "abuts"
    assert class_end_row(attracting, 0.30, 0.31, conv_tol=CONV, abut=0.0016) is None
    # the collinear saddle's end (ln(2)/2) inside a bracket is no class end lambda_c rests on
    assert class_end_row(saddle, 0.34, 0.35, conv_tol=CONV, abut=0.0016) is None


def test_a_class_alive_above_the_clear_end_is_reported_and_one_ending_in_the_bracket_is_not(attracting, saddle):
    """class_above_row: the 3/5/2 class (end 0.315472) outlives a bracket cleared at 0.3100 (certified, attracting,
    max|e*| >= conv_tol there); not a bracket whose clear end is within abut of the end (class_end_row's case), nor
    one past the end, nor the saddle, nor a conv_tol the member's certified max|e*| does not reach."""
    row = class_above_row(attracting, 0.3100, conv_tol=CONV, abut=0.0016)
    assert row["class_id"] == attracting.seed.id and row["certificate"] == "PROVED" and row["certified_at"] == 0.31
    assert row["lambda_vanish_hi"] == attracting.end and row["sat_e_max_lower"] >= CONV
    assert 0.31496 < row["lambda_e_conv"] < 0.3152  # the same crossing as class_end_row's
    assert "outlives the bracket" in row["statement"]
    assert class_above_row(attracting, 0.3150, conv_tol=CONV, abut=0.0016) is None
    assert class_above_row(attracting, 0.3160, conv_tol=CONV, abut=0.0) is None
    assert class_above_row(saddle, 0.30, conv_tol=CONV, abut=0.0016) is None
    assert class_above_row(attracting, 0.3100, conv_tol=1.0, abut=0.0016) is None


# ---- in the bisection: the class-seeded targeted search, its hit confirmed by the class ------------------------


def _OnClass(path, **kw) -> OnClassProblem:
    return OnClassProblem(path, n=N, state_rows=3 * N + len(EDGES), d_nom=DN, **kw)


def test_class_seeded_starts_find_a_witness_the_class_confirms_and_none_on_a_saddle(attracting, saddle):
    from proofs_numeric.searches.thresholds import decide
    lam = 0.3140
    prob = _OnClass(_path(attracting, lam))
    d = decide(prob, lam, class_rule(4), np.random.default_rng(0), [], (), [attracting])
    assert d.hit and d.witness["confirmed_by"] == "class" and d.witness["class_id"] == attracting.seed.id
    assert d.n_uniform == 8 and d.n_targeted == 4 and np.all((0 <= np.array(d.witness_u)) & (np.array(d.witness_u) <= 1))
    # without the seeded search the uniform starts (all converged) give no hit
    assert not decide(_OnClass(_path(attracting, lam)), lam, class_rule(0), np.random.default_rng(0), [], (),
                      [attracting]).hit
    # a saddle seeds nothing and confirms nothing
    d = decide(_OnClass(_path(saddle, 0.33)), 0.33, class_rule(4), np.random.default_rng(0), [], (), [saddle])
    assert not d.hit and d.n_targeted == 0
    # a run moving away from the attracting member is no witness either
    away = _OnClass(_path(attracting, lam, offsets=(0.0005, 0.001, 0.002, 0.003, 0.004)))
    assert not decide(away, lam, class_rule(4), np.random.default_rng(0), [], (), [attracting]).hit


def test_the_clear_end_is_searched_again_near_a_class_found_after_it_was_cleared(attracting, saddle):
    """A lambda cleared before the class alive there was known is decided again by the class-seeded search once
    the bisection stops (the N = 7 quadratic bracket of session 23 was cleared at 0.46605 below confirmed
    witnesses at 0.468 and 0.471 on a class found later)."""
    from proofs_numeric.searches.thresholds import recheck_clear_end
    lam = 0.3140
    prob = _OnClass(_path(attracting, lam), calls=1)     # every start from here on ends on the class
    d = recheck_clear_end(prob, lam, class_rule(4), np.random.default_rng(0), [attracting])
    assert d is not None and d.hit and d.lam == lam and d.witness["confirmed_by"] == "class"
    assert d.n_uniform == 0 and d.n_targeted == 4 and d.simulations > 0
    # nothing to search again: no seeded search, no class known, only a saddle, past the class's end
    assert recheck_clear_end(prob, lam, class_rule(0), np.random.default_rng(0), [attracting]) is None
    assert recheck_clear_end(prob, lam, class_rule(4), np.random.default_rng(0), []) is None
    assert recheck_clear_end(_OnClass(_path(saddle, 0.33), calls=1), 0.33, class_rule(4), np.random.default_rng(0),
                             [saddle]) is None
    assert recheck_clear_end(prob, attracting.end + 1e-3, class_rule(4), np.random.default_rng(0), [attracting]) is None
    # a run moving away from the member is searched but gives no witness: the clear end stays clear
    away = _OnClass(_path(attracting, lam, offsets=(0.0005, 0.001, 0.002, 0.003, 0.004)), calls=1)
    d = recheck_clear_end(away, lam, class_rule(4), np.random.default_rng(0), [attracting])
    assert d is not None and not d.hit


def test_a_hit_at_the_clear_end_moves_the_lower_end_up_and_the_bisection_goes_on(monkeypatch):
    """The bisection with the clear end searched again: uniform starts fail below 0.30 only, the class-seeded
    search hits below 0.35 once the class is known (after the first bracket was made): the bracket ends around
    0.35, not 0.30 (decide, the recheck and the final sample stubbed: the loop alone)."""
    from proofs_numeric.searches import threshold_bisection as th  # the loop and the names it calls

    rechecked = []

    def decide(problem, lam, rule, rng, seeds, classes=(), known=None, ends_out=None):
        # decide's own seeded search hits below 0.35 once the class is known (found by the time of the recheck)
        hit = lam < 0.30 or (bool(rechecked) and lam < 0.35)
        return th.Decision(lam, hit, 8, 0, 0, 0, 8, [0.5] * 3 if hit else None)

    def recheck(problem, hi, rule, rng, known):
        rechecked.append(hi)
        return th.Decision(hi, hi < 0.35, 0, 0, 0, 4, 4, [0.5] * 3 if hi < 0.35 else None)

    monkeypatch.setattr(th, "decide", decide)
    monkeypatch.setattr(th, "recheck_clear_end", recheck)
    monkeypatch.setattr(th, "verify_above", lambda problem, hi, lam_hi, rule, rng, known: th.Decision(hi, False, 8, 0, 0, 0, 8))
    prob = SimpleNamespace(lambda_star=0.2, n=N, rule=TRAP)
    rule = th.DecisionRule(n_uniform=8, n_above=8, targeted=None, n_carried=0, rel_width=0.01)
    got = th.bisect_threshold(prob, 0.6, rule)
    assert got.status == "bracketed" and got.lo_source == "witness"
    assert got.lo < 0.35 <= got.hi and got.hi - got.lo <= 0.01 * got.hi
    assert len(rechecked) > 1 and rechecked[-1] >= 0.35      # searched again until the clear end held
    # without the recheck (a miss at once) the bracket stays at the uniform starts' 0.30
    rechecked.clear()
    monkeypatch.setattr(th, "recheck_clear_end", lambda *a: None)
    got = th.bisect_threshold(prob, 0.6, rule)
    assert got.lo < 0.30 <= got.hi
