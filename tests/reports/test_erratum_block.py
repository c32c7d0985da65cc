"""The erratum block (reports.erratum, issue 27 item 5 and the done-when): one numbered entry per slip, a
corrected form only when the structural prover confirmed it and it is short, the prover's method in words, and
whether the slip changes a conclusion read from the ledger's verdicts.

The rule is checked on the synthetic ledger with planted entries (a too long form, a form shown equal only
numerically, a missing carrier verdict), and in Chromium on the real quick ledger ``out/ledger.json`` when it
exists (corrections within the bounds, each with the prover's method, first-screen counts split paper /
proposals equal to the ledger's)."""
from __future__ import annotations

import copy
import json
import re

import pytest

from reports.erratum import CONCLUSION_RESTS_ON, ERRATUM_RULE, erratum
from reports.ledger import parse_ledger
from tests.paths import ROOT, SYNTHETIC_LEDGER
from tests.reports.conftest import rendered_once

REAL = ROOT / "out" / "ledger.json"
#: words a referee should not meet in the erratum (solver and implementation jargon)
JARGON = ("sympy", "simplif", "opaque", "generic edge", "lemma", "structural match", "G_i", "canonical")


def _ledger(raw: dict):
    return parse_ledger(raw, "synthetic")


def _raw() -> dict:
    return json.loads(SYNTHETIC_LEDGER.read_text())


def _reading(raw: dict) -> dict:
    return next(e for e in raw["equations"] if e["label"] == "K_ij~sign")


def test_the_synthetic_slip_shows_the_provers_form_in_words():
    (entry,) = erratum(_ledger(_raw()), {})
    assert entry.number == 1 and entry.label == "K_ij"
    assert entry.corrected.startswith("K_{ij} =") and len(entry.corrected) <= ERRATUM_RULE.max_latex_chars
    assert entry.method.startswith(ERRATUM_RULE.structural_prefix) and "arbitrary graph" in entry.method
    assert not any(w in entry.method for w in JARGON), entry.method
    assert entry.why.endswith(".") and entry.corrected_mathml.startswith("<math")


def test_a_form_too_long_or_only_numerically_equal_is_not_shown():
    raw = _raw()
    planted = "K_{ij} = " + " + ".join(["d_{ij}"] * 60)            # far beyond two typeset lines
    _reading(raw)["latex"] = planted
    (long_,) = erratum(_ledger(raw), {})
    raw = _raw()
    _reading(raw)["method"] = "numeric only: 24 random points"     # equal at sampled points, not proved
    (numeric,) = erratum(_ledger(raw), {})
    for entry in (long_, numeric):
        assert entry.corrected != planted
        assert not entry.method.startswith(ERRATUM_RULE.structural_prefix), entry.method
        # the fallback: the derivation itself (short and in the paper's symbols here), or the reason none is shown
        assert entry.method.startswith("the derivation itself") if entry.corrected else entry.not_shown


def test_whether_it_changes_a_conclusion_is_read_from_the_verdicts():
    raw = _raw()
    (missing,) = erratum(_ledger(raw), {})          # the synthetic ledger has no K_ij_positive claim
    assert missing.conclusion.startswith("Not decided:") and "K_ij_positive not in the ledger" in missing.conclusion
    claim = copy.deepcopy(next(c for c in raw["claims"] if c["id"] == "eq:K_ij"))
    claim["id"] = "K_ij_positive"
    claim["claim_verdict"] = {**claim.get("claim_verdict", {}), "verdict": "PROVED", "tier": "none"}
    for r in claim["results"]:
        r["verdict"] = "PROVED"
        for v in r["verdicts"]:
            v["claim_id"], v["kind"] = "K_ij_positive", "PROVED"
    raw["claims"].append(claim)
    (proved,) = erratum(_ledger(raw), {})
    assert proved.conclusion.startswith("No: ") and "claim K_ij_positive PROVED" in proved.conclusion
    claim["claim_verdict"]["verdict"] = "SUPPORTED"
    for r in claim["results"]:
        r["verdict"] = "SUPPORTED"
        for v in r["verdicts"]:
            v["kind"] = "SUPPORTED"
    (supported,) = erratum(_ledger(raw), {})
    assert supported.conclusion.startswith("Not decided:")   # sampling never says "no"


# ---- the real quick ledger, in Chromium -----------------------------------------------------------------------

def _origin(c: dict) -> str:
    """Written out here (the test does not trust reports.ledger's rule)."""
    return ("extra" if c["group"] == "extra" else "repair" if c["id"].startswith("repair_")
            else "proposal" if c["id"].startswith("proposal_") else "reading" if "~" in c["id"] else "paper")


@pytest.fixture(scope="module")
def real_page():
    if not REAL.exists():
        pytest.skip("no real ledger: run `make verify` first")
    pytest.importorskip("playwright.sync_api", reason="playwright not installed")
    from reports.browser import chromium_path, inspect_page
    if chromium_path() is None:
        pytest.skip("chromium not installed")
    # the whole real report, rendered once per run and shared with test_report_real_ledger.py
    res = rendered_once("real-report", REAL)
    return json.loads(REAL.read_text()), inspect_page(res.html).checks


@pytest.mark.slow
def test_real_erratum_corrections_are_short_and_carry_the_provers_method(real_page):
    raw, checks = real_page
    slips = [c["id"][3:] for c in raw["claims"] if c["claim_verdict"].get("tier") == "slip"
             and c["claim_verdict"].get("origin", "paper") == "paper" and c["id"].startswith("eq:")]
    entries = checks["erratum"]
    assert [e["label"] for e in entries] == slips
    assert [e["number"] for e in entries] == list(range(1, len(entries) + 1))
    for e in entries:
        assert e["reason"], e                       # a corrected form, or the reason there is none
        if e["shown"]:
            assert 0 < e["chars"] <= ERRATUM_RULE.max_shown_chars, e
            assert e["method"].startswith((ERRATUM_RULE.structural_prefix, "the derivation itself")), e
            assert not any(w in e["method"] for w in JARGON), e["method"]
    assert max(checks["corrected_chars"]) <= ERRATUM_RULE.max_shown_chars
    print(f"\nreal erratum: {sum(e['shown'] for e in entries)} of {len(entries)} slips with a corrected form")
    assert set(CONCLUSION_RESTS_ON) >= set(slips)   # every slip's "changes a conclusion?" is assessed


@pytest.mark.slow
def test_real_first_screen_counts_equal_the_ledger_split_paper_and_proposals(real_page):
    raw, checks = real_page
    kinds = ("PROVED", "SUPPORTED", "FALSIFIED", "INCONCLUSIVE")
    want = {o: {k: sum(c["claim_verdict"]["verdict"] == k for c in raw["claims"] if _origin(c) == o) for k in kinds}
            for o in ("paper", "repair", "proposal", "reading", "extra")}
    assert checks["claim_counts"] == want["paper"]
    assert checks["paper_total"] == sum(want["paper"].values())
    got = checks["proposal_counts"]
    assert set(got) == {o for o in want if o != "paper" and sum(want[o].values())}
    for o, cs in got.items():
        assert {k: cs.get(k, 0) for k in kinds} == want[o], o


def test_real_switching_run_gives_one_mu_range_everywhere():
    """The switching claim and Fig. 2(d) report min / max mu_ij of the same run (one number per quantity)."""
    if not REAL.exists():
        pytest.skip("no real ledger: run `make verify` first")
    raw = json.loads(REAL.read_text())
    safe = next(c for c in raw["claims"] if c["id"] == "sim_switching_safe")
    ev = safe["results"][0]["verdicts"][0]["evidence"]
    if safe["results"][0]["verdict"] != "SUPPORTED":
        pytest.skip("the switching run is not safe in this ledger")
    from proofs_numeric.artifacts import load_trajectory
    from reports.ledger import load_ledger
    from reports.paperfigs import FIG2, fig2
    led = load_ledger(REAL)
    ref = led.artifacts.figures[FIG2]
    row = next(r for r in fig2({FIG2: load_trajectory(ref.path)}).comparisons if r.item.startswith("0 < mu_ij < r"))
    lo, hi = (float(x) for x in re.findall(r"[-+0-9.e]+", row.ours.replace("min", "").replace("max", ""))[:2])
    assert f"{ev['details']['min_mu']:.4g}" == f"{lo:.4g}" and f"{ev['details']['max_mu']:.4g}" == f"{hi:.4g}"
