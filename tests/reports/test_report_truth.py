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
    m = re.search(rf'<section id="{sid}".*?</section>', html, re.S)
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
