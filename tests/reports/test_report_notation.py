"""The paper's symbol names in the ledger's sentences are typeset as the paper writes them (issue 27 item 5):
K_ij -> $K_{ij}$ in the PDF, <i>K</i><sub>ij</sub> in the HTML; identifiers (claim ids) keep their underscores,
which the PDF draws as a glyph that text extraction reads as "_" (OT1's underscore is a rule: "K ij")."""
from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from reports.content import build_report
from reports.erratum import ErratumEntry
from reports.latex import compile_pdf, render_latex
from reports.ledger import parse_ledger
from reports.notation import symbols_html, symbols_tex
from tests.paths import SYNTHETIC_LEDGER as DATA

SENTENCE = ("the sum of H_ij K_ij is still >= 0: H_ij >= 0 and K_ij = ds_ij/dd_ij > 0 (claim H_ij_nonneg PROVED; "
            "o_mu_ij = (X_j - X_i)/mu_ij, E_i^2, d_nom, D*_ij, s at e^-lambda)")


def test_symbols_become_math_and_identifiers_stay_text():
    tex = symbols_tex(SENTENCE)
    for math in ("$H_{ij}$", "$K_{ij}$", r"$\mathrm{d}s_{ij}$", r"$\mathrm{d}d_{ij}$", r"$o_{\mu_{ij}}$",
                 "$X_{j}$", r"$\mu_{ij}$", "$E_{i}^{2}$", r"$d_{\mathrm{nom}}$", "$D^*_{ij}$", r"$e^{-\lambda}$"):
        assert math in tex, math
    assert r"H\_ij\_nonneg" in tex                       # a claim id: a whole word that is not a symbol
    assert "K\\_ij" not in tex.replace(r"H\_ij\_nonneg", "")
    assert symbols_tex("eq:K_ij and term_2 and K_ij_positive") == r"eq:K\_ij and term\_2 and K\_ij\_positive"
    html = str(symbols_html(SENTENCE + " <b>"))
    assert "<i>K</i><sub>ij</sub>" in html and "<i>o</i><sub>\u03bc<sub>ij</sub></sub>" in html
    assert "H_ij_nonneg" in html and "&lt;b&gt;" in html   # the rest is escaped


def _report_with_sentence():
    rep = build_report(parse_ledger(__import__("json").loads(DATA.read_text()), "fixture.json"))
    entry = ErratumEntry(number=1, label="K_ij", ref="eq. after (term_1): K_ij", claim_anchor="",
                         printed="K_{ij}", printed_mathml="", corrected="K_{ij}", corrected_mathml="",
                         method="symbolic proof", why=SENTENCE + ".",
                         conclusion="No: the proof uses only K_ij > 0 (claim K_ij_positive PROVED)")
    rep.erratum = (entry,)
    return rep


def test_erratum_sentences_in_the_tex_have_no_escaped_symbol():
    tex = render_latex(_report_with_sentence())
    block = tex[tex.index(r"\subsection{Erratum}"):tex.index(r"\subsection{Equations in detail}")]
    # an escaped underscore in the erratum's prose is only ever part of an identifier
    words = re.findall(r"[A-Za-z*]+\\_[A-Za-z0-9]+(?:\\_[A-Za-z0-9]+)*", block)
    assert set(words) <= {r"H\_ij\_nonneg", r"K\_ij\_positive", r"term\_1"}, words
    assert "$K_{ij}$" in block and r"$\mathrm{d}s_{ij}$" in block


@pytest.mark.skipif(shutil.which("pdflatex") is None or shutil.which("pdftotext") is None,
                    reason="pdflatex / pdftotext not installed")
def test_erratum_sentences_in_the_pdf_text(tmp_path):
    (tmp_path / "report.tex").write_text(render_latex(_report_with_sentence()), encoding="utf-8")
    pdf, _ = compile_pdf(tmp_path / "report.tex")
    text = subprocess.run(["pdftotext", str(pdf), "-"], capture_output=True, text=True, check=True).stdout
    text = " ".join(text.split())
    assert "K ij" not in text and "H ij" not in text    # the old rendering: an underscore rule read as a space
    assert "K_ij_positive" in text and "H_ij_nonneg" in text   # identifiers keep a real underscore
