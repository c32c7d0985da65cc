"""The mended readings ``label~r`` of the printed slips (analysis.printed), which the erratum shows as the one
corrected form of each: each is proved equal to the derivation by the structural prover for an arbitrary graph,
written in the paper's notation, and about as short as the printed form; a planted wrong mend is not proved."""
from __future__ import annotations

import html
import re

import pytest
import sympy as sp

from analysis.model import build_model
from analysis.printed import EQUATIONS, PrintedEquation
from analysis.structural import prove_link
from analysis.terms import PerAgent, PerPair
from reports.erratum import ERRATUM_RULE
from reports.math import latex_mathml

BY_LABEL = {e.label: e for e in EQUATIONS}
#: the slip -> its mended reading (the corrected forms this session added; the older ones are tested elsewhere)
MENDED = {"K_ij": "K_ij~sign", "beta": "beta~atan2", "state_z_dot": "state_z_dot~chain_rule",
          "term_1": "term_1~agent_sum", "term_2": "term_2~K_is_ds_dd"}
#: the rendered corrected form may exceed the printed one by this factor (an atan2 or a ds/dd is a few
#: characters longer than what it mends)
LENGTH_FACTOR = 1.15


def _conv(eq: PrintedEquation) -> str:
    return "ordered" if eq.uses_convention else "n/a"      # the edge sums the paper's definitions fix


def _links(eq):
    return list(zip(eq.sides, eq.sides[1:]))


def _shown_chars(latex: str) -> int:
    """Characters of the rendered formula (MathML text, as the browser test counts them)."""
    return len(re.sub(r"\s+", "", html.unescape(re.sub(r"<[^>]*>", "", latex_mathml(latex)))))


@pytest.fixture(scope="module")
def model():
    return build_model("cubic", "asp", "quadratic")     # Theorem 1's potential: the scope the erratum uses


@pytest.mark.parametrize("slip,reading", sorted(MENDED.items()))
def test_each_mended_reading_is_proved_for_every_graph(slip, reading, model):
    eq = BY_LABEL[reading]
    for (n0, a), (n1, b) in _links(eq):
        res = prove_link(a, b, model, _conv(eq))
        assert res.proved, (reading, n0, n1, res.reason)
        assert res.method.startswith(ERRATUM_RULE.structural_prefix) and "arbitrary graph" in res.method


@pytest.mark.parametrize("slip", sorted(MENDED))
def test_the_printed_form_it_mends_is_not_proved(slip, model):
    eq = BY_LABEL[slip]
    assert not all(prove_link(a, b, model, _conv(eq)).proved for (_, a), (_, b) in _links(eq)), slip


@pytest.mark.parametrize("slip,reading", sorted(MENDED.items()))
def test_the_mended_form_is_short_and_in_the_papers_notation(slip, reading):
    printed, mended = BY_LABEL[slip].latex, BY_LABEL[reading].latex
    assert len(mended) <= ERRATUM_RULE.max_latex_chars
    assert _shown_chars(mended) <= min(ERRATUM_RULE.max_shown_chars, LENGTH_FACTOR * _shown_chars(printed))
    # coordinates only where the printed form itself is written in them (beta)
    coords = [f for f in ERRATUM_RULE.foreign if f in mended]
    assert not coords or all(f in printed for f in coords), coords
    assert "=" in mended                      # it states what it corrects: the left-hand side is kept


def _planted(eq: PrintedEquation, sides) -> PrintedEquation:
    return PrintedEquation(eq.label + "~planted", eq.ref, eq.latex, sides, eq.potentials, eq.uses_convention)


def test_planted_wrong_mends_are_not_proved(model):
    """Mends that look right but are not: the prover must refuse them (it is not a rubber stamp)."""
    z = BY_LABEL["state_z_dot~chain_rule"]
    flipped = PerAgent(lambda inst, i: (sp.sin(inst.th[i]) * inst.omega[i], sp.cos(inst.th[i]) * inst.omega[i]))
    wrong_z = _planted(z, (z.sides[0], ("sign flipped", flipped)))

    def swapped(inst, i, j):
        a = sp.atan2(inst.X[j][0] - inst.X[i][0], inst.X[j][1] - inst.X[i][1])
        return sp.cos(a), sp.sin(a)

    b = BY_LABEL["beta~atan2"]
    wrong_b = _planted(b, (b.sides[0], ("atan2 with swapped arguments", PerPair(swapped))))
    t1 = BY_LABEL["term_1~agent_sum"]
    wrong_t1 = _planted(t1, (t1.sides[0], ("agent sum halved", t1.sides[1][1] * sp.Rational(1, 2))))
    for eq in (wrong_z, wrong_b, wrong_t1):
        (_, a), (_, bb) = eq.sides
        assert not prove_link(a, bb, model, _conv(eq)).proved, eq.label
