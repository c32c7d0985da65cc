"""report.tex and appendix.tex compile with pdflatex, without errors or undefined references, into PDFs with
their sections; the main PDF stays within its page budget however large the ledger grows."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from reports.latex import compile_pdf
from reports.render import RenderOptions, render_report
from tests.paths import SYNTHETIC_LEDGER as DATA

pytestmark = pytest.mark.skipif(shutil.which("pdflatex") is None,
                                reason="pdflatex not installed (apt-get install texlive-latex-base)")

SECTIONS = ("Verdicts: theorems, lemma and simulation claims", "Findings by tier", "Theorems and their proofs",
            "Corrections to the paper", "Readings", "Implicit hypotheses", "Root causes in closed form", "Every claim",
            "The paper's figures, reproduced", "Witnesses", "Printed equations", "Run")
APPENDIX_SECTIONS = ("The ledger", "Claims in detail", "Printed equations in detail", "Derivations", "Run manifest")
#: the main report's page budget (issue 15: summary, theorems, corrections, figures in at most 30 pages)
MAX_MAIN_PAGES = 30


@pytest.fixture(scope="module")
def built(synthetic_report):
    return synthetic_report  # rendered once per run, PDFs included (tests/reports/conftest.py)


def test_pdf_built_without_problems(built):
    assert built.pdf is not None and built.pdf.read_bytes().startswith(b"%PDF")
    assert built.appendix_pdf is not None and built.appendix_pdf.read_bytes().startswith(b"%PDF")
    assert built.latex_problems == ()


def test_log_has_no_undefined_references(built, tmp_path):
    # recompile a copy to read the log (render_report keeps only the outputs)
    for p in [built.tex, built.appendix_tex, *(built.tex.parent / "figures").iterdir()]:
        dst = tmp_path / p.relative_to(built.tex.parent)
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(p, dst)
    _, problems = compile_pdf(tmp_path / "report.tex")
    log = (tmp_path / "report.log").read_text(errors="replace")
    assert problems == []
    assert not re.search(r"undefined references|Reference `[^']+' on page \d+ undefined|^! ", log, re.MULTILINE)
    toc = (tmp_path / "report.toc").read_text()
    for s in SECTIONS:
        assert s.replace("'", "") in toc.replace("'", "").replace("\\", "")
    _, problems = compile_pdf(tmp_path / "appendix.tex")
    assert problems == []
    toc = (tmp_path / "appendix.toc").read_text()
    for s in APPENDIX_SECTIONS:
        assert s in toc


@pytest.mark.skipif(shutil.which("pdftotext") is None, reason="pdftotext not installed (poppler-utils)")
def _text(pdf):
    return subprocess.run(["pdftotext", "-layout", str(pdf), "-"], capture_output=True, text=True,
                          check=True).stdout.replace("\u2019", "'")


def test_pdf_text_has_sections_rows_and_escaped_text(built):
    text = _text(built.pdf)
    for k, s in enumerate(SECTIONS, start=1):
        assert re.search(rf"^\s*{k}\s+{re.escape(s)}", text, re.MULTILINE), s
    for verdict in ("PROVED", "SUPPORTED", "FALSIFIED", "INCONCLUSIVE"):
        assert verdict in text
    assert "Synthetic ledger." in text
    assert re.search(r"thm1[_ ]convergence", text.replace("\n", ""))   # pdftotext reads the OT1 underscore as a space
    appendix = _text(built.appendix_pdf)
    assert "{bad}" in appendix and "Synthetic ledger." in appendix


def _pages(pdf: Path) -> int:
    out = subprocess.run(["pdfinfo", str(pdf)], capture_output=True, text=True, check=True).stdout
    return int(re.search(r"^Pages:\s+(\d+)", out, re.MULTILINE).group(1))


@pytest.mark.skipif(shutil.which("pdfinfo") is None, reason="pdfinfo not installed (poppler-utils)")
@pytest.mark.slow
def test_main_pdf_page_budget_holds_for_a_large_ledger(tmp_path, built):
    """The fixture grown to the real ledger's size and beyond (60 claims, 240 results, long evidence): the
    main PDF stays within MAX_MAIN_PAGES while the appendix takes the growth."""
    import copy
    import json
    raw = json.loads(DATA.read_text())
    led = copy.deepcopy(raw)
    claims = []
    for k in range(10):
        for c in raw["claims"]:
            c = copy.deepcopy(c)
            c["id"] = f"{c['id']}.{k}"
            c["results"] = [dict(copy.deepcopy(c["results"][0]), params={"k": j}, summary="long evidence " * 30)
                            for j in range(4)]
            claims.append(c)
    led["claims"] = claims
    led["summary"] = {v: sum(r["verdict"] == v for c in claims for r in c["results"]) for v in raw["summary"]}
    led["equations"] = raw["equations"] * 12
    led.pop("artifacts")
    path = tmp_path / "big.json"
    path.write_text(json.dumps(led))
    res = render_report(path, tmp_path / "out", RenderOptions(claim_figures=False, paper_figures=False, pdf=True))
    assert res.latex_problems == ()
    main, appendix = _pages(res.pdf), _pages(res.appendix_pdf)
    print(f"\nmain PDF {main} pages, appendix {appendix} pages (large synthetic ledger)")
    assert main <= MAX_MAIN_PAGES, main
    assert appendix > main
    assert _pages(built.pdf) <= MAX_MAIN_PAGES


def test_compile_error_is_reported(tmp_path):
    (tmp_path / "bad.tex").write_text("\\documentclass{article}\\begin{document}\\undefinedmacro\\end{document}\n")
    with pytest.raises(RuntimeError, match="pdflatex failed"):
        compile_pdf(tmp_path / "bad.tex")


def test_undefined_reference_is_a_problem(tmp_path):
    (tmp_path / "ref.tex").write_text("\\documentclass{article}\\begin{document}See \\ref{nowhere}.\\end{document}\n")
    _, problems = compile_pdf(tmp_path / "ref.tex")
    assert any("undefined" in p for p in problems)


@pytest.mark.slow
def test_every_printed_equation_and_derivation_compiles(tmp_path):
    """The real ledger may carry any printed equation and any built-in model: all of their math must compile."""
    import copy
    import json

    from analysis.field import BUILTIN_FIELDS
    from analysis.model import build_model
    from analysis.potential import POTENTIALS
    from analysis.printed import EQUATIONS
    from analysis.spacing import POLICIES

    raw = json.loads(DATA.read_text())
    led = copy.deepcopy(raw)
    led["equations"] = [{"label": e.label, "ref": e.ref, "potential": "quadratic", "convention": "n/a",
                         "verdict": "equal", "method": "symbolic", "note": e.note, "checks": []} for e in EQUATIONS]
    # every field, policy and potential appears at least once (all 8 combinations would cost ~15 s)
    combos = ("cubic/asp/log_barrier", "quadratic/fixed/quadratic", "quadratic/asp/rational_barrier",
              *raw["derivations"])
    assert {c.split("/")[0] for c in combos} == set(BUILTIN_FIELDS)
    assert {c.split("/")[1] for c in combos} == set(POLICIES)
    assert {c.split("/")[2] for c in combos} == set(POTENTIALS)
    led["derivations"] = {c: build_model(*c.split("/")).describe() for c in combos}
    path = tmp_path / "all.json"
    path.write_text(json.dumps(led))
    res = render_report(path, tmp_path / "out", RenderOptions(paper_figures=False, claim_figures=False, pdf=True))
    assert res.pdf is not None and res.latex_problems == ()
    tex = res.appendix_tex.read_text()
    assert tex.count("\\fiteq{") >= len(EQUATIONS) + len(combos) * 16
