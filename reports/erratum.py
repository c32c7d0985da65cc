"""The erratum: one numbered entry per printed equation of the paper that is a slip, as a journal would print it.

Each entry gives the printed form, **one** corrected form in the paper's notation, one sentence of why, and
whether the slip changes a conclusion. A corrected form is shown only when the structural prover confirmed
it equal to the derivation, and only when it is short (:class:`ErratumRule`):

* a re-reading ``X~r`` of the equation (analysis.printed: the printed form with the slip mended) that the
  ledger proved equal under the paper's readings (ordered edge sums, the potential of the theorem whose proof
  prints it) by a symbolic proof for an arbitrary graph (its ``method``), or
* the derived side of the failing link on one edge of an arbitrary graph (the ledger's ``corrected_latex``,
  equal to the derivation by construction), when it is written in the paper's symbols (no coordinates, no
  roots).

Anything else is listed with the reason no correction is shown (a rewriting the prover cannot confirm is not
shown). Whether a slip changes a conclusion is read from the ledger too: the claims (or proof steps) that the
conclusion rests on (:data:`CONCLUSION_RESTS_ON`) and their verdicts. Everything is read from the ledger.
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
    structural_prefix: str = "symbolic proof"   #: methods of the structural prover (analysis.structural)


ERRATUM_RULE = ErratumRule()
#: the theorem whose proof prints an equation -> the potential of its hypotheses (as proofs_numeric.assessment.assessment)
_SCOPE_POTENTIAL = {"V_dot_conn": "log_barrier", "potential_constr": "log_barrier"}

#: slip -> (what the paper's conclusion needs of it, the claims or ``theorem:step`` ids whose verdicts show
#: that need is met by the corrected form). "No" is said only when every one of them is PROVED (valid).
CONCLUSION_RESTS_ON = {
    "K_ij": ("the proof uses only K_ij > 0, and ds_ij/dd_ij > 0", ("K_ij_positive",)),
    "beta": ("the proof uses only o_mu_ij = (X_j - X_i)/mu_ij (eq. after (sij_dot)), never beta_ij",
             ("eq:mu_dot",)),
    "state_z_dot": ("the theta-part of dV/dt is still 0 with the corrected derivative", ("eq:v_dot_expres",)),
    "term_1_1": ("summed over agents, the first term of dV/dt is still <= 0",
                 ("eq:term_1_1~agent_sum", "eq:V_dot_final~agent_sum")),
    "term_1": ("summed over agents, the first term of dV/dt is still <= 0",
               ("eq:term_1~agent_sum", "eq:V_dot_final~agent_sum")),
    "term_2": ("the sum of H_ij K_ij is still >= 0: H_ij >= 0 and K_ij = ds_ij/dd_ij > 0",
               ("H_ij_nonneg", "K_ij_positive")),
    "V_dot_final": ("both terms of the corrected dV/dt are <= 0, so dV/dt <= 0 stands",
                    ("eq:V_dot_final~agent_sum", "theorem1:T1.1")),
    "E_i": ("the case analysis on E_i is not needed: at a finite state H_ij K_ij = 0 already forces e_ij = 0",
            ("theorem1:T1.5",)),
}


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
    """(reading label, latex, method, ref) of a re-reading proved equal by structure under the paper's readings."""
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


def _verdicts(ledger: Ledger) -> dict:
    """id -> (kind, verdict): claim id -> ("claim", claim-level verdict), ``theorem:step`` -> ("step", step
    verdict: valid / invalid / unverified)."""
    out = {c.id: ("claim", c.verdict) for c in ledger.claims}
    for t in ledger.theory.get("theorems", []):
        for s in t.get("steps", []):
            out[f"{t.get('id', '')}:{s.get('step', '')}"] = ("step", str(s.get("verdict", "")))
    return out


def _conclusion(label: str, verdicts: dict) -> str:
    """Whether the slip changes a conclusion, from the verdicts of what the conclusion rests on."""
    if label not in CONCLUSION_RESTS_ON:
        return "Not assessed: the toolkit records no claim that this conclusion rests on."
    need, ids = CONCLUSION_RESTS_ON[label]
    got = [(i, *verdicts.get(i, ("step" if i.startswith(("theorem", "lemma")) else "claim", ""))) for i in ids]
    ok = all(v in ("PROVED", "valid") for _, _, v in got)
    # a step is named by its id (T1.5 names Theorem 1 already), a claim by its id
    shown = "; ".join(f"{kind} {i.split(':', 1)[1] if kind == 'step' and ':' in i else i} "
                      f"{v or 'not in the ledger'}" for i, kind, v in got)
    return (f"No: {need} ({shown})." if ok else
            f"Not decided: {need}, but the ledger does not prove it ({shown}).")


_SCOPE_AT = "arbitrary graph, "


def _methods(method: str) -> str:
    """The method of each link, said once each; links proved the same way at different scopes (any inputs, the
    closed loop) are said as one method with both scopes."""
    ms = list(dict.fromkeys(m.strip() for m in method.split("; ") if m.strip()))
    heads = {m.rsplit(_SCOPE_AT, 1)[0] for m in ms if _SCOPE_AT in m}
    if len(ms) > 1 and len(heads) == 1 and all(_SCOPE_AT in m for m in ms):
        return heads.pop() + _SCOPE_AT + ", then ".join(m.rsplit(_SCOPE_AT, 1)[1] for m in ms)
    return "; ".join(ms)


def erratum(ledger: Ledger, claim_anchors: dict, *, rule: ErratumRule = ERRATUM_RULE) -> tuple:
    """The numbered entries, one per printed equation of the paper whose claim is a slip (registry order)."""
    by_label = _entries(ledger)
    verdicts = _verdicts(ledger)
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
            method = _methods(method)
            why = why or ("it holds " + ref[ref.index("with"):] if "with" in ref else f"it holds as {ref}")
        else:
            e, tex = _derived_side(label, es, rule)
            if tex and len(tex) <= rule.max_latex_chars and not any(f in tex for f in rule.foreign):
                lhs = printed.split("=")[0].strip() if "=" in printed and ",\\ " not in printed else ""
                corrected = f"{lhs} = {tex}" if lhs else tex
                method = (f"the derivation itself ({e.get('corrected_side', '')}), computed for one edge of an "
                          "arbitrary graph, so equal to it by construction")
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
            _conclusion(label, verdicts), not_shown))
    return tuple(out)


__all__ = ["CONCLUSION_RESTS_ON", "ERRATUM_RULE", "ErratumEntry", "ErratumRule", "erratum"]
