""""What is true, first": the plain-language bottom line above the verdict table, and the optional sections of
the threshold and trapping-state checkers (``thresholds``, ``trapping_classes``; docs/ledger.md).

Every sentence is a lookup in the ledger: the theorems' statement verdicts, the claim-level verdicts and tiers,
the repairs' verdicts. A section whose key the ledger lacks is absent (``None``), not guessed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .ledger import Ledger
from .text import fmt_value


@dataclass(frozen=True)
class BottomLine:
    """Three plain sentences: what is false, what holds, what is open (each '' when there is nothing to say)."""

    false: str
    holds: str
    open: str


@dataclass(frozen=True)
class ThresholdRow:
    claim: str
    graph: str
    n: str
    field: str
    potential: str
    lambda_star: str
    lambda_c: str          #: "[lo, hi]"
    evidence: str          #: simulations, failure bound at confidence, sampling, rule


@dataclass(frozen=True)
class TrappingRow:
    id: str
    description: str
    n: str
    field: str
    potential: str
    active_bounds: str
    ratios: str
    lambda_vanish: str
    witnesses: str
    certificate: str


def _names(items) -> str:
    items = list(items)
    return ", ".join(items[:-1]) + (" and " if len(items) > 1 else "") + (items[-1] if items else "")


def bottom_line(ledger: Ledger) -> BottomLine:
    """The paper's theorems and simulation claims, then the proposals that survive, in plain words."""
    th = ledger.theory
    claims = {c.id: c for c in ledger.claims}
    false, held, open_ = [], [], []
    for t in th.get("theorems", []):
        v = t["statement_verdict"]["verdict"]
        name = str(t.get("location") or t["id"]).split(" (")[0]
        if v == "FALSIFIED":
            false.append(name)
        elif v == "INCONCLUSIVE":
            open_.append(name)
        else:
            held.append(f"{name} (proved)" if v == "PROVED" else f"{name} (on the cases tried, not proved)")
    sims = [c for c in ledger.claims if c.group == "simulation" and not c.proposal]
    not_rep = [c.id for c in sims if c.tier == "not reproduced"]
    paper = [c for c in ledger.claims if not c.proposal]
    n_proved = sum(c.verdict == "PROVED" for c in paper)
    n_open = sum(c.verdict == "INCONCLUSIVE" for c in paper)
    survivors = [r for r in th.get("repairs", []) if r.get("verdict") in ("PROVED", "SUPPORTED")
                 and r.get("repair") in claims]
    f = (f"False as stated: {_names(false)}." if false else "")
    if not_rep:
        f += f" {len(not_rep)} simulation claim(s) not reproduced on our set-up (the paper prints no initial states)."
    h = f"{n_proved} of the paper's {len(paper)} claims are proved."
    if held:
        h = f"Holds: {_names(held)}. " + h
    if survivors:
        h += (f" {len(survivors)} of the toolkit's {len(th.get('repairs', []))} proposed repairs survive: "
              + ", ".join(f"{r['repair']} ({r['verdict']})" for r in survivors) + ".")
    o = (f"Open: {_names(open_)}" + (f"; {n_open} claim(s) undecided." if n_open else ".")) if open_ else (
        f"Open: {n_open} of the paper's claims are undecided (INCONCLUSIVE)." if n_open else "")
    return BottomLine(f.strip(), h, o)


def _s(v) -> str:
    return "?" if v is None else fmt_value(v)


def thresholds(ledger: Ledger) -> tuple | None:
    """Rows of the ``thresholds`` key (λ*(N) and the bracket of λ_c(N)); None when the ledger has none."""
    rows = ledger.theory.get("thresholds")
    if rows is None:
        return None
    out = []
    for r in rows:
        conf = r.get("confidence")
        ev = (f"{_s(r.get('simulations'))} simulations; P(failure above λ_c hi) ≤ {_s(r.get('failure_bound'))}"
              + (f" at confidence {_s(conf)}" if conf is not None else "")
              + (f"; {r['sampling']}" if r.get("sampling") else "") + (f"; {r['rule']}" if r.get("rule") else ""))
        if r.get("status") == "inconclusive":  # a bracket wider than the profile asks, or without a clear end
            ev = f"inconclusive: {r.get('reason') or 'no reason given'}; " + ev
        out.append(ThresholdRow(str(r.get("claim", "")), str(r.get("graph", "")), _s(r.get("n")),
                                str(r.get("field", "")), str(r.get("potential", "")), _s(r.get("lambda_star")),
                                f"[{_s(r.get('lambda_c_lo'))}, {_s(r.get('lambda_c_hi'))}]", ev))
    return tuple(out)


def trapping_classes(ledger: Ledger) -> tuple | None:
    """Rows of the ``trapping_classes`` key; None when the ledger has none."""
    rows = ledger.theory.get("trapping_classes")
    if rows is None:
        return None
    out = []
    for r in rows:
        wit = r.get("witnesses")
        cert = r.get("certificate")
        out.append(TrappingRow(
            str(r.get("id", "")), str(r.get("description", "")), _s(r.get("n")), str(r.get("field", "")),
            str(r.get("potential", "")), _s(r.get("active_bounds")), _s(r.get("ratios")), _s(r.get("lambda_vanish")),
            str(len(wit)) if isinstance(wit, list) else _s(wit),
            (cert.get("status") or cert.get("method") or fmt_value(cert)) if isinstance(cert, dict) else _s(cert)))
    return tuple(out)


def _num(v):
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def phase_data(ledger: Ledger) -> tuple:
    """The phase diagram's curves from ``thresholds``: per (graph, field, potential), lambda*(N) and the
    bracket [lambda_c lo, hi](N), as ((label, (N, ...), (value, ...)), ...); () when there is nothing to draw."""
    groups: dict = {}
    for r in ledger.theory.get("thresholds") or []:
        n = _num(r.get("n"))
        if n is None:
            continue
        key = f"{r.get('graph', '')}, {r.get('field', '')}, {r.get('potential', '')}"
        for what, field in (("lambda*", "lambda_star"), ("lambda_c lo", "lambda_c_lo"), ("lambda_c hi", "lambda_c_hi")):
            v = _num(r.get(field))
            if v is not None and math.isfinite(v):  # hi = inf: a witness at the first upper end (nothing to draw)
                groups.setdefault(f"{what} ({key})", []).append((n, v))
    return tuple((lab, tuple(p[0] for p in sorted(pts)), tuple(p[1] for p in sorted(pts)))
                 for lab, pts in groups.items() if len(pts) >= 1)


def phase_figure(data: tuple):
    """lambda*(N) and lambda_c(N) against N (a reports.figures.Figure)."""
    from .figures import curves_figure
    curves = [(lab, list(ns), list(vs), None) for lab, ns, vs in data]
    return curves_figure("phase-diagram", "Phase diagram: the feasibility threshold lambda*(N) and the bracket "
                         "of the critical lambda_c(N) found by bisection, against the number of agents N.",
                         curves, xlabel="$N$ (agents)", ylabel="$\\lambda$ (dimensionless)")


__all__ = ["BottomLine", "ThresholdRow", "TrappingRow", "bottom_line", "phase_data", "phase_figure", "thresholds",
           "trapping_classes"]
