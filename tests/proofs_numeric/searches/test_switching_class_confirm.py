"""Theorem 2's witnesses confirmed by the certified attracting class of their final graph (issue 22, switching
runs near a class's end): the rational barrier's 3/5/2 class at N = 5 planted in switching replay paths (the
batch layout with its 0/1 mask). Confirmed on the class with a complete final graph; refused on a saddle, past
the class's end, for a path that leaves the member in the middle, for a final graph that is not the class's or one
that changes on the path. Newton and arb only: no simulation."""
from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest

from proofs_numeric.core.rules import TRAP
from proofs_numeric.equilibria.critical import REST, edge_mu, gauge
from proofs_numeric.searches.class_confirm import (
    ClassConfirm,
    attracting_alive,
    complete_pair_states,
    confirm_by_class,
    moving_away,
    pair_states_of,
)
from proofs_numeric.searches.switching_end_states import SwitchingEnds
from proofs_numeric.searches.trapped_runs import ReplayPath

from .planted_problems import OnClassProblem, class_rule

DN, N, CONV, LAM = 2.0, 5, 1e-3, 0.3140
PAIRS = tuple(itertools.combinations(range(N), 2))
ENDS = SwitchingEnds(N, "rational_barrier", 10.0, 9.99)
SIGMA_MIN = 1.0 / (300 * 60.0)
#: the quadratic potential's 3/5/2 state at 0.2598 (a full-profile witness); discover() polishes it into the rational
#: barrier's class of the complete final graph (which ends at the same 0.315472: e* = 0 there is geometry alone)
X_352 = np.array([[0.0, 0.0], [1.5014474830856126, 0.0], [0.7353348740465745, 1.309055830541627],
                  [0.4122360899359674, -1.3228178585470418], [-0.9514224595250949, 1.0072641084878864]])
LAM_352 = 0.2597937942792057
MODES_352 = {(0, 1): -1, (0, 2): -1, (0, 3): -1, (0, 4): -1, (1, 2): -1, (1, 3): 0, (2, 4): 0, (1, 4): 1, (2, 3): 1,
             (3, 4): 1}


def _column(X, lam, modes, perm=tuple(range(N)), active=None, short=0.0) -> np.ndarray:
    """A switching batch column [x, y, theta; d; active] (quadratic field: X = -2 p), agents relabelled (new agent
    perm[k] is old agent k), saturated s ``short`` of their bounds, rest edges at e = 0."""
    mu = {e: math.hypot(*(X[e[0]] - X[e[1]])) for e in PAIRS}
    frac = {e: modes[e] * (1 - short) if modes.get(e, REST) != REST else math.log(mu[e] / DN) / lam for e in PAIRS}
    p = np.empty_like(X)
    p[list(perm)] = -X / 2
    f = {tuple(sorted((perm[i], perm[j]))): v for (i, j), v in frac.items()}
    d = DN + 2 * np.arctanh(np.clip([f[e] for e in PAIRS], -1 + 1e-9, 1 - 1e-9))
    act = np.ones(len(PAIRS)) if active is None else np.asarray(active, float)
    return np.r_[p[:, 0], p[:, 1], np.zeros(N), d, act]


@pytest.fixture(scope="module")
def attracting():
    got = ENDS.discover(_column(X_352, LAM_352, MODES_352)[:, None], N, "quadratic", LAM_352, DN, [],
                        sigma_min=SIGMA_MIN)
    assert len(got) == 1
    kc = got[0]
    assert kc.row["potential"] == "rational_barrier" and kc.row["graph"] == "complete"
    assert kc.row["active_bounds"]["counts"] == {"upper": 3, "lower": 5, "rest": 2}
    return kc


@pytest.fixture(scope="module")
def saddle():
    """The rational barrier's collinear triple (a saddle at 0.32, test_switching_end_states)."""
    lam = 0.32
    a = DN * (math.exp(-lam) + math.exp(lam)) / 3
    X = np.array([[0, 0], [a, 0], [2 * a, 0], [a - 0.75, 1.6], [a + 0.75, 1.6]], float)
    got = ENDS.discover(_column(X, lam, {(0, 1): -1, (1, 2): -1, (0, 2): 1})[:, None], N, "quadratic", lam, DN, [],
                        sigma_min=SIGMA_MIN)
    assert len(got) == 1
    return got[0]


def _path(kc, lam, *, offsets=(0.004, 0.003, 0.002, 0.001, 0.0005), perm=(2, 4, 0, 1, 3), short=0.01,
          active=None, m_min=None) -> ReplayPath:
    """A switching replay's path on the class's member at ``lam``, moved along one fixed direction by ``offsets``
    (units of d_nom, one per sample); ``active``: the mask per sample (None: complete at every sample)."""
    X = kc.at(lam)[1]
    prob = kc.seed.problem
    modes = dict(zip(prob.edges, prob.modes))
    direction = np.random.default_rng(7).uniform(-0.5, 0.5, size=X.shape) / math.sqrt(2)
    cols = [_column(X + off * DN * direction, lam, modes, perm,
                    None if active is None else active[k], short) for k, off in enumerate(offsets)]
    mu = edge_mu(prob, gauge(X))
    e_star = float(np.max(np.abs([v - DN * math.exp(m * lam) for v, m in zip(mu, prob.modes) if m != REST])))
    return ReplayPath(np.linspace(9030.0, 18000.0, len(offsets)), np.column_stack(cols),
                      e_star if m_min is None else m_min)


def _confirm(kc, lam, path, rule=None):
    return confirm_by_class(path, N, "quadratic", lam, DN, [kc], rule or ClassConfirm(), conv_tol=CONV,
                            pair_states=ENDS.pair_states)


def test_a_switching_run_staying_on_the_class_of_its_complete_final_graph_is_confirmed(attracting):
    v = _confirm(attracting, LAM, _path(attracting, LAM))
    assert v.confirmed, v.reason
    ev = v.evidence
    assert v.class_id == attracting.seed.id and ev["certificate"]["status"] == "PROVED"
    assert ev["certificate"]["margins"]["sat_e_max_lower"] >= CONV and ev["attracting_holonomic"]
    assert max(ev["distance_on_path"]) <= 0.01 * DN and sorted(ev["relabelling"]) == list(range(N))
    assert attracting_alive([attracting], N, LAM, CONV) == [attracting]
    # the same states read as the complete graph's static layout (the mask dropped) confirm the same way: the
    # switching reader changes the layout, not the rule
    path = _path(attracting, LAM)
    M = len(PAIRS)
    static = ReplayPath(path.t, path.Z[:3 * N + M], path.m_min)
    assert confirm_by_class(static, N, "quadratic", LAM, DN, [attracting], ClassConfirm(), conv_tol=CONV).confirmed


def test_refused_on_a_saddle_and_past_the_class_end(attracting, saddle):
    v = _confirm(saddle, 0.32, _path(saddle, 0.32))
    assert not v.confirmed and "not attracting" in v.reason
    end = attracting.end
    assert 0.3154 < end < 0.3156
    v = _confirm(attracting, end + 1e-4, _path(attracting, end - 1e-6, m_min=2 * CONV))
    assert not v.confirmed


def test_refused_for_a_path_that_leaves_the_member_in_the_middle(attracting):
    # first and last sample as close as on a path that approaches: the old first-vs-last test passed it
    back = (0.002, 0.001, 0.004, 0.003, 0.0009)
    v = _confirm(attracting, LAM, _path(attracting, LAM, offsets=back))
    assert not v.confirmed and "moves away" in v.reason and "sample 2" in v.reason
    assert not _confirm(attracting, LAM, _path(attracting, LAM, offsets=(0.0005, 0.001, 0.002, 0.003, 0.004))).confirmed
    # holding still passes; grow_tol admits growth up to it above the nearest earlier sample, no more
    assert _confirm(attracting, LAM, _path(attracting, LAM, offsets=(0.002,) * 5)).confirmed
    assert _confirm(attracting, LAM, _path(attracting, LAM, offsets=back), ClassConfirm(grow_tol=0.004)).confirmed
    assert moving_away([3.0, 1.0, 2.0, 0.5], 0.0) == 2 and moving_away([3.0, 1.0, 2.0], 1.0) is None
    assert moving_away([3.0, 2.0, 1.0, 1.0], 0.0) is None
    # the distances of two class-confirmed witnesses of session 24's full run (Theorem 1, in mu): a wobble on the way
    # in (N = 4, 0.27339) is within the default grow_tol, a drift off the member (N = 5, 0.30776) is not
    tol = ClassConfirm().grow_tol * DN
    assert moving_away([1.23e-4, 1.04e-4, 1.43e-4, 1.27e-4, 1.12e-4], tol) is None
    assert moving_away([7.51e-3, 1.24e-3, 2.15e-3, 2.49e-3, 3.77e-3], tol) == 3


def test_refused_when_the_final_graph_is_not_the_class_graph_or_changes_on_the_path(attracting):
    M = len(PAIRS)
    missing = np.ones(M)
    missing[PAIRS.index((0, 1))] = 0.0        # run agents 0, 1 (class agents 2, 3: a rest edge) not joined
    v = _confirm(attracting, LAM, _path(attracting, LAM, active=[missing] * 5))
    assert not v.confirmed and "matches no known class" in v.reason
    # complete at the end, but a pair joined on the second half: not yet on its final graph there
    joined = [missing, missing, np.ones(M), np.ones(M), np.ones(M)]
    v = _confirm(attracting, LAM, _path(attracting, LAM, active=joined))
    assert not v.confirmed and "graph changes" in v.reason


def test_the_pair_state_reader_of_a_problem():
    assert pair_states_of(SimpleNamespace(end_states=ENDS)) == ENDS.pair_states
    assert pair_states_of(SimpleNamespace()) is complete_pair_states
    col = _column(X_352, LAM_352, MODES_352, active=np.r_[np.zeros(1), np.ones(len(PAIRS) - 1)])
    mu, frac, act = ENDS.pair_states(col, N, "quadratic", LAM_352, DN)
    assert act.tolist() == [False] + [True] * (len(PAIRS) - 1)
    assert frac[0] == 0.0 and mu[0] == pytest.approx(math.hypot(*(X_352[0] - X_352[1])))   # inactive: s = 1
    with pytest.raises(ValueError):
        ENDS.pair_states(col, N + 1, "quadratic", LAM_352, DN)


# ---- in the bisection: a switching problem's witness confirmed by the class of its final graph ----------------


def _Switching(path, **kw) -> OnClassProblem:
    return OnClassProblem(path, n=N, state_rows=3 * N + 2 * len(PAIRS), d_nom=DN, end_states=ENDS, **kw)


def test_the_bisection_confirms_a_switching_witness_by_its_final_graph_class(attracting):
    from proofs_numeric.searches.thresholds import decide, recheck_clear_end
    d = decide(_Switching(_path(attracting, LAM)), LAM, class_rule(4), np.random.default_rng(0), [], (), [attracting])
    assert d.hit and d.witness["confirmed_by"] == "class" and d.witness["class_id"] == attracting.seed.id
    assert d.n_targeted == 4
    d = recheck_clear_end(_Switching(_path(attracting, LAM), calls=1), LAM, class_rule(4), np.random.default_rng(0),
                          [attracting])
    assert d is not None and d.hit and d.n_uniform == 0
    # the same runs ending on a graph that is not the class's give no witness
    M = len(PAIRS)
    missing = np.ones(M)
    missing[PAIRS.index((0, 1))] = 0.0
    off = _Switching(_path(attracting, LAM, active=[missing] * 5))
    assert not decide(off, LAM, class_rule(4), np.random.default_rng(0), [], (), [attracting]).hit


def test_a_switching_problem_reads_its_replay_path_with_the_mask():
    from proofs_numeric.core.profiles import Horizon
    from proofs_numeric.searches.switching_problem import SwitchingProblem

    p = SwitchingProblem(4, "quadratic", Horizon(60.0, 121))
    assert isinstance(p.end_states, SwitchingEnds) and pair_states_of(p) == p.end_states.pair_states


def test_the_full_switching_profile_confirms_by_class_and_its_rule_says_how():
    from proofs_numeric.searches.switching_section import SWITCHING_PROFILES

    rule = SWITCHING_PROFILES["full"].rule
    assert rule.by_class is not None and rule.by_class.seeded and rule.by_class.recheck_starts
    text = rule.text()
    assert "a switching run: its final graph, the same at every path sample" in text
    assert "G(t0) is not connected is rejected" in text and "clear end is searched so again" in text
    # the recheck is described whenever it runs, also without the per-lambda seeded starts
    assert "searched so again with 128" in ClassConfirm(recheck=128).text()
    assert "searched so again" not in ClassConfirm().text()
    assert SWITCHING_PROFILES["quick"].rule.by_class is None


def test_the_lower_end_that_would_close_the_bracket_is_searched_near_a_confirmable_class(attracting):
    from proofs_numeric.searches.threshold_seeded import lift_lower_end
    rule = class_rule(4)                                   # rel_width 0.02
    hi = LAM / (1 - rule.rel_width)                   # the lower end that closes [., hi] is LAM
    d = lift_lower_end(_Switching(_path(attracting, LAM), calls=1), 0.30, hi, rule, np.random.default_rng(0),
                       [attracting])
    assert d is not None and d.hit and d.lam == pytest.approx(LAM, rel=1e-6) and d.lam < hi
    assert hi - d.lam <= rule.rel_width * hi and d.n_uniform == 0 and d.n_targeted == 4
    assert d.witness["confirmed_by"] == "class"
    # nothing to search: the lower end already there, no class known, no recheck budget, or the class not
    # confirmable at that lambda (its certified max|e*| below conv_tol near its end, 0.3153; past its end)
    prob = _Switching(_path(attracting, LAM), calls=1)
    assert lift_lower_end(prob, LAM + 1e-4, hi, rule, np.random.default_rng(0), [attracting]) is None
    assert lift_lower_end(prob, 0.30, hi, rule, np.random.default_rng(0), []) is None
    from proofs_numeric.searches.thresholds import DecisionRule
    assert lift_lower_end(prob, 0.30, hi, DecisionRule(targeted=None, undecided=rule.undecided,
                                                       by_class=ClassConfirm()), np.random.default_rng(0),
                          [attracting]) is None
    for lam in (0.3153, attracting.end + 1e-4):
        assert lift_lower_end(prob, 0.30, lam / (1 - rule.rel_width), rule, np.random.default_rng(0),
                              [attracting]) is None


def test_a_bisection_stopped_by_undecided_lambdas_below_its_clear_end_is_closed_by_a_hit_there(monkeypatch):
    """Uniform starts fail below 0.30, the lambdas in [0.30, 0.304) are undecided (held near a class's end),
    0.304 and above are clear: the bisection stops with the undecided lambdas between (too wide for 1 %); the
    search at hi (1 - 1 %) closes it when it hits (decide, the recheck, the final sample stubbed: the loop alone)."""
    from proofs_numeric.searches import threshold_bisection as th

    def decide(problem, lam, rule, rng, seeds, classes=(), known=None, ends_out=None):
        hit = lam < 0.30
        return th.Decision(lam, hit, 8, 8 if 0.30 <= lam < 0.304 else 0, 0, 0, 8, [0.5] * 3 if hit else None)

    lifted = []

    def lift(problem, lo, hi, rule, rng, known):
        lifted.append((lo, hi))
        lam = hi * (1 - rule.rel_width * (1 - 1e-6))
        return th.Decision(lam, True, 0, 0, 0, 4, 4, [0.5] * 3)

    monkeypatch.setattr(th, "decide", decide)
    monkeypatch.setattr(th, "recheck_clear_end", lambda *a: None)
    monkeypatch.setattr(th, "verify_above", lambda problem, hi, lam_hi, rule, rng, known: th.Decision(hi, False, 8, 0, 0, 0, 8))
    prob = SimpleNamespace(lambda_star=0.2, n=N, rule=TRAP)
    rule = th.DecisionRule(n_uniform=8, n_above=8, targeted=None, n_carried=0, rel_width=0.01)
    monkeypatch.setattr(th, "lift_lower_end", lambda *a: None)
    got = th.bisect_threshold(prob, 0.6, rule)
    assert got.status == "inconclusive" and "undecided lambdas" in got.reason and got.lo < 0.30 and got.hi >= 0.304
    monkeypatch.setattr(th, "lift_lower_end", lift)
    got = th.bisect_threshold(prob, 0.6, rule)
    assert got.status == "bracketed" and got.lo_source == "witness" and len(lifted) == 1
    assert got.lo == got.decisions[-1].lam and got.hi - got.lo <= 0.01 * got.hi and got.hi >= 0.304
