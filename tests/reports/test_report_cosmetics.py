"""Cosmetic leftovers of issue 27: equation references typeset like the rest, the phase diagram's legend in
mathtext, and the proposals' tiers not said in the words the ledger uses for the paper."""
import re
from typing import ClassVar

from reports.notation import refs_html
from reports.theory import PROPOSAL_TIER_WORDS, _tier_items
from reports.truth import phase_data, phase_legend


def test_a_reference_typesets_its_symbols_and_keeps_its_labels():
    got = str(refs_html("eq. after (term_1): K_ij with the exponent of eq. (sij)"))
    assert got == "eq. after (term_1): <i>K</i><sub>ij</sub> with the exponent of eq. (sij)"
    assert str(refs_html("eq. (beta)")) == "eq. (beta)"          # a label, not the letter beta
    assert str(refs_html("eq. (E_i) with K_ij < 1")) == "eq. (E_i) with <i>K</i><sub>ij</sub> &lt; 1"


def test_the_erratum_headings_carry_no_ascii_symbol(synthetic_report):
    html = synthetic_report.html.read_text()
    heads = re.findall(r'<li class="erratum-entry".*?<strong>(.*?)</strong>', html, re.DOTALL)
    assert heads and any("<i>K</i><sub>ij</sub>" in h for h in heads)
    assert not any("K_ij" in h for h in heads)


def test_the_phase_legend_is_mathtext():
    class L:
        theory: ClassVar[dict] = {"thresholds": [
            {"claim": "repair_thm1_feasible", "graph": "complete", "n": n, "field": "quadratic",
             "potential": "quadratic", "lambda_star": 0.1 * n, "lambda_c_lo": 0.2 * n, "lambda_c_hi": 0.21 * n}
            for n in (4, 5)]}
    legends = [phase_legend(lab) for lab, *_ in phase_data(L)]
    assert len(legends) == 3 and not any("lambda" in g.replace("\\lambda", "") for g in legends)
    assert legends[0] == r"$\lambda^*$ (feasibility)"
    assert legends[1].startswith(r"$\lambda_c$, lower end (")


def test_the_proposals_tiers_are_not_called_fatal():
    got = dict(_tier_items({"fatal": 3, "proof gap": 1, "none": 20}, PROPOSAL_TIER_WORDS))
    assert got == {"refuted by a witness": 3, "resting on an unproved step": 1, "no finding": 20}
    assert dict(_tier_items({"fatal": 3})) == {"fatal": 3}        # the paper's claims keep the ledger's word
