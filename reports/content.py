"""The report's single source: a renderer-neutral document built from a :class:`~reports.ledger.Ledger`.

Both renderings (:mod:`reports.html`, :mod:`reports.latex`) read only this object, so the HTML and the PDF
carry the same content. Figures are attached later by :mod:`reports.render` (they need matplotlib and,
for the paper's figures, the simulator).
"""
from __future__ import annotations

import json
import re
from collections import Counter
from dataclasses import dataclass, field

from .ledger import EQUATION_VERDICTS, VERDICTS, Claim, Ledger
from .math import ModelDerivation, printed_latex, typeset_derivations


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


@dataclass(frozen=True)
class ResultView:
    anchor: str
    params: str
    verdict: str
    summary: str
    checkers: tuple
    figures: list = field(default_factory=list)  #: filled by reports.render (mutable on purpose)
    notes: list = field(default_factory=list)    #: why a figure is missing (filled by reports.render)


@dataclass(frozen=True)
class ClaimSection:
    anchor: str
    id: str
    location: str
    statement: str
    hypotheses: tuple
    group: str
    results: tuple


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


@dataclass(frozen=True)
class FigureGroup:
    """A reproduced paper figure (several panels) or another set of figures with one caption."""

    anchor: str
    title: str
    caption: str
    figures: tuple             #: of reports.figures.Figure
    notes: tuple = ()          #: numbers shown beside the panels ((name, value-text), ...)


@dataclass
class Report:
    """Everything both renderings show (figure lists are filled in by :mod:`reports.render`)."""

    title: str
    source: str
    synthetic: bool
    counts: dict
    count_warning: str
    findings: tuple
    falsified: tuple           #: rows whose verdict is FALSIFIED
    rows: tuple
    claims: tuple
    equations: tuple
    equation_counts: dict
    derivations: tuple         #: of ModelDerivation
    manifest: tuple            #: ((name, value-text), ...)
    rerun: str
    paper_figures: list = field(default_factory=list)    #: of FigureGroup
    figure_notes: list = field(default_factory=list)     #: why a figure is missing


def slug(text: str) -> str:
    s = re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower()
    return s or "x"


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


def fmt_value(v) -> str:
    """Short text for a JSON value (floats to 6 significant digits, long lists summarised)."""
    if isinstance(v, bool) or v is None:
        return json.dumps(v)
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return v
    if isinstance(v, (list, tuple)):
        if len(v) > 8:
            nums = [x for x in v if isinstance(x, (int, float)) and not isinstance(x, bool)]
            rng = f", min {min(nums):.4g}, max {max(nums):.4g}" if len(nums) == len(v) else ""
            return f"[{len(v)} values{rng}]"
        return "[" + ", ".join(fmt_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {fmt_value(x)}" for k, x in v.items()) + "}"
    return str(v)


def fmt_params(params: dict) -> str:
    return ", ".join(f"{k} = {fmt_value(v)}" for k, v in params.items()) if params else "(none)"


def _is_series(v) -> bool:
    return (isinstance(v, list) and len(v) >= 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v))


_WITNESS_SPECIAL = ("scenario", "rerun", "check")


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
        scenario=str(wit.get("scenario", "") or ""), rerun=str(wit.get("rerun", "") or ""),
        check=str(wit.get("check", "") or ""),
        details=tuple((k, fmt_value(x)) for k, x in det.items() if not _is_series(x)),
        series={k: [float(y) for y in x] for k, x in det.items() if _is_series(x)},
    )


def _claim_section(c: Claim, anchors: _Anchors) -> ClaimSection:
    ca = anchors("claim", c.id)
    results = tuple(
        ResultView(anchors(ca, f"r{k}"), fmt_params(r.params), r.verdict, r.summary,
                   tuple(_checker_view(v) for v in r.verdicts))
        for k, r in enumerate(c.results))
    return ClaimSection(ca, c.id, c.location, c.statement, c.hypotheses, c.group, results)


def _equation_view(e: dict, anchors: _Anchors) -> EquationView:
    checks = e.get("checks", []) or []
    failing = tuple(chk for chk in checks if chk.get("verdict") != "equal")
    label = str(e.get("label", ""))
    return EquationView(anchors("eq", f"{label}-{e.get('potential', '')}-{e.get('convention', '')}"), label,
                        str(e.get("ref", "")), str(e.get("potential", "")), str(e.get("convention", "")),
                        e["verdict"], str(e.get("method", "")), str(e.get("note", "")), printed_latex(label),
                        failing, len(checks))


def build_report(ledger: Ledger) -> Report:
    anchors = _Anchors()
    for fixed in ("summary", "ledger", "claims", "derivations", "equations", "figures", "manifest"):
        anchors.used.add(fixed)
    claims = tuple(_claim_section(c, anchors) for c in ledger.claims)
    rows = tuple(Row(r.anchor, cs.anchor, cs.id, cs.location, cs.statement, r.params, r.verdict, r.summary)
                 for cs in claims for r in cs.results)
    counts = Counter(r.verdict for r in rows)
    counts = {k: counts.get(k, 0) for k in VERDICTS}
    stated = {k: ledger.summary.get(k, 0) for k in VERDICTS}
    warning = "" if stated == counts else (
        "the ledger's summary (" + ", ".join(f"{k} {stated[k]}" for k in VERDICTS) + ") disagrees with its results ("
        + ", ".join(f"{k} {counts[k]}" for k in VERDICTS) + "); the counts shown are recomputed from the results")
    eqs = tuple(_equation_view(e, anchors) for e in ledger.equations)
    eq_counts = Counter(e.verdict for e in eqs)
    man = ledger.manifest
    manifest = tuple((k, fmt_value(man[k])) for k in man if k not in ("versions", "tolerances", "expression_hashes"))
    for group in ("versions", "tolerances", "expression_hashes"):
        for k, v in (man.get(group, {}) or {}).items():
            manifest += ((f"{group}: {k}", fmt_value(v)),)
    return Report(
        title="flexflock: verification report for \u201cFlexible Distributed Flocking Control for Multi-agent "
              "Unicycle Systems\u201d (Li & Jayawardhana)",
        source=ledger.source, synthetic=bool(man.get("synthetic", False)), counts=counts, count_warning=warning,
        findings=ledger.findings, falsified=tuple(r for r in rows if r.verdict == "FALSIFIED"), rows=rows,
        claims=claims, equations=eqs,
        equation_counts={k: eq_counts.get(k, 0) for k in EQUATION_VERDICTS},
        derivations=tuple(typeset_derivations(ledger.derivations)), manifest=manifest,
        rerun=str(man.get("command", "")))


__all__ = [
    "CheckerView",
    "ClaimSection",
    "EquationView",
    "ModelDerivation",
    "Report",
    "ResultView",
    "Row",
    "build_report",
    "fmt_params",
    "fmt_value",
    "slug",
]
