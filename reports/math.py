"""Typeset the derived expressions and look up the printed equations' LaTeX.

The ledger carries the derivations as ``str(expr)`` text. Text is never parsed here: the expression
trees are rebuilt from :func:`analysis.model.build_model` for the model named in the ledger, and the
rebuilt tree is used only when its ``str`` equals the ledger's text (otherwise the text is shown as
code, flagged as not re-derived). MathML comes from ``sympy.printing.mathml(..., printer="presentation")``,
LaTeX from ``sympy.latex``. The paper's printed equations exist only as LaTeX source (analysis/printed.py):
they are converted to MathML by latex2mathml (:func:`latex_mathml`).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp
from latex2mathml.converter import convert as _latex2mathml
from sympy.printing.mathml import mathml

from analysis.field import BUILTIN_FIELDS
from analysis.model import build_model
from analysis.potential import POTENTIALS
from analysis.printed import EQUATIONS
from analysis.spacing import POLICIES

_MATHML_NS = "http://www.w3.org/1998/Math/MathML"


@dataclass(frozen=True)
class TypesetExpr:
    """One derived quantity: the ledger's text and, when re-derived, its LaTeX and MathML."""

    name: str
    text: str
    latex: str = ""       #: empty when not re-derived
    mathml: str = ""      #: a complete ``<math>`` element, or empty
    rederived: bool = False


@dataclass(frozen=True)
class ModelDerivation:
    model: str
    exprs: tuple  #: of :class:`TypesetExpr`
    note: str = ""


def _trees(model) -> dict:
    """Expression trees under the same names as ``Model.describe()``."""
    ed, ag, f = model.edge, model.agent, model.field
    hxx, hxy, hyy = f.hessian
    return {
        "J": f.J, "X": sp.Tuple(*f.grad), "Hessian": sp.Matrix([[hxx, hxy], [hxy, hyy]]),
        "mu_ij": ed.mu, "s_ij": ed.s, "D*_ij": ed.Dstar, "e_ij": ed.e, "d_ij_dot": ed.ddot, "c_ij": ed.c,
        "p_ij": ed.p, **model.simplified, "H_ij": ed.H,
        "v_i": ag.v, "omega_i": ag.omega, "E_i": ag.E,
    }


def math_element(expr, display: bool = True) -> str:
    """``<math>`` element (presentation MathML) for a sympy tree."""
    body = mathml(expr, printer="presentation")
    disp = ' display="block"' if display else ""
    return f'<math xmlns="{_MATHML_NS}"{disp}>{body}</math>'


@lru_cache(maxsize=32)
def _typeset_model(model_name: str):
    """For a ledger name ``field/policy/potential`` of built-in components: (describe(), {name: (latex, mathml)});
    None for anything else. Cached: simplification and printing cost seconds per model."""
    parts = model_name.split("/")
    if len(parts) != 3:
        return None
    field, policy, potential = parts
    if field not in BUILTIN_FIELDS or policy not in POLICIES or potential not in POTENTIALS:
        return None
    model = build_model(field, policy, potential)
    return model.describe(), {k: (sp.latex(t), math_element(t)) for k, t in _trees(model).items()}


def typeset_derivations(derivations: dict) -> list[ModelDerivation]:
    """One :class:`ModelDerivation` per model in the ledger's ``derivations``."""
    out = []
    for model_name, exprs in derivations.items():
        typeset = _typeset_model(model_name)
        if typeset is None:
            out.append(ModelDerivation(model_name, tuple(TypesetExpr(k, v) for k, v in exprs.items()),
                                       "not a built-in model: shown as text, not re-derived"))
            continue
        described, forms = typeset
        rows, stale = [], []
        for name, text in exprs.items():
            if name in forms and described.get(name) == text:
                rows.append(TypesetExpr(name, text, *forms[name], True))
            else:
                if name in described and described[name] != text:
                    stale.append(name)
                rows.append(TypesetExpr(name, text))
        note = (f"the ledger's text differs from the re-derived model for: {', '.join(stale)}" if stale else "")
        out.append(ModelDerivation(model_name, tuple(rows), note))
    return out


_PRINTED = {e.label: e for e in EQUATIONS}


def printed_latex(label: str) -> str:
    """The paper's LaTeX for a printed-equation label (from analysis/printed.py), or '' if unknown."""
    eq = _PRINTED.get(label)
    return eq.latex if eq is not None else ""


@lru_cache(maxsize=256)
def latex_mathml(latex: str) -> str:
    """A block ``<math>`` element for the LaTeX source ``latex`` (latex2mathml), '' when it cannot convert.

    Only our own LaTeX (the paper's equations as encoded in analysis/printed.py, or sympy.latex output) is
    passed here; latex2mathml escapes the text it places in the MathML tokens.
    """
    if not latex.strip():
        return ""
    try:
        return _latex2mathml(latex, display="block")
    except Exception:  # noqa: BLE001  (an unconvertible formula is shown as its LaTeX source instead)
        return ""
