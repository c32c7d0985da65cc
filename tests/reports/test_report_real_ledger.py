"""The real report (issue 27 item 7): built from the real quick ledger ``out/ledger.json`` that ``make verify``
writes: its main PDF keeps its page budget, page 1 holds the whole verdict table with the counts right after it
(the contents follow), no cell of the first screen is cut, and the main text names no module.

Without the ledger (a fresh checkout before the first run) these tests skip; under ``.ci/run``, which runs
``make verify`` before ``make test`` and sets ``FLEXFLOCK_REQUIRE_REAL_LEDGER=1``, a missing ledger or a missing
tool FAILS them, so the budget is guarded in CI.
"""
from __future__ import annotations

import html as _html
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from reports.content import build_report
from reports.ledger import load_ledger
from tests.paths import ROOT
from tests.reports.conftest import rendered_once

LEDGER = ROOT / "out" / "ledger.json"
#: the real report's page budget: the first-screen table, findings, theorems, erratum, figures
MAX_MAIN_PAGES = 40
#: set by .ci/run: the real ledger (and pdflatex, poppler-utils) must be there
REQUIRE = os.environ.get("FLEXFLOCK_REQUIRE_REAL_LEDGER") == "1"


def _unavailable(what: str):
    """Skip for want of ``what``; fail instead when the environment says it must be there (CI)."""
    if REQUIRE:
        pytest.fail(f"{what}, but FLEXFLOCK_REQUIRE_REAL_LEDGER=1 (.ci/run runs `make verify` before `make test`)")
    pytest.skip(what)


@pytest.fixture(autouse=True)
def _real_ledger():
    if not LEDGER.exists():
        _unavailable(f"no real ledger {LEDGER}: run `make verify` first")


def _pdftext(pdf: Path, first: int, last: int, *, layout: bool = True) -> str:
    return subprocess.run(["pdftotext", "-f", str(first), "-l", str(last)] + (["-layout"] if layout else [])
                          + [str(pdf), "-"], capture_output=True, text=True, check=True).stdout


@pytest.fixture(scope="module")
def built():
    if not LEDGER.exists():
        _unavailable(f"no real ledger {LEDGER}: run `make verify` first")
    if shutil.which("pdflatex") is None or shutil.which("pdfinfo") is None:
        _unavailable("pdflatex / poppler-utils not installed")
    # the whole report, figures included: they are most of its pages (rendered once per run, shared with
    # test_erratum_block.py: tests/reports/conftest.py)
    return rendered_once("real-report", LEDGER)


@pytest.mark.slow
def test_real_report_page_budget_and_first_page(built):
    info = subprocess.run(["pdfinfo", str(built.pdf)], capture_output=True, text=True, check=True).stdout
    pages = int(re.search(r"^Pages:\s+(\d+)", info, re.MULTILINE).group(1))
    print(f"\nreal quick ledger: main PDF {pages} pages")
    assert pages <= MAX_MAIN_PAGES
    page1, page2 = _pdftext(built.pdf, 1, 1), _pdftext(built.pdf, 2, 2)
    assert "Verdicts: theorems, lemma and simulation claims" in page1 and "Bottom line." in page1
    # the table is a tabular (it cannot split): its head on page 1 and the counts that follow it on page 1
    # mean the whole table is there, with nothing between it and the counts
    n = build_report(load_ledger(LEDGER)).n_paper_claims
    head = "Proposed repair (toolkit)"
    assert head in page1 and f"The paper\u2019s {n} claims:" in page1, page1[-800:]
    assert head not in page2
    assert "Contents" not in page1 and page2.lstrip().startswith("Contents")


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


#: a module of the packages named in the text (the appendix names checkers by module; the main text in words).
#: In the PDF's text an underscore may come out as a space.
MODULE = re.compile(r"\b(?:proofs_numeric|flexflock_base|flexflock_ref)\b|\b(?:proofs|flexflock) (?:numeric|base|ref)\."
                    r"|\b(?:analysis|reports|flexflock|proofs_numeric)\.[a-z_]{2,}")
#: a sentence or cell cut off: a word directly followed by an ellipsis ("converge to ... space" quotes, it is
#: not cut; the paper's own "…" in its equations is math, not text, and stays out of the scan)
CUT = re.compile(r"[^\s.(\[](?:\.\.\.|\u2026)")


def _main_html_text(page: str) -> str:
    """The visible text of report.html before its appendix, without figures and equations."""
    main = page[:page.index('<section id="appendix">')]
    for tag in ("svg", "style", "script", "math"):
        main = re.sub(rf"<{tag}\b.*?</{tag}>", " ", main, flags=re.DOTALL)
    return " ".join(_html.unescape(re.sub(r"<[^>]+>", " ", main)).split())


#: a tool's name where the main text should say what it does (the appendix keeps the names)
SOLVER = re.compile(r"\b(?:sympy|python-flint|IPOPT|CasADi|Clarabel|CVODES|LSODA)\b|= oo\b")


def test_planted_solver_names_are_found_and_put_in_words():
    from reports.text import method_words
    for planted in ("symbolic (sympy): sympy: grad J", "arb branch-and-bound (python-flint) with checked arguments",
                    "multi-start CasADi+IPOPT stationary search", "simulation (CVODES) + trace invariant",
                    "limit = oo"):
        assert SOLVER.search(planted)
        assert not SOLVER.search(method_words(planted)), method_words(planted)
    assert method_words("symbolic (sympy): sympy: grad J(p)") == "symbolic: grad J(p)"
    assert not SOLVER.search("a symbolic proof; the limit is finite")


def test_real_main_text_names_no_solver(built):
    text = _main_html_text(built.html.read_text(encoding="utf-8"))
    assert [text[max(0, m.start() - 60):m.end() + 20] for m in SOLVER.finditer(text)] == []
    pdf = " ".join(_pdftext(built.pdf, 1, 10_000, layout=False).split())
    assert [pdf[max(0, m.start() - 60):m.end() + 20] for m in SOLVER.finditer(pdf)] == []


def test_planted_module_names_and_cut_cells_are_found():
    assert MODULE.search("witness of proofs_numeric.searches.campaign (budget 40)")
    assert MODULE.search("witness of proofs numeric.searches.campaign")        # the PDF's underscore
    assert MODULE.search("printed equation vs analysis.checks")
    assert not MODULE.search("the analysis. Then flexflock verify --profile quick writes out/ledger.json")
    assert CUT.search("translating every agent by t a, a in [(1, 0...") and CUT.search("tanh(d_01/\u2026")
    assert not CUT.search("'converge to ... desired inter-agent space'")


def test_real_main_text_names_no_module_and_cuts_no_cell(built):
    text = _main_html_text(built.html.read_text(encoding="utf-8"))
    assert [m.group(0) for m in MODULE.finditer(text)] == []
    cut = [text[max(0, m.start() - 60):m.end()] for m in CUT.finditer(text)]
    assert cut == [], cut[:5]
    pdf = " ".join(_pdftext(built.pdf, 1, 10_000, layout=False).split())
    assert [pdf[max(0, m.start() - 60):m.end() + 20] for m in MODULE.finditer(pdf)] == []


def test_real_witness_figures_of_non_convergence_show_s_and_d(built):
    caps = [_html.unescape(c) for c in re.findall(r"<figcaption>(.*?)</figcaption>", built.html.read_text(), re.DOTALL)]
    conv = [c for c in caps if ", witness of " in c and "final max|e_ij|" in c]
    assert conv, "no witness figure of a convergence claim in the real report"
    missing = [c[:120] for c in conv if "s_ij within 1 % of a bound" not in c or "d_ij drift" not in c]
    assert missing == []


def test_real_erratum_sentences_keep_symbols_and_underscores(built):
    """Issue 27 item 5: the erratum's sentences name the paper's symbols (K_ij, o_mu_ij, ...) and claims
    (K_ij_positive). In the PDF's text a symbol never reads as "K ij" (OT1's underscore rule read as a space;
    a symbol is typeset as math, K_{ij}) and an identifier keeps its underscore."""
    from reports.notation import SYMBOL
    rep = build_report(load_ledger(LEDGER))
    assert rep.erratum, "the real ledger has no erratum entry"
    pdf = " ".join(_pdftext(built.pdf, 1, 10_000, layout=False).split())
    spaced, missing = set(), set()
    for e in rep.erratum:
        for sentence in (e.why, e.conclusion):
            for m in SYMBOL.finditer(sentence):
                if m.group("base") and re.search(rf"(?<![A-Za-z]){re.escape(m.group('base'))} {m.group('sub')}\b", pdf):
                    spaced.add(m.group(0))
            missing |= {w for w in re.findall(r"\b\w+_\w+\b", sentence) if not SYMBOL.fullmatch(w) and w not in pdf}
    assert (sorted(spaced), sorted(missing)) == ([], [])
