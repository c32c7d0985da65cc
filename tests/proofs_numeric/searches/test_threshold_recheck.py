"""The clear end searched again (issue 22): how many starts it takes, that the rule's text says exactly what runs,
and how the bisection goes on after a hit there. Planted problems and stubbed steps: no simulation."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from proofs_numeric.searches.class_confirm import ClassConfirm
from proofs_numeric.searches.thresholds import DecisionRule, recheck_clear_end
from proofs_numeric.searches.undecided import UndecidedRule
from tests.proofs_numeric.searches.test_class_confirm import _OnClass, _path, attracting  # noqa: F401 (fixture)

LAM = 0.3140


def _rule(**by_class) -> DecisionRule:
    return DecisionRule(n_uniform=8, n_above=8, max_replays=2, targeted=None, n_carried=0, undecided=UndecidedRule(),
                        by_class=ClassConfirm(**by_class))


@pytest.mark.parametrize(("seeded", "recheck", "starts"), [(0, 0, 0), (3, 0, 3), (0, 4, 4), (3, 5, 5)])
def test_the_recheck_takes_recheck_starts_per_class(attracting, seeded, recheck, starts):  # noqa: F811
    """``recheck`` starts, else ``seeded``'s; none at all when both are 0 (then nothing is searched again)."""
    bc = ClassConfirm(seeded=seeded, recheck=recheck)
    assert bc.recheck_starts == starts
    prob = _OnClass(_path(attracting, LAM), calls=1)     # every start from here on ends on the class
    d = recheck_clear_end(prob, LAM, _rule(seeded=seeded, recheck=recheck), np.random.default_rng(0), [attracting])
    if starts == 0:
        assert d is None
    else:
        assert d is not None and d.hit and d.n_targeted == starts and d.n_uniform == 0


@pytest.mark.parametrize(("seeded", "recheck"), [(0, 0), (3, 0), (0, 4), (3, 5)])
def test_the_rule_text_says_exactly_which_class_seeded_searches_run(attracting, seeded, recheck):  # noqa: F811
    """The recheck runs whenever ``recheck_starts`` > 0, also with ``seeded`` 0 (the text used to mention it only
    when ``seeded`` > 0); the per-lambda search runs only with ``seeded`` > 0."""
    rule = _rule(seeded=seeded, recheck=recheck, recheck_replays=7)
    text = rule.text()
    ran = recheck_clear_end(_OnClass(_path(attracting, LAM), calls=1), LAM, rule, np.random.default_rng(0),
                            [attracting])
    said = "its clear end is searched so again with" in text
    assert said == (ran is not None)
    if ran is not None:
        assert f"searched so again with {ran.n_targeted} starts per class, up to 7 of their candidates" in text
        assert "the search climbs on from it" in text
    assert ("at a lambda still without a hit" in text) == (seeded > 0)
    if seeded:
        assert f"{seeded} starts near each such class" in text and "up to 2 of their candidates" in text
    assert "certified (arb) attracting member" in text    # the confirmation itself, in every case
    assert "searched so again" not in DecisionRule(undecided=UndecidedRule()).text()


def _stubbed_loop(monkeypatch, *, uniform_below=0.30, class_below=0.35):
    """The bisection with its steps stubbed (no simulation): the uniform starts fail below ``uniform_below``, the
    class-seeded search below ``class_below`` once the class is known (by the time of the first recheck)."""
    from proofs_numeric.searches import threshold_bisection as th
    calls = {"decided": [], "rechecked": [], "events": []}

    def decide(problem, lam, rule, rng, seeds, classes=(), known=None, ends_out=None):
        calls["decided"].append(lam)
        calls["events"].append(("decide", lam, [list(x) for x in seeds]))
        hit = lam < uniform_below or (bool(calls["rechecked"]) and lam < class_below)
        return th.Decision(lam, hit, 8, 0, 0, 0, 8, [0.5] * 3 if hit else None)

    def recheck(problem, hi, rule, rng, known):
        calls["rechecked"].append(hi)
        hit = hi < class_below
        calls["events"].append(("recheck", hi, hit))
        return th.Decision(hi, hit, 0, 0, 0, 4, 5, [0.25] * 3 if hit else None, {"status": "trapped"} if hit else None)

    monkeypatch.setattr(th, "decide", decide)
    monkeypatch.setattr(th, "recheck_clear_end", recheck)
    monkeypatch.setattr(th, "verify_above", lambda problem, hi, lam_hi, rule, rng, known: th.Decision(hi, False, 8, 0, 0, 0, 8))
    from types import SimpleNamespace

    from proofs_numeric.core.rules import TRAP
    prob = SimpleNamespace(lambda_star=0.2, n=5, rule=TRAP)
    rule = th.DecisionRule(n_uniform=8, n_above=8, targeted=None, n_carried=0, rel_width=0.01)
    return th.bisect_threshold(prob, 0.6, rule), calls


def test_each_lambda_is_one_step_with_the_clear_ends_second_search_folded_in(monkeypatch):
    """The second search at a clear end used to be appended as a step of its own: that lambda was in ``steps``
    twice (first cleared, then hit, or cleared again). Now it is folded into the clear end's step."""
    got, calls = _stubbed_loop(monkeypatch)
    lams = [d.lam for d in got.decisions]
    assert len(lams) == len(set(lams)), lams
    by_lam = {d.lam: d for d in got.decisions}
    assert set(calls["rechecked"]) <= set(lams) and len(calls["rechecked"]) > 1
    for lam in calls["rechecked"]:
        d = by_lam[lam]
        assert d.recheck == {"starts": 4, "simulations": 5, "hit": lam < 0.35}
        assert d.hit == (lam < 0.35) and d.n_uniform == 8 and d.n_targeted == 4 and d.simulations == 8 + 5
        assert (d.witness_u == [0.25] * 3) == d.hit
    assert all(d.recheck is None for d in got.decisions if d.lam not in calls["rechecked"])
    # nothing lost: the cost is every step's plus the final sample's
    assert got.simulations == 8 * len(calls["decided"]) + 5 * len(calls["rechecked"]) + 8
    assert got.hi_decision is not None and got.hi_decision.lam == got.hi and got.lo < 0.35 <= got.hi
    from flexflock_base.errors import InvalidArgument
    with pytest.raises(InvalidArgument, match="folded into a step at"):
        got.decisions[0].rechecked(replace(got.decisions[0], lam=got.decisions[0].lam + 0.1))
    with pytest.raises(InvalidArgument, match="hit True"):
        next(d for d in got.decisions if d.hit).rechecked(next(d for d in got.decisions if d.hit))


def test_after_a_hit_at_the_clear_end_the_search_climbs_on_from_it(monkeypatch):
    """After the second search hits at the clear end h, the next lambda decided is one bracket width above h (no
    longer the midpoint towards the far upper end: at N = 7 quadratic, six clear steps between 1.2 and 0.4775), the
    hit's witness is among the points carried to it, and the clear end the search finally stops at was searched
    again too (and missed)."""
    # as at N = 7 quadratic: the clear end the second search hits at is the first lambda the bisection cleared, so
    # the next cleared lambda above it is the upper end; the class holds runs a little further up
    got, calls = _stubbed_loop(monkeypatch, uniform_below=0.3185, class_below=0.325)
    ev = calls["events"]
    hits = [k for k, e in enumerate(ev) if e[0] == "recheck" and e[2]]
    assert hits, ev
    for k in hits:
        h = ev[k][1]
        nxt = ev[k + 1]
        assert nxt[0] == "decide" and h < nxt[1] <= h * 1.01 + 1e-12, (h, nxt[1])   # or the midpoint, if nearer
        assert [0.25] * 3 in nxt[2]                      # the second search's witness, carried
    assert ev[-1][0] == "recheck" and ev[-1][1] == got.hi and not ev[-1][2]
    assert got.status == "bracketed" and got.lo < 0.325 <= got.hi and got.hi - got.lo <= 0.01 * got.hi
    # the climb costs fewer steps than bisecting from the upper end after the hit (17 here)
    assert len(calls["decided"]) <= 13, calls["decided"]



def test_a_witness_is_carried_to_the_next_lambda_also_without_a_targeted_search(monkeypatch):
    """Each hit's witness is among the trapped points of lower lambda run again at the next lambda; without a
    targeted search the trimming of the seeds used to drop them all at every hit."""
    got, calls = _stubbed_loop(monkeypatch)
    ev = [e for e in calls["events"] if e[0] == "decide"]
    hit_at = {d.lam for d in got.decisions if d.hit and d.witness_u == [0.5] * 3}
    after = [ev[k + 1] for k, e in enumerate(ev[:-1]) if e[1] in hit_at]
    assert after and all([0.5] * 3 in e[2] for e in after)
