"""The report's single source: a renderer-neutral document built from a :class:`~reports.ledger.Ledger`.

Both renderings (:mod:`reports.html`, :mod:`reports.latex`) read only this object, so the HTML and the PDF
carry the same content. Figures are attached later by :mod:`reports.render` (they need matplotlib; every
trajectory they draw was saved by the ledger run, nothing is simulated here).
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from .carrier import Carrier, carrier, uncarried
from .erratum import ERRATUM_RULE, erratum
from .ledger import EQUATION_VERDICTS, VERDICTS, ClaimRecord, Ledger
from .math import ModelDerivation, latex_mathml, printed_latex, typeset_derivations
from .text import fmt_params, fmt_value, phrase, slug
from .theory import Theory, build_theory
from .truth import bottom_line, thresholds, trapping_classes


@dataclass(frozen=True)
class Row:
    """One ledger-table row: one claim and one parameter set."""

    anchor: str          #: id of the result's subsection
    claim_anchor: str
    claim_id: str
    location: str
    statement: str
    params: str
    verdict: str
    evidence: str
    group: str = ""


@dataclass(frozen=True)
class CheckerView:
    kind: str
    checker: str
    method: str
    summary: str
    samples: int
    domain: str
    reason: str
    tolerances: tuple        #: ((name, value-text), ...)
    witness: tuple           #: scalar witness entries ((name, value-text), ...)
    scenario: str            #: TOML text or path of a replayable scenario, '' if none
    rerun: str
    check: str
    details: tuple           #: scalar detail entries ((name, value-text), ...)
    series: dict             #: numeric series from details, name -> list[float] (for figures)
    tolerance_values: dict = field(default_factory=dict)   #: numeric tolerances, name -> float (for bounds)
    params: dict = field(default_factory=dict)             #: the verdict's parameter set (JSON values)


@dataclass(frozen=True)
class ResultView:
    anchor: str
    params: str
    verdict: str
    summary: str
    checkers: tuple
    figures: list = field(default_factory=list)  #: filled by reports.render (mutable on purpose)
    notes: list = field(default_factory=list)    #: why a figure is missing (filled by reports.render)
    raw_params: dict = field(default_factory=dict)   #: the parameter set as in the ledger (to match artifacts)


@dataclass(frozen=True)
class ClaimSection:
    anchor: str
    id: str
    location: str
    statement: str
    hypotheses: tuple
    group: str
    results: tuple
    verdict: str = ""          #: claim-level (recorded, or the fold of the results)
    figures: list = field(default_factory=list)   #: witness figures (filled by reports.render)
    notes: list = field(default_factory=list)


@dataclass(frozen=True)
class ClaimRow:
    """One row of the first-screen table: one claim, its claim-level verdict and its results counted."""

    anchor: str
    id: str
    location: str
    statement: str
    tier: str
    verdict: str
    computed: bool             #: verdict folded from the results (the ledger records none)
    counts: tuple              #: ((verdict, n), ...) over the claim's results, non-zero only
    n_results: int
    evidence: str              #: the summary of a result with the claim's verdict
    evidence_short: str = ""   #: the same, cut to one line of the first-screen table
    origin: str = "paper"      #: "paper" or the kind of toolkit proposal (repair, reading, extra)
    n_not_charged: int = 0     #: results kept as evidence, not folded into the verdict (the ledger's)
    carrier: Carrier | None = None   #: what carries the verdict (reports.carrier): the cell leads with it


@dataclass(frozen=True)
class ClaimGroup:
    title: str
    rows: tuple


@dataclass(frozen=True)
class Finding:
    """One sentence of the findings list, with its severity tier and the claim it links to."""

    tier: str
    rank: int
    anchor: str
    claim_id: str
    text: str


@dataclass(frozen=True)
class EquationView:
    anchor: str
    label: str
    ref: str
    potential: str
    convention: str
    verdict: str
    method: str
    note: str
    latex: str                 #: the paper's LaTeX ('' when the label is unknown)
    failing: tuple             #: dicts of the not_equal / undecided checks
    n_checks: int
    mathml: str = ""           #: the printed LaTeX as MathML ('' when it could not be converted)


@dataclass(frozen=True)
class FigureGroup:
    """A reproduced paper figure (several panels) or another set of figures with one caption."""

    anchor: str
    title: str
    caption: str
    figures: tuple             #: of reports.figures.Figure
    notes: tuple = ()          #: numbers shown beside the panels ((name, value-text), ...)
    comparisons: tuple = ()    #: of reports.paperfigs.Comparison (item, paper, ours, outcome)


@dataclass
class Report:
    """Everything both renderings show (figure lists are filled in by :mod:`reports.render`)."""

    title: str
    source: str
    synthetic: bool
    claim_counts: dict         #: claim-level verdicts over the paper's own claims (origin "paper")
    counts: dict               #: over (claim, parameter set) results of the paper's own claims
    n_paper_claims: int
    extra_counts: dict         #: claim-level verdicts of the comparisons (group "extra")
    count_warning: str
    groups: tuple              #: of ClaimGroup (the first-screen table)
    findings: tuple            #: of Finding, most severe first
    tier_source: str           #: "ledger" or how the tiers were derived
    rows: tuple
    claims: tuple
    equations: tuple
    equation_counts: dict
    derivations: tuple         #: of ModelDerivation
    manifest: tuple            #: ((name, value-text), ...)
    rerun: str
    paper_figures: list = field(default_factory=list)    #: of FigureGroup
    figure_notes: list = field(default_factory=list)     #: why a figure is missing
    artifact_notes: tuple = ()                           #: what the ledger run could not save
    theory: Theory | None = None                         #: the theorem-level views (reports.theory)
    warnings: tuple = ()                                 #: consistency defects of the ledger (real ones only)
    scale: object = None                                 #: reports.scale.ScaleView (set by reports.render)
    #: claim-level verdicts of the toolkit's proposals, per kind: "repair", "reading", "extra" -> {verdict: n}
    proposal_counts: dict = field(default_factory=dict)
    bottom_line: object = None         #: reports.truth.BottomLine (what is false, what holds, what is open)
    thresholds: tuple | None = None    #: reports.truth.ThresholdRow rows; None when the ledger has none
    trapping: tuple | None = None      #: reports.truth.TrappingRow rows; None when the ledger has none
    erratum: tuple = ()                #: reports.erratum.ErratumEntry, numbered
    phase_figure: object = None        #: reports.figures.Figure of lambda*(N), lambda_c(N) (set by reports.render)
    trapping_figures: list = field(default_factory=list)  #: one Figure per trapping class (set by reports.render)

    @property
    def erratum_rule(self):
        return ERRATUM_RULE

    @property
    def witnessed_claims(self) -> list:
        return [c for c in self.claims if c.figures or c.notes]


class _Anchors:
    """Unique, HTML- and LaTeX-label-safe ids."""

    def __init__(self):
        self.used: set[str] = set()

    def __call__(self, prefix: str, text: str) -> str:
        base = f"{prefix}-{slug(text)}"
        a, k = base, 2
        while a in self.used:
            a, k = f"{base}-{k}", k + 1
        self.used.add(a)
        return a


def _is_series(v) -> bool:
    return (isinstance(v, list) and len(v) >= 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v))


_WITNESS_SPECIAL = ("scenario", "scenario_toml", "rerun", "check")


def _checker_view(v: dict) -> CheckerView:
    ev = v.get("evidence", {}) or {}
    wit = ev.get("witness", {}) or {}
    det = ev.get("details", {}) or {}
    return CheckerView(
        kind=v.get("kind", ""), checker=str(v.get("checker", "")), method=str(ev.get("method", "")),
        summary=str(ev.get("summary", "")), samples=int(ev.get("samples", 0) or 0), domain=str(ev.get("domain", "")),
        reason=str(ev.get("reason", "")),
        tolerances=tuple((k, fmt_value(x)) for k, x in (ev.get("tolerances", {}) or {}).items()),
        witness=tuple((k, fmt_value(x)) for k, x in wit.items() if k not in _WITNESS_SPECIAL),
        scenario=str(wit.get("scenario_toml") or wit.get("scenario") or ""), rerun=str(wit.get("rerun", "") or ""),
        check=str(wit.get("check", "") or ""),
        details=tuple((k, fmt_value(x)) for k, x in det.items() if not _is_series(x)),
        series={k: [float(y) for y in x] for k, x in det.items() if _is_series(x)},
        tolerance_values={k: float(x) for k, x in (ev.get("tolerances", {}) or {}).items()
                          if isinstance(x, (int, float)) and not isinstance(x, bool)},
        params=dict(v.get("params", {}) or {}),
    )


def _claim_section(c: ClaimRecord, anchors: _Anchors) -> ClaimSection:
    ca = anchors("claim", c.id)
    results = tuple(
        ResultView(anchors(ca, f"r{k}"), fmt_params(r.params), r.verdict, r.summary,
                   tuple(_checker_view(v) for v in r.verdicts), raw_params=r.params)
        for k, r in enumerate(c.results))
    return ClaimSection(ca, c.id, c.location, c.statement, c.hypotheses, c.group, results, c.verdict)


def _equation_view(e: dict, anchors: _Anchors) -> EquationView:
    checks = e.get("checks", []) or []
    failing = tuple(chk for chk in checks if chk.get("verdict") != "equal")
    label = str(e.get("label", ""))
    latex = str(e.get("latex") or printed_latex(label))
    return EquationView(anchors("eq", f"{label}-{e.get('potential', '')}-{e.get('convention', '')}"), label,
                        str(e.get("ref", "")), str(e.get("potential", "")), str(e.get("convention", "")),
                        e["verdict"], str(e.get("method", "")), str(e.get("note", "")), latex,
                        failing, len(checks), latex_mathml(latex))


@dataclass(frozen=True)
class FirstScreen:
    evidence_chars: int = 150   #: one-line evidence in the claim table (HTML and PDF)


FIRST_SCREEN = FirstScreen()
#: first-screen table sections, in order: (title, groups)
#: (title, groups, origins): the paper's claims first, then the toolkit's proposals, each labelled as one
TABLE_GROUPS = (("Theorems, lemma and their proof steps", ("theorem1", "theorem2", "lemma1"), ("paper",)),
                ("Simulation claims (Sec. V)", ("simulation",), ("paper",)),
                ("Bounds used by the proofs", ("bounds",), ("paper",)),
                ("Printed equations", ("equations",), ("paper",)),
                ("Proposal (toolkit): repaired statements, not the paper's", ("theorem1", "theorem2", "lemma1"),
                 ("repair",)),
                # candidates, not survivors: a FALSIFIED one (e.g. the threshold lowered to the bracket's lower
                # end) shows where the line is, so the heading does not call them surviving
                (("Proposal (toolkit): candidate statements of what is true (a FALSIFIED one marks the limit), "
                  "not the paper's"),
                 ("theorem1", "theorem2", "lemma1"), ("proposal",)),
                ("Proposal (toolkit): re-readings of printed equations (evidence under the printed equation)",
                 ("equations",), ("reading",)),
                ("Comparisons (not claims of the paper)", ("extra",), ("extra",)))
#: how each kind of proposal is named on the page
PROPOSAL_NAMES = {"repair": "repaired statements", "proposal": "candidate true statements",
                  "reading": "re-readings of printed equations",
                  "extra": "comparisons"}


@dataclass(frozen=True)
class DerivedTiers:
    """Severity tiers when the ledger records none: from the claim's group and location (documented rule).

    A claim whose location names the theorem or lemma itself is its statement; the other claims of those
    groups are proof steps; then simulation claims, bounds, printed-equation slips, comparisons.
    """

    statement_prefixes: tuple = ("Theorem", "Lemma")
    order: tuple = ("theorem statement", "proof step", "simulation claim", "bound", "equation slip", "comparison")

    def tier(self, c: ClaimRecord) -> str:
        if c.group in ("theorem1", "theorem2", "lemma1"):
            return "theorem statement" if c.location.startswith(self.statement_prefixes) else "proof step"
        return {"simulation": "simulation claim", "bounds": "bound", "equations": "equation slip"}.get(
            c.group, "comparison")

    def rank(self, tier: str) -> int:
        return self.order.index(tier) if tier in self.order else len(self.order)


DERIVED_TIERS = DerivedTiers()
#: recorded tiers of the theorem-level ledger, most severe first (unknown tiers sort after these)
RECORDED_TIER_ORDER = ("fatal", "proof gap", "slip")


def _counts(verdicts) -> dict:
    c = Counter(verdicts)
    return {k: c.get(k, 0) for k in VERDICTS}


def carrying_evidence(c: ClaimRecord) -> str:
    """The evidence that carries the claim's verdict: the valid step behind a PROVED that covers every set,
    the witnesses of other claims behind a FALSIFIED none of its own results carries, else the summary of a
    result with the claim's verdict."""
    cv = c.claim_verdict
    if c.verdict == "PROVED" and cv.get("proved_by"):
        return (f"proved by the valid proof step(s) {', '.join(cv['proved_by'])} on every finite state "
                f"(the claim's own results: " + ", ".join(f"{n} {k}" for k, n in c.charged_counts.items() if n) + ")")
    if c.verdict == "FALSIFIED" and not c.charged_counts.get("FALSIFIED") and cv.get("n_attributed_in"):
        who = sorted({str(a.get("claim_id", "")) for a in cv.get("attributed_in") or []})
        return (f"{cv['n_attributed_in']} witness(es) of other claims charged here ({', '.join(who)}): "
                "they escape to infinity")
    lead = next((r for r in c.results if r.verdict == c.verdict), c.results[0] if c.results else None)
    return lead.summary if lead is not None else ""


def _claim_row(c: ClaimRecord, anchor: str, tier: str, known_steps: dict) -> ClaimRow:
    k = carrier(c, known_steps)   # the charged results, the verdict's kind first, after what carries it
    ev = carrying_evidence(c)
    return ClaimRow(anchor, c.id, c.location, c.statement, tier, c.verdict, c.computed_verdict,
                    k.counts, k.n_results, ev, phrase(ev, FIRST_SCREEN.evidence_chars),
                    c.origin, k.n_not_charged, k)


def known_steps(ledger: Ledger) -> dict:
    """The ``theorem:step`` refs of the ledger's theorems (the report has a section per step)."""
    return {f"{t['id']}:{st['step']}": st for t in ledger.theory.get("theorems", []) for st in t.get("steps", [])}


def _tiers(ledger: Ledger) -> tuple[dict, str, callable]:
    if any(c.tier for c in ledger.claims):
        order = {t: k for k, t in enumerate(RECORDED_TIER_ORDER)}
        return ({c.id: c.tier for c in ledger.claims}, "ledger",
                lambda t: order.get(t, len(order)))
    return ({c.id: DERIVED_TIERS.tier(c) for c in ledger.claims},
            "derived from each claim's group and location (the ledger records no tiers)", DERIVED_TIERS.rank)


def _findings(ledger: Ledger, anchors: dict, tiers: dict, rank) -> tuple:
    out = []
    for c in ledger.claims:
        if c.verdict not in ("FALSIFIED", "INCONCLUSIVE"):
            continue
        hits = [r for r in c.results if r.verdict == c.verdict]
        lead = hits[0].summary if hits else ""
        how = "FALSIFIED" if c.verdict == "FALSIFIED" else "undecided (INCONCLUSIVE)"
        k = carrier(c)   # a verdict none of its own results has is said with what carries it, not as "0 of n"
        on = f"on {len(hits)} of {len(c.results)} parameter sets" if hits or not k.lead else k.lead
        text = f"{c.id} ({c.location}): {how} {on}. {lead}".strip()
        # undecided claims after every falsified one of the same tier
        out.append(Finding(tiers[c.id], rank(tiers[c.id]) * 2 + (c.verdict != "FALSIFIED"), anchors[c.id], c.id, text))
    return tuple(sorted(out, key=lambda f: f.rank))


def _count_warning(ledger: Ledger, rows) -> str:
    """Non-empty only for a real defect: the stated summary matches none of the honest ways to count."""
    stated = {k: ledger.summary.get(k, 0) for k in VERDICTS}
    paper = _counts(r.verdict for r in rows if r.group != "extra")
    every = _counts(r.verdict for r in rows)
    claims = _counts(c.verdict for c in ledger.claims)
    paper_claims = _counts(c.verdict for c in ledger.claims if c.group != "extra")
    if stated in (paper, every, claims, paper_claims):
        return ""
    return ("the ledger's summary (" + ", ".join(f"{k} {stated[k]}" for k in VERDICTS) + ") matches neither its "
            "results (" + ", ".join(f"{k} {paper[k]}" for k in VERDICTS) + ") nor its claims; the counts shown are "
            "recomputed from the results")


def build_report(ledger: Ledger) -> Report:
    anchors = _Anchors()
    for fixed in ("summary", "ledger", "claims", "derivations", "equations", "figures", "witnesses", "manifest",
                  "findings", "claim-table", "appendix", "theorems", "corrections", "readings", "implicit",
                  "root-causes", "repairs", "all-claims", "theorem-table", "bottom-line", "thresholds", "erratum",
                  "trapping-classes"):
        anchors.used.add(fixed)
    claims = tuple(_claim_section(c, anchors) for c in ledger.claims)
    by_id = {cs.id: cs for cs in claims}
    rows = tuple(Row(r.anchor, cs.anchor, cs.id, cs.location, cs.statement, r.params, r.verdict, r.summary, cs.group)
                 for cs in claims for r in cs.results)
    tiers, tier_source, rank = _tiers(ledger)
    steps = known_steps(ledger)
    groups = []
    for title, names, origins in TABLE_GROUPS:
        # statements first, then proof steps (stable: registry order within a tier)
        members = sorted((c for c in ledger.claims if c.group in names and c.origin in origins),
                         key=lambda c: rank(tiers[c.id]))
        if members:
            groups.append(ClaimGroup(title, tuple(_claim_row(c, by_id[c.id].anchor, tiers[c.id], steps)
                                                  for c in members)))
    paper = [c for c in ledger.claims if not c.proposal]
    eqs = tuple(_equation_view(e, anchors) for e in ledger.equations)
    eq_counts = Counter(e.verdict for e in eqs)
    derivations = tuple(typeset_derivations(ledger.derivations))
    theory = build_theory(ledger, {c.id: c.anchor for c in claims}, derivations)
    count_warning = _count_warning(ledger, rows)
    man = ledger.manifest
    manifest = tuple((k, fmt_value(man[k])) for k in man if k not in ("versions", "tolerances", "expression_hashes"))
    for group in ("versions", "tolerances", "expression_hashes"):
        for k, v in (man.get(group, {}) or {}).items():
            manifest += ((f"{group}: {k}", fmt_value(v)),)
    return Report(
        title="flexflock: verification report for \u201cFlexible Distributed Flocking Control for Multi-agent "
              "Unicycle Systems\u201d (Li & Jayawardhana)",
        source=ledger.source, synthetic=bool(man.get("synthetic", False)),
        claim_counts=_counts(c.verdict for c in paper),
        counts=_counts(r.verdict for c in paper for r in c.results),
        n_paper_claims=len(paper), extra_counts=_counts(c.verdict for c in ledger.claims if c.group == "extra"),
        count_warning=count_warning, groups=tuple(groups),
        findings=_findings(ledger, {c.id: c.anchor for c in claims}, tiers, rank), tier_source=tier_source,
        rows=rows, claims=claims, equations=eqs,
        equation_counts={k: eq_counts.get(k, 0) for k in EQUATION_VERDICTS},
        derivations=derivations, manifest=manifest,
        rerun=str(man.get("command", "")), artifact_notes=ledger.artifacts.notes, theory=theory,
        warnings=((count_warning,) if count_warning else ()) + theory.warnings + uncarried(ledger.claims, steps),
        proposal_counts={o: _counts(c.verdict for c in ledger.claims if c.origin == o) for o in PROPOSAL_NAMES
                         if any(c.origin == o for c in ledger.claims)},
        erratum=erratum(ledger, {c.id: c.anchor for c in claims}), bottom_line=bottom_line(ledger), thresholds=thresholds(ledger), trapping=trapping_classes(ledger))


__all__ = [
    "DERIVED_TIERS",
    "CheckerView",
    "ClaimGroup",
    "ClaimRow",
    "ClaimSection",
    "EquationView",
    "Finding",
    "ModelDerivation",
    "Report",
    "ResultView",
    "Row",
    "build_report",
    "fmt_params",
    "fmt_value",
    "slug",
]
