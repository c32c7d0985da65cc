"""The erratum: one numbered entry per printed equation of the paper that is a slip, as a journal would print it.

Each entry gives the printed form, **one** corrected form in the paper's notation, one sentence of why, and
whether the slip changes a conclusion. A corrected form is shown only when the structural prover confirmed
it equal to the derivation, and only when it is short (:class:`ErratumRule`):

* a re-reading ``X~r`` of the equation that the ledger proved equal under the paper's readings (ordered edge
  sums, the potential of the theorem whose proof prints it), by a structural lemma (its ``method``), or
* the derived side of the failing link on a generic edge of any graph (the ledger's ``corrected_latex``, equal
  to the derivation by construction), when it is written in the paper's symbols (no coordinates, no roots).

Anything else is listed with the reason no correction is shown (a rewriting the prover cannot confirm is not
shown). Everything is read from the ledger.
"""
from __future__ import annotations

from dataclasses import dataclass

from .ledger import Ledger
from .math import latex_mathml, printed_latex


@dataclass(frozen=True)
class ErratumRule:
    """What a corrected form may be (named bounds: the browser test checks the page against them)."""

    max_latex_chars: int = 200          #: about two typeset lines of a two-column journal page
    max_shown_chars: int = 120          #: the rendered formula's text (MathML textContent) in the HTML
    #: LaTeX that is not the paper's notation (coordinates of X_i, square roots of the expanded mu_ij)
    foreign: tuple = ("X_{i,x}", "X_{j,x}", "X_{i,y}", "X_{j,y}", "\\sqrt")
    paper_readings: tuple = ("ordered", "n/a")
    structural_prefix: str = "symbolic, per-"   #: methods of the structural prover (analysis.structural)


ERRATUM_RULE = ErratumRule()
#: the theorem whose proof prints an equation -> the potential of its hypotheses (as proofs_numeric.assessment.assessment)
_SCOPE_POTENTIAL = {"V_dot_conn": "log_barrier", "potential_constr": "log_barrier"}


@dataclass(frozen=True)
class ErratumEntry:
    number: int
    label: str
    ref: str
    claim_anchor: str
    printed: str           #: LaTeX as printed
    printed_mathml: str
    corrected: str         #: LaTeX of the one corrected form ('' when none is shown)
    corrected_mathml: str
    method: str            #: how the prover confirmed it ('' when none is shown)
    why: str               #: one sentence
    conclusion: str        #: whether it changes a conclusion
    not_shown: str = ""    #: why no corrected form is shown


def _entries(ledger: Ledger) -> dict:
    out: dict = {}
    for e in ledger.equations:
        out.setdefault(str(e.get("label", "")), []).append(e)
    return out


def _in_scope(label: str, e: dict, rule: ErratumRule) -> bool:
    base = label.split("~")[0]
    return (str(e.get("convention", "n/a")) in rule.paper_readings
            and str(e.get("potential", "quadratic")) == _SCOPE_POTENTIAL.get(base, "quadratic"))


def _proved_reading(label: str, by_label: dict, rule: ErratumRule):
    """(reading label, latex, method) of a re-reading proved equal by structure under the paper's readings."""
    for lab, es in by_label.items():
        if not lab.startswith(label + "~"):
            continue
        for e in es:
            method = str(e.get("method", ""))
            if _in_scope(lab, e, rule) and e.get("verdict") == "equal" and method.startswith(rule.structural_prefix):
                tex = str(e.get("latex") or printed_latex(lab))
                if tex:
                    return lab, tex, method, str(e.get("ref", ""))
    return None


def _derived_side(label: str, es: list, rule: ErratumRule):
    for e in es:
        tex = str(e.get("corrected_latex") or "")
        if e.get("verdict") == "not_equal" and _in_scope(label, e, rule) and tex:
            return e, tex
    return None, ""


def erratum(ledger: Ledger, claim_anchors: dict, *, rule: ErratumRule = ERRATUM_RULE) -> tuple:
    """The numbered entries, one per printed equation of the paper whose claim is a slip (registry order)."""
    by_label = _entries(ledger)
    out = []
    for c in ledger.claims:
        if c.tier != "slip" or c.proposal or not c.id.startswith("eq:"):
            continue
        label = c.id[3:]
        es = by_label.get(label, [])
        first = es[0] if es else {}
        printed = str(first.get("latex") or printed_latex(label))
        note = str(first.get("note") or "")
        corrected = method = not_shown = ""
        why = note
        hit = _proved_reading(label, by_label, rule)
        if hit is not None and len(hit[1]) <= rule.max_latex_chars:
            _, corrected, method, ref = hit
            why = why or ("it holds " + ref[ref.index("with"):] if "with" in ref else f"it holds as {ref}")
        else:
            e, tex = _derived_side(label, es, rule)
            if tex and len(tex) <= rule.max_latex_chars and not any(f in tex for f in rule.foreign):
                lhs = printed.split("=")[0].strip() if "=" in printed and ",\\ " not in printed else ""
                corrected = f"{lhs} = {tex}" if lhs else tex
                method = (f"the derived side ({e.get('corrected_side', '')}) on a generic edge of any graph: "
                          "equal to the derivation by construction")
            elif tex:
                not_shown = (f"the derivation is {len(tex)} characters of LaTeX in coordinates; no form in the "
                             f"paper's notation within {rule.max_latex_chars} characters is confirmed by the prover")
            else:
                not_shown = "the ledger carries no corrected form confirmed by the prover"
        out.append(ErratumEntry(
            len(out) + 1, label, str(first.get("ref", c.location)), claim_anchors.get(c.id, ""), printed,
            latex_mathml(printed) if printed else "", corrected, latex_mathml(corrected) if corrected else "",
            method, (why[:1].upper() + why[1:] + ("" if why.endswith(".") else ".")) if why else
            "The printed form differs from the derivation (witness in the claim's section).",
            "No: every proof step is checked on the derived form, so no step's verdict rests on the printed one.",
            not_shown))
    return tuple(out)


__all__ = ["ERRATUM_RULE", "ErratumEntry", "ErratumRule", "erratum"]
