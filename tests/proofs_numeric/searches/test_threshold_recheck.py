"""The clear end searched again (issue 22): how many starts it takes, that the rule's text says exactly what runs,
and how the bisection goes on after a hit there. Planted problems and stubbed steps: no simulation."""
from __future__ import annotations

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
    said = "its clear end is searched again with" in text
    assert said == (ran is not None)
    if ran is not None:
        assert f"searched again with {ran.n_targeted} starts" in text and "up to 7 of their candidates" in text
    assert ("at a lambda still without a hit" in text) == (seeded > 0)
    if seeded:
        assert f"{seeded} starts near each certified attracting class" in text
    assert "d_nom of a certified (arb) attracting member" in text    # the confirmation itself, in every case
    assert "searched again" not in DecisionRule(undecided=UndecidedRule()).text()
