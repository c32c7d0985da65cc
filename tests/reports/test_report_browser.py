"""The HTML report opened in the system's headless Chromium through Playwright (reports.browser).

Checks: no console errors, no failed or remote requests, every figure and formula has non-zero size, every
link resolves inside the page, unique ids, the first-screen theorem table's verdicts equal the ledger's
``theorems`` statement verdicts, the claim counts equal the ledger's claim-level verdicts, long formulas
scroll inside their box, and a phone-sized viewport has no horizontal overflow. The fixture's screenshots
are test artefacts under the test's temporary folder (reports/out holds the real report's)."""
from __future__ import annotations

import copy
import json

import pytest

pytest.importorskip("playwright.sync_api", reason="playwright not installed (pip install playwright)")

from reports.browser import PHONE, BrowserOptions, chromium_path, inspect_page, inspect_pages
from reports.render import RenderOptions, render_report
from tests.paths import SYNTHETIC_LEDGER as DATA

pytestmark = pytest.mark.skipif(chromium_path() is None, reason="chromium not installed (apt-get install chromium)")


def _fold(verdicts) -> str:
    """Claim-level fold, written out here on purpose (the test must not trust reports.ledger.fold_results)."""
    vs = list(verdicts)
    if not vs or "INCONCLUSIVE" in vs and "FALSIFIED" not in vs:
        return "INCONCLUSIVE"
    if "FALSIFIED" in vs:
        return "FALSIFIED"
    return "PROVED" if all(v == "PROVED" for v in vs) else "SUPPORTED"


def _claim_verdict(c: dict) -> str:
    """The ledger's claim-level verdict; the fold of the results for a ledger that records none."""
    return (c.get("claim_verdict") or {}).get("verdict") or _fold(r["verdict"] for r in c["results"])


@pytest.fixture(scope="module")
def html(synthetic_report):
    return synthetic_report.html  # rendered once per run (tests/reports/conftest.py)


@pytest.fixture(scope="module")
def views(html):
    """The fixture report at desktop and at phone width, each with its screenshot (test artefacts), in one
    browser (the page checks run before the screenshot, so they are those of a view without one)."""
    shots = html.parent / "fixture-screenshot.png", html.parent / "fixture-screenshot-phone.png"
    reps = inspect_pages(html, [(shots[0], BrowserOptions()), (shots[1], PHONE)])
    print(f"\nfixture screenshots (test artefacts): {shots[0]}, {shots[1]}")
    return reps


@pytest.fixture(scope="module")
def desktop(views):
    return views[0]


@pytest.fixture(scope="module")
def phone(views):
    return views[1]


def test_loads_without_console_errors_or_failed_requests(desktop, html):
    assert desktop.console_errors == ()
    assert desktop.failed_requests == ()
    assert list(desktop.requests) == [html.resolve().as_uri()]   # the document itself, nothing else
    assert desktop.checks["external"] == []


def test_every_graphic_and_formula_has_size(desktop):
    g = desktop.checks["graphics"]
    assert g, "no figures on the page"
    assert all(x["w"] > 0 and x["h"] > 0 for x in g), [x for x in g if not (x["w"] > 0 and x["h"] > 0)]
    m = desktop.checks["maths"]
    assert m and all(x["w"] > 0 and x["h"] > 0 for x in m)


def test_every_link_resolves(desktop):
    assert desktop.checks["links"]
    assert desktop.checks["broken_links"] == []
    assert desktop.checks["duplicate_ids"] == []
    rows = desktop.checks["rows"]
    assert len(rows) == 7 and all(r["href"] and r["target"] for r in rows), rows
    for s in ("summary", "findings", "theorems", "corrections", "readings", "implicit", "root-causes", "all-claims",
              "figures", "witnesses", "equations", "ledger", "claims", "derivations", "manifest"):
        assert s in desktop.checks["sections"]


def test_first_screen_table_counts_equal_the_ledger(desktop):
    raw = json.loads(DATA.read_text())
    paper = [c for c in raw["claims"] if c["group"] != "extra"]
    expect = {k: 0 for k in ("PROVED", "SUPPORTED", "FALSIFIED", "INCONCLUSIVE")}
    for c in paper:
        expect[_claim_verdict(c)] += 1
    assert desktop.checks["claim_counts"] == expect
    rows = desktop.checks["claim_rows"]
    assert sorted(r["claim"] for r in rows) == sorted(c["id"] for c in raw["claims"])
    by_id = {c["id"]: _claim_verdict(c) for c in raw["claims"]}
    assert all(r["verdict"] == r["shown"] == by_id[r["claim"]] for r in rows), rows
    shown = {k: sum(r["shown"] == k and not r["extra"] for r in rows) for k in expect}
    assert shown == expect
    assert desktop.checks["warning"] is False


def test_first_screen_theorem_table_states_the_ledgers_theorem_verdicts(desktop):
    """One row per theorem / lemma (its statement verdict, from the ledger's ``theorems``) and per simulation
    claim (its claim verdict), shown on the first screen, each linked to its details."""
    raw = json.loads(DATA.read_text())
    rows = desktop.checks["theorem_rows"]
    thm = [r for r in rows if r["kind"] == "theorem"]
    assert [(r["id"], r["verdict"], r["shown"]) for r in thm] == [
        (t["id"], t["statement_verdict"]["verdict"], t["statement_verdict"]["verdict"]) for t in raw["theorems"]]
    sims = {c["id"]: c["claim_verdict"]["verdict"] for c in raw["claims"] if c["group"] == "simulation"}
    assert {r["id"]: r["shown"] for r in rows if r["kind"] == "simulation"} == sims
    assert all(r["detail"] and r["detail"].startswith("#") for r in rows)
    assert desktop.checks["theorem_table_top"] < 900            # starts on the first screen of 1280 x 900
    assert desktop.checks["theorem_table_bottom"] < 900 * 1.5


def test_planted_count_defect_shows_the_warning(tmp_path):
    """The consistency warning appears for a real defect (and only then, see the test above)."""
    bad = copy.deepcopy(json.loads(DATA.read_text()))
    bad["summary"]["PROVED"] += 3
    bad.pop("artifacts")
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(bad))
    res = render_report(p, tmp_path / "out", RenderOptions(pdf=False, claim_figures=False, paper_figures=False))
    assert inspect_page(res.html).checks["warning"] is True


def test_long_formulas_scroll_inside_their_box(phone):
    boxes = phone.checks["mathboxes"]
    assert boxes and all(b["overflow"] in ("auto", "scroll") for b in boxes)
    assert any(b["scroll"] > b["client"] for b in boxes)     # at phone width some formula is wider: it scrolls


def test_phone_viewport_has_no_horizontal_overflow(phone):
    assert phone.console_errors == ()
    # measured against the requested width: a mobile layout viewport grows to fit overflowing content
    assert phone.checks["scroll_width"] <= PHONE.width, phone.checks["scroll_width"]
    assert phone.checks["body_scroll_width"] <= PHONE.width
    assert phone.screenshot.read_bytes().startswith(b"\x89PNG")


def test_overflow_and_console_checks_can_fail(tmp_path):
    """The detectors find planted defects: a too-wide block, a console error, a dangling link, an empty image."""
    page = tmp_path / "planted.html"
    page.write_text('<!DOCTYPE html><html><head><meta name="viewport" content="width=device-width"></head><body>'
                    '<div style="width:900px">wide</div><a href="#nowhere">x</a><svg width="0" height="0"></svg>'
                    '<script>console.error("planted")</script></body></html>')
    rep = inspect_page(page, None, PHONE)
    # a mobile viewport widens its layout to the content, so overflow is measured against the requested width
    assert rep.checks["scroll_width"] > PHONE.width
    assert rep.console_errors == ("planted",)
    assert rep.checks["broken_links"] == ["#nowhere"]
    assert any(g["w"] == 0 for g in rep.checks["graphics"])


@pytest.mark.slow
def test_report_cli_screenshots_are_taken_beside_the_pdfs(tmp_path):
    """``flexflock report --screenshots``: both PNGs are written with the rest (taken while pdflatex runs), listed
    on stdout, and nothing of the staging folder is left behind."""
    import subprocess
    import sys
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "flexflock", "report", str(DATA), "--out", str(out), "--screenshots",
                           "--no-paper-figures", "--no-claim-figures"], check=False, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode in (0, 1), proc.stderr[-2000:]   # 1: LaTeX problems only (the fixture is synthetic)
    listed = proc.stdout.split()
    for name in ("screenshot.png", "screenshot-phone.png", "screenshot-erratum.png"):
        png = out / name
        assert str(png) in listed
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in out.iterdir() if p.name.startswith(".report-")]


def _with_proposals(raw: dict) -> dict:
    """The fixture plus a repaired statement and a re-reading of a printed equation (toolkit proposals)."""
    led = copy.deepcopy(raw)
    base = next(c for c in led["claims"] if c["group"] == "theorem1")
    eq = next(c for c in led["claims"] if c["group"] == "equations")
    for cid, src, verdict in (("repair_thm1_planted", base, "SUPPORTED"), (eq["id"] + "~planted", eq, "PROVED")):
        c = copy.deepcopy(src)
        c["id"] = cid
        for r in c["results"]:
            r["verdict"] = verdict
            for v in r["verdicts"]:
                v["claim_id"], v["kind"] = cid, verdict
        c["claim_verdict"] = {**c.get("claim_verdict", {}), "verdict": verdict, "tier": "none",
                              "counts": {k: sum(r["verdict"] == k for r in c["results"])
                                         for k in ("PROVED", "SUPPORTED", "FALSIFIED", "INCONCLUSIVE")},
                              "origin": "repair" if cid.startswith("repair_") else "reading"}
        led["claims"].append(c)
    return led


def test_first_screen_counts_are_split_paper_and_proposals(tmp_path):
    """The first screen's counts equal the ledger's claim-level verdicts, the paper's claims apart from the
    toolkit's proposals (repairs, re-readings, comparisons), each counted once."""
    raw = _with_proposals(json.loads(DATA.read_text()))
    p = tmp_path / "ledger.json"
    p.write_text(json.dumps(raw))
    res = render_report(p, tmp_path / "out", RenderOptions(pdf=False, claim_figures=False, paper_figures=False))
    checks = inspect_page(res.html).checks

    def origin(c):
        return ("extra" if c["group"] == "extra" else "repair" if c["id"].startswith("repair_")
                else "proposal" if c["id"].startswith("proposal_")
                else "reading" if "~" in c["id"] else "paper")   # written out: the test does not trust the rule

    kinds = ("PROVED", "SUPPORTED", "FALSIFIED", "INCONCLUSIVE")
    want = {o: {k: sum(_claim_verdict(c) == k for c in raw["claims"] if origin(c) == o) for k in kinds}
            for o in ("paper", "repair", "proposal", "reading", "extra")}
    assert checks["claim_counts"] == want["paper"]
    got = checks["proposal_counts"]
    assert set(got) == {o for o in ("repair", "proposal", "reading", "extra") if sum(want[o].values())}
    for o, cs in got.items():
        assert {k: cs.get(k, 0) for k in kinds} == want[o], o
    assert checks["paper_total"] == sum(want["paper"].values())
    shown = {r["claim"]: r["origin"] for r in checks["claim_rows"]}
    assert shown["repair_thm1_planted"] == "repair" and all(
        shown[c["id"]] == origin(c) for c in raw["claims"])


def test_erratum_corrections_are_short_and_carry_the_provers_method(desktop):
    from reports.erratum import ERRATUM_RULE
    entries = desktop.checks["erratum"]
    assert entries, "no erratum entry on the page"
    assert [e["number"] for e in entries] == list(range(1, len(entries) + 1))
    shown = [e for e in entries if e["shown"]]
    assert shown
    for e in shown:
        assert 0 < e["chars"] <= ERRATUM_RULE.max_shown_chars, e
        # the prover's method, in words: a symbolic proof for an arbitrary graph, or the derivation itself
        assert e["method"].startswith((ERRATUM_RULE.structural_prefix, "the derivation itself")), e
        assert "arbitrary graph" in e["method"] and "sympy" not in e["method"], e
    assert all(e["reason"] for e in entries if not e["shown"])
    # every corrected form anywhere on the page (erratum and corrections in detail) keeps the bound
    assert desktop.checks["corrected_chars"] and max(desktop.checks["corrected_chars"]) <= ERRATUM_RULE.max_shown_chars
