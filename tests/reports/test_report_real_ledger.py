"""The real report (issue 27 item 7): built from the real quick ledger ``out/ledger.json`` that ``make verify``
writes (skipped when it is absent, e.g. in a fresh checkout before the first run): its main PDF keeps its page
budget, the verdict table starts on page 1 (before the contents), and no cell of the first screen is cut."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from reports.content import build_report
from reports.ledger import load_ledger
from reports.render import RenderOptions, render_report
from tests.paths import ROOT

LEDGER = ROOT / "out" / "ledger.json"
#: the real report's page budget: the first-screen table, findings, theorems, erratum, figures
MAX_MAIN_PAGES = 40

pytestmark = pytest.mark.skipif(not LEDGER.exists(), reason="no real ledger: run `make verify` first")


def _pdftext(pdf: Path, first: int, last: int) -> str:
    return subprocess.run(["pdftotext", "-f", str(first), "-l", str(last), "-layout", str(pdf), "-"],
                          capture_output=True, text=True, check=True).stdout


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    if shutil.which("pdflatex") is None or shutil.which("pdfinfo") is None:
        pytest.skip("pdflatex / poppler-utils not installed")
    out = tmp_path_factory.mktemp("real")
    return render_report(LEDGER, out, RenderOptions(claim_figures=False, paper_figures=False))


@pytest.mark.slow
def test_real_report_page_budget_and_first_page(built):
    info = subprocess.run(["pdfinfo", str(built.pdf)], capture_output=True, text=True, check=True).stdout
    pages = int(re.search(r"^Pages:\s+(\d+)", info, re.MULTILINE).group(1))
    print(f"\nreal quick ledger: main PDF {pages} pages")
    assert pages <= MAX_MAIN_PAGES
    page1 = _pdftext(built.pdf, 1, 1)
    assert "Verdicts: theorems, lemma and simulation claims" in page1 and "Bottom line." in page1
    assert "Contents" not in page1        # the contents follow the verdict table


def test_real_first_screen_counts_split_paper_and_proposals():
    raw = json.loads(LEDGER.read_text())
    rep = build_report(load_ledger(LEDGER))
    paper = [c for c in raw["claims"] if c["claim_verdict"].get("origin", "paper") == "paper"]
    assert rep.n_paper_claims == len(paper)
    assert rep.claim_counts == {k: sum(c["claim_verdict"]["verdict"] == k for c in paper)
                                for k in ("PROVED", "SUPPORTED", "FALSIFIED", "INCONCLUSIVE")}
    props = sum(sum(v.values()) for v in rep.proposal_counts.values())
    assert props + len(paper) == len(raw["claims"])
    for row in rep.theory.rows:          # whole phrases only: no cell of the first screen ends cut off
        for link in row.causes:
            assert not (link.short or link.text).endswith(("...", "\u2026"))
