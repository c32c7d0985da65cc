"""The theorem-level sections of the report (reports.theory) from the synthetic ledger, whose theorem-level
keys were computed by the ledger's own producer (tests/data/make_synthetic_theory.py): the first-screen
table, findings by tier, proof trees, corrections, repairs, readings, implicit hypotheses, root causes,
missing keys said in the cell, and the consistency warning only for a planted defect."""
from __future__ import annotations

import copy
import json
import re
from html import escape

import pytest

from reports.content import build_report
from reports.html import render_html
from reports.latex import render_latex
from reports.ledger import parse_ledger
from reports.theory import MISSING
from tests.paths import SYNTHETIC_LEDGER as DATA


@pytest.fixture(scope="module")
def raw():
    return json.loads(DATA.read_text())


@pytest.fixture(scope="module")
def report(raw):
    return build_report(parse_ledger(raw, str(DATA)))


@pytest.fixture(scope="module")
def html(report):
    return render_html(report)


def _section(html: str, sid: str) -> str:
    start = html.index(f'<section id="{sid}"')
    return html[start:html.index("\n</section>\n\n", start)]


def test_fixture_has_the_theorem_level_keys(raw):
    for k in ("theorems", "tier_counts", "findings_by_tier", "readings", "implicit_hypotheses", "root_causes",
              "repairs"):
        assert raw[k], k
    assert all("claim_verdict" in c for c in raw["claims"])


def test_first_screen_rows_state_the_ledgers_verdicts(raw, report):
    rows = report.theory.rows
    thms = raw["theorems"]
    sims = [c for c in raw["claims"] if c["group"] == "simulation"]
    assert [r.id for r in rows] == [t["id"] for t in thms] + [c["id"] for c in sims]
    for row, t in zip(rows, thms):
        sv = t["statement_verdict"]
        assert row.verdict == sv["verdict"]
        assert [b.anchor for b in row.broken] == [f"step-{b.replace(':', '-').replace('.', '-').lower()}"
                                                   for b in sv["broken_steps"]]
        assert [r[0].text for r in row.repairs] == [r["repair"] for r in raw["repairs"] if r["theorem"] == t["id"]]
        assert [r[1] for r in row.repairs] == [r["verdict"] for r in raw["repairs"] if r["theorem"] == t["id"]]
        listed = [c for c in sv["per_claim"] if any(x["id"] == c for x in raw["claims"])]
        assert [link.text for link, _ in row.counts] == listed
    for row, c in zip(rows[len(thms):], sims):
        assert row.verdict == c["claim_verdict"]["verdict"] and row.tiers[0].text == c["claim_verdict"]["tier"]


def test_root_cause_is_the_failed_implicit_hypothesis_of_the_broken_step(raw, report):
    thm1 = report.theory.rows[0]
    step = next(s for s in raw["theorems"][0]["steps"] if f"theorem1:{s['step']}" in
                raw["theorems"][0]["statement_verdict"]["broken_steps"])
    imp = {h["id"]: h for h in raw["implicit_hypotheses"]}
    failing = [h for h in step["implicit"] if any(c["holds"] is False for c in imp[h]["checks"])]
    assert failing, "the fixture's broken step should rest on a failing implicit hypothesis"
    assert thm1.causes[0].text.startswith(f"{step['step']}: {failing[0]} fails: ")
    assert thm1.causes[0].anchor == f"implicit-{failing[0].replace('_', '-').lower()}"


def test_missing_keys_are_said_in_the_cell(raw):
    led = copy.deepcopy(raw)
    led.pop("repairs")
    led.pop("implicit_hypotheses")
    rep = build_report(parse_ledger(led, "x.json"))
    assert {"repairs", "implicit_hypotheses"} <= set(rep.theory.missing)
    assert all(MISSING in c.text for c in rep.theory.rows[0].causes)
    html = render_html(rep)
    assert "repairs: not in the ledger" in html and 'id="missing-sections"' in html
    assert 'id="count-warning"' not in html
    bare = copy.deepcopy(raw)
    for k in ("theorems", "tier_counts", "findings_by_tier", "readings", "implicit_hypotheses", "root_causes",
              "repairs"):
        bare.pop(k)
    html2 = render_html(build_report(parse_ledger(bare, "x.json")))
    assert "The ledger has no theorems section." in html2 and "The ledger has no readings." in html2
    assert 'data-kind="theorem"' not in html2 and 'data-kind="simulation"' in html2


def test_consistency_warning_only_for_a_planted_defect(raw, report):
    assert report.warnings == ()
    bad = copy.deepcopy(raw)
    bad["tier_counts"]["fatal"] += 1
    rep = build_report(parse_ledger(bad, "x.json"))
    assert len(rep.warnings) == 1 and "tier_counts" in rep.warnings[0]
    assert 'id="count-warning"' in render_html(rep)
    bad2 = copy.deepcopy(raw)
    cid = next(iter(bad2["theorems"][0]["statement_verdict"]["per_claim"]))
    bad2["theorems"][0]["statement_verdict"]["per_claim"][cid] = "PROVED"
    assert any(cid in w for w in build_report(parse_ledger(bad2, "x.json")).warnings)


def test_findings_html_ordered_by_tier_with_links(raw, html):
    sec = _section(html, "findings")
    tiers = re.findall(r'<ol class="findings" data-tier="([^"]+)" data-origin="paper">', sec)
    assert tiers == ["fatal", "proof gap", "slip"]
    for tier in tiers:
        for text in raw["findings_by_tier"][tier]:
            cid = text.split(" (")[0]
            assert f'<a href="#claim-{cid.replace("_", "-").replace(":", "-").lower()}">{cid}</a>' in sec


def test_theorem_sections_show_every_step_with_premises_verdict_and_witness(raw, html):
    sec = _section(html, "theorems")
    ids = set(re.findall(r'\bid="([^"]+)"', html))
    for t in raw["theorems"]:
        for st in t["steps"]:
            anchor = f"step-{t['id']}-{st['step'].replace('.', '-').lower()}"
            assert f'id="{anchor}"' in sec
            item = sec[sec.index(f'id="{anchor}"'):]
            item = item[:item.index("</li>")]
            assert f'sv-{st["verdict"]}' in item
            for cx in st["counterexamples"]:
                assert cx["claim_id"] in item
    for a in re.findall(r'href="#([^"]+)"', sec):
        assert a in ids, a


def test_corrections_typeset_printed_beside_derived(raw, report, html):
    corr = report.theory.corrections
    slips = [c["id"] for c in raw["claims"] if c["claim_verdict"]["tier"] == "slip" and c["id"].startswith("eq:")]
    assert [c.claim.text for c in corr] == slips
    k = corr[0]
    assert k.printed.latex and k.printed.mathml.startswith("<math")
    assert k.derived and k.derived[0][1] == "K_ij = ds/dd"
    sec = _section(html, "corrections")
    assert sec.count("<math") >= 2 and "\\frac" not in sec        # rendered, not raw LaTeX
    for r in raw["repairs"]:
        assert f'id="repair-{r["repair"].replace("_", "-").lower()}"' in sec and escape(r["change"]) in sec
    tex = render_latex(report)
    assert "\\fiteq{" + k.printed.latex + "}" in tex


def test_readings_implicit_and_root_causes(raw, html):
    sec = _section(html, "readings")
    for rd in raw["readings"]:
        for v in rd["claims"].values():
            for name, verdict in v["verdicts"].items():
                assert verdict in sec and escape(name) in sec
    imp = _section(html, "implicit")
    for h in raw["implicit_hypotheses"]:
        assert f'id="implicit-{h["id"].replace("_", "-").lower()}"' in imp
    assert imp.count('class="fails"') == sum(c["holds"] is False for h in raw["implicit_hypotheses"]
                                             for c in h["checks"])
    causes = _section(html, "root-causes")
    assert "402.608" in causes                 # the join potential jump, as the ledger states it
    assert "certified" in causes


def test_main_pdf_source_has_the_new_sections(report):
    tex = render_latex(report)
    for label in ("summary", "findings", "theorems", "corrections", "repairs", "readings", "implicit",
                  "root-causes", "all-claims"):
        assert f"\\label{{{label}}}" in tex


def test_every_slip_shows_its_corrected_form(raw, report, html):
    corr = report.theory.corrections
    assert corr
    sec = _section(html, "corrections")
    tex = render_latex(report)
    for c in corr:
        entries = [e for e in raw["equations"] if e["label"] == c.label and e["verdict"] == "not_equal"]
        assert entries, c.label
        assert c.corrected and all(f.latex and f.mathml.startswith("<math") for f in c.corrected)
        for f in c.corrected:
            assert f.latex in {e["corrected_latex"] for e in entries}   # the ledger's form, not re-typed
            assert f.mathml in sec
            assert all("\\fiteq{" + ln + "}" in tex for ln in f.lines) and "".join(f.lines).strip()


def test_a_slip_without_a_corrected_form_says_so(raw):
    planted = copy.deepcopy(raw)
    for e in planted["equations"]:
        e.pop("corrected_latex", None)
        e.pop("corrected_domain", None)
    rep = build_report(parse_ledger(planted, str(DATA)))
    forms = [f for c in rep.theory.corrections for f in c.corrected]
    assert forms and all(not f.latex and "no corrected form" in f.domain for f in forms)
    assert "no corrected form" in _section(render_html(rep), "corrections")


def test_step_lists_read_as_words_not_python():
    """A ledger sentence's list of step refs ("premise(s) invalid: ['theorem1:T1.2']") reads "T1.2" in the
    report (the fixture ledger has such premises)."""
    from reports.theory import _step_lists
    assert _step_lists("premise(s) invalid: ['theorem1:T1.3', 'lemma1:L1.1']") == "premise(s) invalid: T1.3, L1.1"
    assert _step_lists("edges [0, 1]") == "edges [0, 1]"
    rep = build_report(parse_ledger(json.loads(DATA.read_text()), "fixture.json"))
    statuses = [st.premise_status for t in rep.theory.theorems for st in t.steps]
    assert "premise(s) invalid: T1.2" in statuses and not any("['" in s for s in statuses)
