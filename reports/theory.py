"""The theorem-level views of the report, read from the ledger's theorem-level sections.

Everything here is a lookup in the ledger (``theorems``, ``claims[].claim_verdict``, ``findings_by_tier``,
``readings``, ``implicit_hypotheses``, ``root_causes``, ``repairs``): the report states the ledger's verdicts,
tiers and links, it never re-derives one. A section or key the ledger lacks is said in the cell
(:data:`MISSING`), not guessed. The only computations are the consistency checks of
:func:`consistency_warnings`, which compare what the ledger states in two places and speak only on a
mismatch.
"""
from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, replace

from .carrier import carrier, step_anchor
from .ledger import VERDICTS, Ledger
from .math import latex_mathml, printed_latex
from .text import fmt_params, fmt_value, method_words, slug

#: said in a cell whose key the ledger lacks
MISSING = "not in the ledger"


@dataclass(frozen=True)
class Link:
    """A text with the anchor it links to ('' when the target is not in the report)."""

    text: str
    anchor: str = ""
    short: str = ""        #: a whole short phrase for a table cell ('' when ``text`` is short already)


@dataclass(frozen=True)
class TheoremRow:
    """One row of the first-screen table: a theorem or lemma (its statement) or a simulation claim."""

    kind: str              #: "theorem" or "simulation"
    id: str
    anchor: str            #: the details (theorem section or claim section)
    location: str
    statement: str
    verdict: str
    tiers: tuple           #: of Link: the tier of each claim the statement's verdict rests on (to the claim)
    broken: tuple          #: of Link (the broken proof steps)
    causes: tuple          #: of Link: one line per broken step (its failed implicit hypotheses)
    repairs: tuple         #: of (Link to the repair, verdict, what it changes, its statement)
    counts: tuple          #: of (Link to the claim, reports.carrier.Carrier): what carries each claim's verdict
    note: str = ""


@dataclass(frozen=True)
class Counterexample:
    claim: Link
    checker: str
    params: str
    reason: str


@dataclass(frozen=True)
class StepView:
    anchor: str
    step: str
    text: str
    premises: tuple        #: of Link (steps or hypotheses)
    conclusion: str
    role: str
    verdict: str           #: valid | invalid | unverified
    method: str
    observed: str          #: the conclusion's observed verdict ('' when none)
    premise_status: str
    implicit: tuple        #: of Link
    evidence: tuple        #: of Link (claims)
    counterexamples: tuple #: of Counterexample
    note: str


@dataclass(frozen=True)
class RepairView:
    anchor: str
    id: str
    theorem: str
    repairs: str           #: "statement" or the step it repairs
    change: str
    statement: str
    hypotheses: tuple
    verdict: str
    evidence: tuple        #: of (params, verdict, samples, summary, witness)
    followed_by: Link | None
    claim: Link


@dataclass(frozen=True)
class TheoremView:
    anchor: str
    id: str
    location: str
    statement: str
    hypotheses: tuple      #: of (anchor, id, text)
    verdict: str
    per_claim: tuple       #: of (Link, verdict)
    broken: tuple          #: of Link
    note: str
    steps: tuple           #: of StepView
    repairs: tuple         #: of RepairView


@dataclass(frozen=True)
class Formula:
    """One equation form: its LaTeX source and MathML ('' when it could not be converted)."""

    label: str
    ref: str
    latex: str
    mathml: str
    verdicts: tuple = ()   #: ((potential, convention, verdict), ...) from the ledger's equations


@dataclass(frozen=True)
class CorrectedForm:
    """The corrected form of a failing link, as the ledger's equation entry carries it (computed by the
    analysis layer from the model: the derived side of the link); ``latex`` '' when the ledger has none,
    ``domain`` then says why."""

    potential: str
    convention: str
    link: str              #: the failing link, "derived side = printed side"
    side: str              #: the name of the derived side
    latex: str
    mathml: str
    domain: str
    lines: tuple = ()      #: the LaTeX cut between summands for the page (the ledger's; else (latex,))


@dataclass(frozen=True)
class Correction:
    anchor: str
    claim: Link
    label: str
    ref: str
    note: str              #: what is wrong, as the ledger's equation entry says
    printed: Formula
    readings: tuple        #: Formula of each reading ``label~...`` the ledger checked (with its verdicts)
    derived: tuple         #: (model, name, latex, mathml) of the ledger's derivation named like the label
    corrected: tuple = ()  #: of CorrectedForm, one per distinct corrected form of the not_equal entries


@dataclass(frozen=True)
class ReadingView:
    anchor: str
    id: str
    location: str
    text: str
    options: tuple         #: of (name, description)
    claims: tuple          #: of (Link, (verdict per option...), depends_on_reading)


@dataclass(frozen=True)
class ImplicitView:
    anchor: str
    id: str
    statement: str
    used_by: tuple         #: of Link (steps)
    checks: tuple          #: of (instance, holds, method, detail)


@dataclass(frozen=True)
class CauseBlock:
    """One closed-form root cause: scalar entries, and tables for lists of objects."""

    anchor: str
    key: str
    entries: tuple         #: of (name, value-text)
    tables: tuple          #: of (title, columns, rows)


@dataclass(frozen=True)
class TieredFinding:
    tier: str
    text: str
    link: Link


@dataclass(frozen=True)
class Theory:
    """The theorem-level part of the report (empty tuples and a note per missing section)."""

    rows: tuple                      #: of TheoremRow (the first-screen table)
    findings: tuple                  #: of TieredFinding, fatal first
    tier_counts: tuple               #: ((tier, n), ...) as the ledger states them
    theorems: tuple                  #: of TheoremView
    corrections: tuple               #: of Correction
    repairs: tuple                   #: of RepairView (every repair)
    readings: tuple                  #: of ReadingView
    implicit: tuple                  #: of ImplicitView
    causes: tuple                    #: of CauseBlock
    missing: tuple                   #: names of the theorem-level sections the ledger lacks
    warnings: tuple                  #: consistency defects (empty for a consistent ledger)
    tiers_paper: tuple = ()          #: ((tier, n), ...) over the paper's claims (``tier_counts_by_origin``)
    tiers_proposal: tuple = ()       #: the same over the toolkit's proposals
    proposal_findings: tuple = ()    #: of TieredFinding: the proposals' findings (``proposal_findings_by_tier``)


#: the mechanisms of proofs_numeric.equilibria.root_causes.MECHANISMS in plain words (the ledger stores their names)
MECHANISM_PHRASES = {
    "infeasible_lambda": "lambda below the feasibility threshold lambda*_N",
    "spurious_critical_point": "the log barrier's spurious critical points (certified in the root causes)",
    "saturation_drift": "s_ij saturated at a bound while d_ij drifts",
    "finite_state": "a finite counterexample",
}
#: the implicit hypotheses in plain words (for a table cell; the full check is in its section)
IMPLICIT_PHRASES = {
    "V_radially_unbounded": "V's sublevel sets are unbounded (V is invariant under translating every agent)",
    "d_bounded": "some d_ij grows without bound",
    "join_potential_finite": "a joining edge's potential is infinite (at mu = r)",
    "hessian_nonsingular": "the field's Hessian can be singular",
    "P_function_of_e_only": "the log barrier depends on mu_ij, not on e_ij only",
}
#: checkers in words, for the body of the report (their module names stay in the appendix)
CHECKER_NAMES = {"proofs_numeric.searches.campaign": "falsification campaign", "proofs_numeric.equilibria.stationary":
                 "stationary-point search", "traces": "trace checks on simulations", "scale": "runs at scale",
                 "analysis.checks": "printed equation vs derivation", "proofs_numeric.equilibria.feasibility":
                 "feasibility search", "hypothesis": "property-based search", "properties": "property-based search",
                 "analysis.bound_checks": "symbolic bound check", "analysis.structured": "structural prover",
                 "proofs_numeric.proofs": "written-out proof", "proofs_numeric.proofs.certificates":
                 "interval certificate", "compose": "composed proof", "pointwise": "pointwise check",
                 "simulation_section": "simulation of the paper's set-up"}


def checker_words(name: str) -> str:
    """A checker in words: :data:`CHECKER_NAMES`, else the last part of a module path (never the path)."""
    name = str(name)
    return CHECKER_NAMES.get(name) or name.rsplit(".", 1)[-1].replace("_", " ")

#: where each mechanism's closed form is in the root-causes section
_CAUSE_ANCHORS = {"infeasible_lambda": "cause-feasibility", "spurious_critical_point": "cause-log-barrier-critical-points"}

#: first-screen findings order (docs/ledger.md, "Tiers")
TIER_ORDER = ("fatal", "proof gap", "slip", "not reproduced")
#: every tier, in the order the counts are said
ALL_TIERS = TIER_ORDER + ("none", "n/a")


#: the tiers said of the toolkit's proposals: the ledger's words are about the paper ("fatal" is a statement refuted
#: under its own hypotheses), and of a proposal they would tell a reader that the paper fails where only the
#: toolkit's own repair did
PROPOSAL_TIER_WORDS = {"fatal": "refuted by a witness", "proof gap": "resting on an unproved step",
                       "slip": "with a printed slip", "none": "no finding"}


def _tier_items(counts: dict, words: dict | None = None) -> tuple:
    words = words or {}
    return tuple((words.get(t, t), counts[t]) for t in ALL_TIERS + tuple(sorted(set(counts) - set(ALL_TIERS)))
                 if counts.get(t))


def _slug(s: str) -> str:
    return slug(s)


class _Index:
    """Anchors of the report's targets: claims, steps, hypotheses, implicit hypotheses, repairs."""

    def __init__(self, ledger: Ledger, claim_anchors: dict):
        self.claims = claim_anchors
        th = ledger.theory
        self.steps = {}          # "theorem:step" -> anchor
        self.bare = {}           # "step" -> [anchor, ...]
        for t in th.get("theorems", []):
            for st in t.get("steps", []):
                a = step_anchor(t["id"], st["step"])
                self.steps[f"{t['id']}:{st['step']}"] = a
                self.bare.setdefault(st["step"], []).append(a)
        self.implicit = {h.get("id", ""): f"implicit-{_slug(str(h.get('id', '')))}"
                         for h in th.get("implicit_hypotheses", [])}
        self.repairs = {r["repair"]: f"repair-{_slug(r['repair'])}" for r in th.get("repairs", [])}
        self.causes = {f"cause-{_slug(k)}" for k in th.get("root_causes", {})}

    def claim(self, cid: str) -> Link:
        return Link(cid, self.claims.get(cid, ""))

    def step(self, ref: str, theorem: str = "") -> Link:
        """``theorem:step`` or a bare step id (resolved in ``theorem`` first, else when unique)."""
        if ref in self.steps:   # a step id unique across the theorems (T2.2) needs no "theorem2:" in front
            bare = ref.split(":", 1)[1]
            unique = ref.startswith(f"{theorem}:") or len(self.bare.get(bare, [])) == 1
            return Link(bare if unique else ref, self.steps[ref])
        if f"{theorem}:{ref}" in self.steps:
            return Link(ref, self.steps[f"{theorem}:{ref}"])
        hits = self.bare.get(ref, [])
        return Link(ref, hits[0] if len(hits) == 1 else "")


def _counts(cv: dict) -> tuple:
    return tuple((k, n) for k, n in (cv.get("counts") or {}).items() if n)


def _params(p) -> str:
    return fmt_params(p) if isinstance(p, dict) else str(p)


def _plain(text: str) -> str:
    """sympy's spellings in words: ``oo`` is infinity."""
    return re.sub(r"(?<![A-Za-z_])-oo(?![A-Za-z_])", "-\u221e", re.sub(r"(?<![A-Za-z_])oo(?![A-Za-z_])", "\u221e", text))


#: a Python list of quoted strings in a ledger sentence ("['theorem1:T1.3', 'theorem1:T1.2']")
_QUOTED_LIST = re.compile(r"\[('[^'\]]*'(?:, '[^'\]]*')*)\]")


def _step_lists(text: str) -> str:
    """A list of step refs in words: "['theorem1:T1.3', 'theorem1:T1.2']" -> "T1.3, T1.2" (the step ids name
    their theorem already)."""
    return _QUOTED_LIST.sub(lambda m: ", ".join(re.sub(r"^[a-z]+\d*:(?=[A-Z]\d)", "", x.strip("'"))
                                                for x in m.group(1).split(", ")), str(text))


def _failed_implicit(step: dict, implicit: dict, idx: _Index) -> list:
    """The step's implicit hypotheses whose checks fail, one Link each ("id fails on instances: detail")."""
    out = []
    for hid in step.get("implicit", []):
        h = implicit.get(hid)
        if h is None:
            out.append(Link(f"{hid}: {MISSING}"))
            continue
        bad = [c for c in h.get("checks", []) if c.get("holds") is False]
        if bad:
            # the instances are in the implicit-hypotheses section; the line keeps the first failure's detail
            out.append(Link(f"{hid} fails: {_plain(str(bad[0].get('detail', '')))}", idx.implicit.get(hid, ""),
                            IMPLICIT_PHRASES.get(hid, f"{hid} fails")))
    return out


def _cause_links(refs, steps_by_ref: dict, implicit: dict, idx: _Index, theorem: str) -> tuple:
    out = []
    for ref in refs:
        st = steps_by_ref.get(ref)
        label = idx.step(ref, theorem).text
        if st is None:
            out.append(Link(f"{label}: step {MISSING}"))
            continue
        fails = _failed_implicit(st, implicit, idx)
        mech = [m for m in st.get("mechanisms") or [] if isinstance(m, list) and len(m) == 3]
        if mech and mech[0][0] != "finite_state":   # the cause the witnesses charged to the step exhibit (checked per witness by the ledger)
            total = sum(int(m[1]) for m in mech)
            name, n, detail = mech[0]
            others = "; ".join(f"{k}: {MECHANISM_PHRASES.get(x, x)}" for x, k, _ in mech[1:])
            out.append(Link(f"{label}: {MECHANISM_PHRASES.get(name, name)} ({n} of {total} witnesses: {detail})"
                            + (f"; other witnesses {others}" if others else ""),
                            a if (a := _CAUSE_ANCHORS.get(name, "")) in idx.causes else idx.step(ref, theorem).anchor,
                            f"{label}: {MECHANISM_PHRASES.get(name, name)} ({n} of {total} witnesses)"))
        elif fails:
            out += [Link(f"{label}: {f.text}", f.anchor, f"{label}: {f.short}") for f in fails]
        elif st.get("counterexamples"):
            cx = st["counterexamples"][0]
            out.append(Link(f"{label}: counterexample from {cx.get('claim_id', '?')} ({cx.get('reason', '')})",
                            idx.step(ref, theorem).anchor, f"{label}: a counterexample from {cx.get('claim_id', '?')}"))
        else:
            out.append(Link(f"{label}: no root cause named in the ledger", idx.step(ref, theorem).anchor))
    return tuple(out)


def _repair_view(r: dict, idx: _Index) -> RepairView:
    ev = tuple((_params(e.get("params", {})), str(e.get("verdict", "")), e.get("samples", ""),
                str(e.get("summary", "")), str(e.get("witness") or "")) for e in r.get("evidence", []))
    nxt = r.get("followed_by")
    return RepairView(idx.repairs[r["repair"]], r["repair"], str(r.get("theorem", "")), str(r.get("repairs", "")),
                      str(r.get("change", "")), str(r.get("statement", "")),
                      tuple(str(h) for h in r.get("hypotheses", [])), r["verdict"], ev,
                      Link(nxt, idx.repairs.get(nxt, "")) if nxt else None, idx.claim(r["repair"]))


def _step_view(t: dict, st: dict, idx: _Index) -> StepView:
    hyp_ids = {h.get("id") for h in t.get("hypotheses", [])}
    prem = tuple(Link(p, f"hyp-{_slug(t['id'])}-{_slug(p)}") if p in hyp_ids else idx.step(p, t["id"])
                 for p in st.get("premises", []))
    cx = tuple(Counterexample(idx.claim(str(c.get("claim_id", ""))),
                              checker_words(c.get("checker", "")),
                              _params(c.get("params", {})), str(c.get("reason", "")))
               for c in st.get("counterexamples", []))
    return StepView(step_anchor(t["id"], st["step"]), st["step"], str(st.get("text", "")), prem,
                    str(st.get("conclusion", "")), str(st.get("role", "")), str(st.get("verdict", MISSING)),
                    method_words(st.get("method", "")), str(st.get("conclusion_observed", "")),
                    _step_lists(st.get("premise_status", "")),
                    tuple(Link(h, idx.implicit.get(h, "")) for h in st.get("implicit", [])),
                    tuple(idx.claim(c) for c in st.get("evidence", [])), cx, str(st.get("note", "")))


def _theorem_views(ledger: Ledger, idx: _Index, repairs: tuple) -> tuple:
    out = []
    for t in ledger.theory.get("theorems", []):
        sv = t["statement_verdict"]
        out.append(TheoremView(
            f"theorem-{_slug(t['id'])}", t["id"], str(t.get("location", "")), str(t.get("statement", "")),
            tuple((f"hyp-{_slug(t['id'])}-{_slug(str(h.get('id', '')))}", str(h.get("id", "")),
                   str(h.get("text", ""))) for h in t.get("hypotheses", [])),
            sv["verdict"], tuple((idx.claim(c), v) for c, v in (sv.get("per_claim") or {}).items()),
            tuple(idx.step(b, t["id"]) for b in sv.get("broken_steps", [])), str(sv.get("note", "")),
            tuple(_step_view(t, st, idx) for st in t.get("steps", [])),
            tuple(r for r in repairs if r.theorem == t["id"])))
    return tuple(out)


def _rows(ledger: Ledger, idx: _Index, theorems: tuple, repairs: tuple) -> tuple:
    th = ledger.theory
    claims = {c.id: c for c in ledger.claims}
    implicit = {h.get("id"): h for h in th.get("implicit_hypotheses", [])}
    steps_by_ref = {f"{t['id']}:{st['step']}": st for t in th.get("theorems", []) for st in t.get("steps", [])}
    rows = []
    for tv, t in zip(theorems, th.get("theorems", [])):
        sv = t["statement_verdict"]
        tiers, counts = [], []
        for link, _ in tv.per_claim:
            c = claims.get(link.text)
            tiers.append(Link(f"{c.tier or MISSING} ({c.id})", link.anchor) if c
                         else Link(f"claim {link.text} {MISSING}"))
            if c is not None:   # what carries the verdict (proof steps, charged witnesses, charged results)
                counts.append((link, carrier(c, steps_by_ref)))
        rows.append(TheoremRow(
            "theorem", tv.id, tv.anchor, tv.location, tv.statement, tv.verdict, tuple(tiers), tv.broken,
            _cause_links(sv.get("broken_steps", []), steps_by_ref, implicit, idx, t["id"]),
            tuple((Link(r.id, r.anchor), r.verdict, r.change, r.statement) for r in tv.repairs),
            tuple(counts), tv.note))
    for c in ledger.claims:
        if c.group != "simulation":
            continue
        cv = c.claim_verdict
        broken = tuple(idx.step(b) for b in cv.get("broken_steps", []))
        rows.append(TheoremRow(
            "simulation", c.id, idx.claims.get(c.id, ""), c.location, c.statement, c.verdict,
            (Link(c.tier or MISSING),), broken,
            _cause_links(cv.get("broken_steps", []), steps_by_ref, implicit, idx, "") if broken else (),
            (), ((idx.claim(c.id), carrier(c, steps_by_ref)),), str(cv.get("note", ""))))
    return tuple(rows)


def _findings(ledger: Ledger, idx: _Index, key: str = "findings_by_tier", words: dict | None = None) -> tuple:
    """``findings_by_tier`` (or ``key``) in tier order; each sentence links to the claim whose id it starts with.
    ``words``: the tier said as (:data:`PROPOSAL_TIER_WORDS` for the proposals)."""
    fb, words = ledger.theory.get(key, {}), words or {}
    ids = sorted((c.id for c in ledger.claims), key=len, reverse=True)   # longest id first: eq:X~y before eq:X
    out = []
    for tier in TIER_ORDER + tuple(t for t in fb if t not in TIER_ORDER):
        for text in fb.get(tier, []):
            cid = next((i for i in ids if text.startswith((f"{i} (", f"{i}:"))), "")
            out.append(TieredFinding(words.get(tier, tier), _step_lists(text), idx.claim(cid) if cid else Link("")))
    return tuple(out)


def _formula(label: str, ref: str, latex: str, verdicts=()) -> Formula:
    return Formula(label, ref, latex, latex_mathml(latex), tuple(verdicts))


def _corrections(ledger: Ledger, idx: _Index, derivations: tuple) -> tuple:
    """Every printed equation whose claim is a slip: the printed form, the readings the ledger checked, and
    the ledger's derivation of the same name (``K_ij`` -> ``K_ij = ds/dd``) for the equation's potential."""
    by_label: dict = {}
    for e in ledger.equations:
        by_label.setdefault(str(e.get("label", "")), []).append(e)
    out = []
    for c in ledger.claims:
        if c.tier != "slip" or not c.id.startswith("eq:") or "~" in c.id:
            continue
        label = c.id[3:]
        entries = by_label.get(label, [])
        first = entries[0] if entries else {}
        latex = str(first.get("latex") or printed_latex(label))
        verdicts = [(str(e.get("potential", "")), str(e.get("convention", "")), str(e.get("verdict", "")))
                    for e in entries]
        readings = tuple(
            _formula(lab, str(es[0].get("ref", "")), str(es[0].get("latex") or printed_latex(lab)),
                     [(str(e.get("potential", "")), str(e.get("convention", "")), str(e.get("verdict", "")))
                      for e in es])
            for lab, es in by_label.items() if lab.startswith(label + "~"))
        pots = {p for p, _, _ in verdicts}
        derived = []
        for d in derivations:
            if d.model.split("/")[-1] not in pots:
                continue
            for x in d.exprs:
                if x.name.split(" = ")[0] == label and x.rederived:
                    derived.append((d.model, x.name, x.latex, x.mathml))
            if derived:
                break
        out.append(Correction(f"correction-{_slug(label)}", idx.claim(c.id), label,
                              str(first.get("ref", c.location)), str(first.get("note", "")),
                              _formula(label, str(first.get("ref", "")), latex, verdicts), readings, tuple(derived),
                              _corrected_forms(entries)))
    return tuple(out)


def _corrected_forms(entries: list) -> tuple:
    """The corrected form of each not_equal entry (``corrected_latex``), identical forms said once; an entry
    without one gives a form with empty LaTeX whose domain says so."""
    out, seen = [], {}
    for e in entries:
        if e.get("verdict") != "not_equal":
            continue
        tex = str(e.get("corrected_latex") or "")
        key = (e.get("potential"), tex or e.get("convention"))
        if key in seen:   # the same form under another convention: said once, with both conventions
            k = seen[key]
            out[k] = replace(out[k], convention=f"{out[k].convention}, {e.get('convention', '')}")
            continue
        seen[key] = len(out)
        domain = str(e.get("corrected_domain") or "") if tex else (
            str(e.get("corrected_domain") or "") or f"the ledger carries no corrected form of this link ({MISSING})")
        out.append(CorrectedForm(str(e.get("potential", "")), str(e.get("convention", "")),
                                 str(e.get("corrected_link", "")), str(e.get("corrected_side", "")), tex,
                                 latex_mathml(tex) if tex else "", domain,
                                 tuple(str(x) for x in e.get("corrected_latex_lines") or []) or ((tex,) if tex else ())))
    return tuple(out)


def _readings(ledger: Ledger, idx: _Index) -> tuple:
    out = []
    for r in ledger.theory.get("readings", []):
        names = [str(o.get("name", "")) for o in r.get("options", [])]
        claims = tuple((idx.claim(cid), tuple(str((v.get("verdicts") or {}).get(n, MISSING)) for n in names),
                        bool(v.get("depends_on_reading")))
                       for cid, v in (r.get("claims") or {}).items())
        out.append(ReadingView(f"reading-{_slug(str(r.get('id', '')))}", str(r.get("id", "")),
                               str(r.get("location", "")), str(r.get("text", "")),
                               tuple((n, str(o.get("description", ""))) for n, o in zip(names, r.get("options", []))),
                               claims))
    return tuple(out)


def _implicit(ledger: Ledger, idx: _Index) -> tuple:
    return tuple(ImplicitView(
        idx.implicit.get(h.get("id", ""), ""), str(h.get("id", "")), str(h.get("statement", "")),
        tuple(idx.step(s) for s in h.get("used_by", [])),
        tuple((str(c.get("instance", "")), c.get("holds"), method_words(c.get("method", "")),
               method_words(c.get("detail", "")))
              for c in h.get("checks", [])))
        for h in ledger.theory.get("implicit_hypotheses", []))


def _scalar(v) -> bool:
    return v is None or isinstance(v, (str, int, float, bool))


def _causes(ledger: Ledger) -> tuple:
    out = []
    for key, val in ledger.theory.get("root_causes", {}).items():
        entries, tables = [], []
        items = val if isinstance(val, list) else [val]
        if isinstance(val, dict):
            entries = [(k, fmt_value(v)) for k, v in val.items() if _scalar(v)]
            items = [v for v in val.values() if isinstance(v, list)]
            items = items[0] if len(items) == 1 else []
        if items and all(isinstance(x, dict) for x in items):
            cols = [k for k in items[0] if _scalar(items[0][k])]
            if len(items) > 1:   # a value shared by every row is said once, above the table
                same = [k for k in cols if all(x.get(k) == items[0][k] for x in items)]
                entries += [(k, fmt_value(items[0][k])) for k in same]
                cols = [k for k in cols if k not in same]
            nested = [k for k in items[0] if isinstance(items[0][k], list)]
            rows = [tuple(fmt_value(x.get(k)) for k in cols)
                    + tuple(f"{len(x.get(k) or [])} ({sum(bool(p.get('certified')) for p in x.get(k) or [] if isinstance(p, dict))} certified)"
                            for k in nested) for x in items]
            tables.append((key, tuple(cols) + tuple(nested), tuple(rows)))
        explains = [f"{x.get('step')} ({x.get('hypothesis')} fails)"
                    for x in ledger.theory.get("root_cause_steps", {}).get(key, []) if isinstance(x, dict)]
        if explains:  # the proof steps this cause explains (the ledger's join of its hypothesis and the steps)
            entries.insert(0, ("explains", "; ".join(explains)))
        out.append(CauseBlock(f"cause-{_slug(key)}", key, tuple(entries), tuple(tables)))
    return tuple(out)


def consistency_warnings(ledger: Ledger) -> tuple:
    """Defects only: two statements of the ledger that disagree (never a difference of counting)."""
    th, out = ledger.theory, []
    claims = {c.id: c for c in ledger.claims}
    if "tier_counts" in th:
        mine = Counter(c.tier for c in ledger.claims if c.tier)
        stated = {k: v for k, v in th["tier_counts"].items() if v}
        if dict(mine) != stated:
            out.append(f"tier_counts {stated} disagree with the claims' tiers {dict(mine)}")
    for t in th.get("theorems", []):
        for cid, v in (t["statement_verdict"].get("per_claim") or {}).items():
            c = claims.get(cid)
            if c is None:   # a claim left out of the run is recorded with a non-verdict ("none"): no defect
                if v in VERDICTS:
                    out.append(f"{t['id']}: per_claim gives {cid} the verdict {v}, but the ledger lists no such claim")
            elif c.verdict != v:
                out.append(f"{t['id']}: per_claim says {cid} is {v}, the claim's verdict is {c.verdict}")
    for c in ledger.claims:
        n = c.claim_verdict.get("counts")   # the raw results, before attribution (docs/ledger.md)
        if n and sum(n.values()) != len(c.results):
            out.append(f"{c.id}: claim_verdict.counts ({sum(n.values())}) do not match its {len(c.results)} results")
    return tuple(out)


def build_theory(ledger: Ledger, claim_anchors: dict, derivations: tuple) -> Theory:
    """The theorem-level views; ``claim_anchors``: claim id -> anchor of its detail section."""
    idx = _Index(ledger, claim_anchors)
    by_origin = ledger.theory.get("tier_counts_by_origin") or {}
    repairs = tuple(_repair_view(r, idx) for r in ledger.theory.get("repairs", []))
    theorems = _theorem_views(ledger, idx, repairs)
    missing = tuple(k for k in ("theorems", "tier_counts", "findings_by_tier", "readings", "implicit_hypotheses",
                                "root_causes", "repairs") if k not in ledger.theory)
    return Theory(_rows(ledger, idx, theorems, repairs), _findings(ledger, idx),
                  tuple(ledger.theory.get("tier_counts", {}).items()), theorems,
                  _corrections(ledger, idx, derivations), repairs, _readings(ledger, idx),
                  _implicit(ledger, idx), _causes(ledger), missing, consistency_warnings(ledger),
                  _tier_items(by_origin.get("paper", {})),
                  _tier_items(by_origin.get("proposal", {}), PROPOSAL_TIER_WORDS),
                  _findings(ledger, idx, "proposal_findings_by_tier", PROPOSAL_TIER_WORDS))


__all__ = [
    "MISSING",
    "PROPOSAL_TIER_WORDS",
    "TIER_ORDER",
    "CorrectedForm",
    "Correction",
    "Link",
    "StepView",
    "TheoremRow",
    "TheoremView",
    "Theory",
    "build_theory",
    "checker_words",
    "consistency_warnings",
    "step_anchor",
]
