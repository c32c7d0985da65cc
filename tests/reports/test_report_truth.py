"""'What is true, first' (issue 27 item 6): the bottom line, and the optional ``thresholds`` and
``trapping_classes`` sections rendered from a small fixture ledger and skipped when absent."""
from __future__ import annotations

import copy
import json
import re

import pytest

from reports.content import build_report
from reports.html import render_html
from reports.latex import render_latex
from reports.ledger import parse_ledger
from tests.paths import SYNTHETIC_LEDGER as DATA

THRESHOLDS = [
    {"claim": "thm1_convergence", "graph": "complete", "n": 4, "field": "quadratic", "potential": "quadratic",
     "lambda_star": 0.1733, "lambda_c_lo": 0.17, "lambda_c_hi": 0.19, "simulations": 40, "failure_bound": 0.072,
     "confidence": 0.95, "sampling": "uniform initial states", "rule": "drift rule"},
    {"claim": "thm1_convergence", "graph": "complete", "n": 5, "field": "quadratic", "potential": "quadratic",
     "lambda_star": 0.2406, "lambda_c_lo": 0.23, "lambda_c_hi": 0.26, "simulations": 40, "failure_bound": 0.072,
     "confidence": 0.95, "sampling": "uniform initial states", "rule": "drift rule"},
]
TRAPS = [{"id": "square-diagonals", "description": "square with both diagonals saturated", "n": 4,
          "field": "quadratic", "potential": "quadratic", "active_bounds": ["upper", "lower"], "ratios": [1.414],
          "lambda_vanish": 0.1733, "witnesses": [{"seed": 1}, {"seed": 2}], "certificate": {"status": "PROVED"}}]


@pytest.fixture(scope="module")
def raw():
    return json.loads(DATA.read_text())


def _with(raw, **keys):
    led = copy.deepcopy(raw)
    led.update(keys)
    return build_report(parse_ledger(led, "fixture.json"))


def _section(html: str, sid: str) -> str:
    m = re.search(rf'<section id="{sid}".*?</section>', html, re.DOTALL)
    return m.group(0) if m else ""


def test_sections_are_rendered_when_present(raw):
    rep = _with(raw, thresholds=THRESHOLDS, trapping_classes=TRAPS)
    html = render_html(rep)
    th = _section(html, "thresholds")
    assert th and th.count('<tr data-n=') == 2
    assert "[0.17, 0.19]" in th and "0.1733" in th and "0.072 at confidence 0.95" in th
    tr = _section(html, "trapping-classes")
    assert 'data-id="square-diagonals"' in tr and ">2<" in tr and "PROVED" in tr
    tex = render_latex(rep)
    assert "square with both diagonals saturated" in tex and "0.17, 0.19" in tex and "Trapping classes" in tex


def test_sections_are_skipped_when_absent(raw):
    raw = {k: v for k, v in raw.items() if k not in ("thresholds", "trapping_classes")}
    rep = _with(raw)
    assert rep.thresholds is None and rep.trapping is None
    html = render_html(rep)
    assert 'id="thresholds"' not in html and 'id="trapping-classes"' not in html


def test_a_malformed_row_is_an_input_error(raw):
    from flexflock_base.errors import InputError
    bad = copy.deepcopy(raw)
    bad["thresholds"] = ["not an object"]
    with pytest.raises(InputError, match=r"thresholds\[0\]"):
        parse_ledger(bad, "fixture.json")


def test_bottom_line_says_what_is_false_from_the_theorems(raw):
    rep = _with(raw)
    false = [t["location"].split(" (")[0] for t in raw["theorems"] if t["statement_verdict"]["verdict"] == "FALSIFIED"]
    bl = rep.bottom_line
    assert all(name in bl.false for name in false)
    n_paper = sum(1 for c in rep.claims if not c.id.startswith("repair_") and "~" not in c.id and c.group != "extra")
    assert f"of the paper's {n_paper} claims are proved" in bl.holds
    assert 'id="bottom-line"' in render_html(rep)


def test_bottom_line_says_what_the_settled_thresholds_support(raw):
    rows = copy.deepcopy(THRESHOLDS)
    rows[1]["status"] = "inconclusive"      # an unsettled bracket is not stated as what holds
    holds = _with(raw, thresholds=rows).bottom_line.holds
    assert "Theorem 1 repaired (complete graphs): N = 4 for λ ≥ 0.19 (failure probability ≤ 0.072)" in holds and "N = 5" not in holds
    assert "not a proof" in holds
    assert "sampled start" not in _with(raw).bottom_line.holds


def test_bottom_line_says_which_thresholds_are_in_the_full_profile_only(raw):
    elsewhere = [{"claim": "repair_thm2_rational_feasible", "n": 5, "field": "quadratic", "profile": "full",
                  "command": "flexflock thresholds --profile full"},
                 {"claim": "repair_thm2_rational_feasible", "n": 6, "field": "quadratic", "profile": "full",
                  "command": "flexflock thresholds --profile full"}]
    holds = _with(raw, thresholds=THRESHOLDS, thresholds_full_only=elsewhere).bottom_line.holds
    assert ("Thresholds of the full profile only (flexflock thresholds --profile full): Theorem 2, quadratic field: "
            "N = 5, 6.") in holds
    assert "full profile only" not in _with(raw, thresholds=THRESHOLDS).bottom_line.holds


def test_phase_diagram_is_drawn_from_the_thresholds(raw, tmp_path):
    from reports.render import RenderOptions, render_report
    led = copy.deepcopy(raw)
    led["thresholds"] = THRESHOLDS
    led.pop("artifacts", None)
    p = tmp_path / "ledger.json"
    p.write_text(json.dumps(led))
    res = render_report(p, tmp_path / "out", RenderOptions(pdf=False, claim_figures=False, paper_figures=False))
    html = res.html.read_text()
    assert 'id="fig-phase-diagram"' in _section(html, "thresholds") and "<svg" in _section(html, "thresholds")
    assert (tmp_path / "out" / "figures" / "phase-diagram.pdf").exists()


LONG_TRAP = {"id": "trap-N4-quadratic-x", "n": 4, "field": ["quadratic"], "potential": "quadratic",
             "description": "N = 4, quadratic potential: 3 edge(s) with s at e^lambda (e > 0), 3 at e^-lambda (e < 0), "
                            "0 at rest; the longest edges at the upper bound, the shortest at the lower; an equilateral "
                            "triangle with its centre (spokes at the lower bound, sides at the upper; closed form from "
                            "the force balance at a vertex e_spoke + sqrt3 e_side = 0); critical point of the saturated "
                            "edges' potential with D* frozen at its bounds; exists for lambda up to 0.274653",
             "active_bounds": {"counts": {"upper": 3, "lower": 3, "rest": 0}},
             "lambda_vanish": {"lambda_vanish_lo": 0.2746530701, "lambda_vanish_hi": 0.2746530713,
                               "reason": "e of edge (0, 1) at the lower bound reaches 0"},
             "ratios": [1, 1, 1, 1.732, 1.732, 1.732], "witnesses": [{}], "certificate": {"status": "PROVED"}}


def test_trapping_class_is_a_short_phrase_with_the_whole_in_the_appendix(raw):
    """A class's row names it in a phrase built from its fields (shape, edges at each bound, where it ends);
    the ledger's whole description is in the appendix, linked from the row (issue 27 item 7)."""
    rep = _with(raw, trapping_classes=[LONG_TRAP] + TRAPS)
    long, short = rep.trapping
    assert long.phrase == ("equilateral triangle with its centre: 3 edges at e^\u03bb, 3 at e^-\u03bb; "
                           "ends at \u03bb = 0.27465")
    assert long.shortened and not short.shortened and short.phrase == short.description
    html = render_html(rep)
    tr = _section(html, "trapping-classes")
    assert "force balance" not in tr and f'href="#{long.anchor}">(whole description)' in tr
    assert "<i>e</i><sup>\u2212\u03bb</sup>" in tr
    whole = _section(html, "trapping-descriptions")
    assert f'id="{long.anchor}"' in whole and "force balance at a vertex" in whole
    tex, app = render_latex(rep), render_latex(rep, document="appendix")
    main = tex[tex.index(r"\section{Trapping classes}"):]
    assert "force balance" not in main and r"3 at $e^{-\lambda}$" in main and "whole descriptions" in main
    assert main.count("; bounds: ") == 1          # only the class whose phrase does not name its bounds
    assert "force balance at a vertex" in app and rf"\label{{{long.anchor}}}" in app


def test_real_trapping_phrases_are_short():
    from tests.reports.test_report_carrier import _real
    rep = _real()
    if rep.trapping is None:
        pytest.skip("the real ledger has no trapping_classes")
    from reports.truth import TRAP_PHRASE
    assert [t.id for t in rep.trapping if len(t.phrase) > TRAP_PHRASE.max_chars] == []
    assert all(t.phrase and not t.phrase.endswith(("...", "\u2026")) for t in rep.trapping)
