"""The corrected form of each failing printed-equation link (analysis.structural.corrected_form): every
not_equal equation of ``flexflock derive --format json`` carries one, it is the derived side (not the printed
one), and it converts to MathML."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
import sympy as sp
from latex2mathml.converter import convert

from analysis.generic import ANY_INPUTS, GenericPair
from analysis.model import build_model
from analysis.printed import EQUATIONS
from analysis.structural import _generic_symbol_names, corrected_form
from tests.paths import ROOT


@pytest.mark.slow
def test_every_not_equal_equation_of_a_derive_carries_a_corrected_form():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-m", "flexflock", "derive", "--format", "json"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600, check=True).stdout
    bad = [e for e in json.loads(out)["equations"] if e["verdict"] == "not_equal"]
    assert bad
    for e in bad:
        assert e["corrected_latex"], e["label"]
        assert e["corrected_domain"] and e["corrected_side"] and e["corrected_link"].startswith(e["corrected_side"])
        assert convert(e["corrected_latex"]).startswith("<math"), e["label"]
        assert e["corrected_latex_lines"] and all(e["corrected_latex_lines"]), e["label"]


def _eq(label):
    return next(e for e in EQUATIONS if e.label == label)


def test_the_corrected_form_is_the_derived_side_not_the_printed_one():
    model = build_model("cubic", "asp", "quadratic")
    (n0, derived), (_, printed) = _eq("K_ij").sides
    fix = corrected_form(n0, derived, printed, model, "n/a")
    ctx = GenericPair(model, ANY_INPUTS)
    names = _generic_symbol_names(ctx)
    assert fix.latex == sp.latex(ctx.edge("K", 0, 1), symbol_names=names)
    assert fix.latex != sp.latex(printed.f(ctx, 0, 1), symbol_names=names)
    assert "arbitrary graph" in fix.domain and "d_{ij}" in fix.latex


def test_a_sum_side_is_typeset_in_its_normal_form():
    model = build_model("cubic", "asp", "quadratic")
    (n0, a), (_, b) = _eq("term_1").sides
    fix = corrected_form(n0, a, b, model, "unordered")
    assert fix.latex.startswith(r"\sum_{\{i,j\}\in\mathcal E}") and "unordered" in fix.domain


def test_the_G_expansion_is_exact_where_the_printed_sum_is_right():
    """Quadratic potential: dP_i/dX_i = -sum_j dP_i/de_ij o_mu_ij holds, so the expanded neighbour term of the
    derived side must equal the printed neighbour term on the generic edge (a wrong expansion fails here)."""
    from analysis.generic import canonical_zero
    from analysis.structural import _expand_G, _generic_value

    model = build_model("cubic", "asp", "quadratic")
    (_, derived), (_, printed) = _eq("dPdX").sides
    ctx = GenericPair(model, ANY_INPUTS)
    (own, share), expanded = _expand_G(derived, _generic_value(derived, ctx, "ordered"), ctx)
    assert expanded and own is None
    assert all(canonical_zero(a - b) for a, b in zip(share, printed.nsum(ctx, 0, 1)))


def test_page_lines_hold_every_summand_once():
    from analysis.structural import LINE_CHARS, _lines

    x = sp.symbols("x0:40", real=True)
    expr = sum(sp.exp(v) * sp.sqrt(1 + v**2) for v in x[:-1]) - x[-1]
    lines = _lines(((r"\Big[", expr, r"\Big]"),), {})
    assert len(lines) > 1 and lines[0].startswith(r"\Big[") and lines[-1].endswith(r"\Big]")
    joined = " ".join(lines)
    for t in sp.Add.make_args(expr):
        assert joined.count(sp.latex(t)) == 1
    assert all(len(ln) <= LINE_CHARS + 100 for ln in lines)
