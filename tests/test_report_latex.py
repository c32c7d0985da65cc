"""report.tex compiles with pdflatex, without errors or undefined references, into a PDF with the sections."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from reports.latex import compile_pdf
from reports.render import RenderOptions, render_report

DATA = Path(__file__).parent / "data" / "synthetic_ledger.json"
ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(shutil.which("pdflatex") is None,
                                reason="pdflatex not installed (apt-get install texlive-latex-base)")

SECTIONS = ("Summary", "The ledger", "Claims in detail", "Derivations", "Printed equations",
            "The paper's figures, reproduced", "Run manifest")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("latex")
    res = render_report(DATA, out, RenderOptions(paper_figures=False, pdf=True,
                                                 cache_dir=ROOT / ".flexflock_cache" / "report"))
    return res


def test_pdf_built_without_problems(built):
    assert built.pdf is not None and built.pdf.read_bytes().startswith(b"%PDF")
    assert built.latex_problems == ()


def test_log_has_no_undefined_references(built, tmp_path):
    # recompile a copy to read the log (render_report keeps only the outputs)
    for p in [built.tex, *(built.tex.parent / "figures").iterdir()]:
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


@pytest.mark.skipif(shutil.which("pdftotext") is None, reason="pdftotext not installed (poppler-utils)")
def test_pdf_text_has_sections_rows_and_escaped_text(built):
    text = subprocess.run(["pdftotext", "-layout", str(built.pdf), "-"], capture_output=True, text=True,
                          check=True).stdout.replace("\u2019", "'")
    for k, s in enumerate(SECTIONS, start=1):
        assert re.search(rf"^\s*{k}\s+{re.escape(s)}", text, re.MULTILINE), s
    for verdict in ("PROVED", "SUPPORTED", "FALSIFIED", "INCONCLUSIVE"):
        assert verdict in text
    assert "{bad}" in text and "Synthetic ledger." in text
    assert "thm1.convergence" in text.replace("\n", "")


def test_compile_error_is_reported(tmp_path):
    (tmp_path / "bad.tex").write_text("\\documentclass{article}\\begin{document}\\undefinedmacro\\end{document}\n")
    with pytest.raises(RuntimeError, match="pdflatex failed"):
        compile_pdf(tmp_path / "bad.tex")


def test_undefined_reference_is_a_problem(tmp_path):
    (tmp_path / "ref.tex").write_text("\\documentclass{article}\\begin{document}See \\ref{nowhere}.\\end{document}\n")
    _, problems = compile_pdf(tmp_path / "ref.tex")
    assert any("undefined" in p for p in problems)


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
    combos = ("cubic/asp/log_barrier", "quadratic/fixed/quadratic", *raw["derivations"])
    assert {c.split("/")[0] for c in combos} == set(BUILTIN_FIELDS)
    assert {c.split("/")[1] for c in combos} == set(POLICIES)
    assert {c.split("/")[2] for c in combos} == set(POTENTIALS)
    led["derivations"] = {c: build_model(*c.split("/")).describe() for c in combos}
    path = tmp_path / "all.json"
    path.write_text(json.dumps(led))
    res = render_report(path, tmp_path / "out", RenderOptions(paper_figures=False, claim_figures=False, pdf=True))
    assert res.pdf is not None and res.latex_problems == ()
    tex = res.tex.read_text()
    assert tex.count("\\fiteq{") >= len(EQUATIONS) + len(combos) * 16
