""""What is true, first": the plain-language bottom line above the verdict table, and the optional sections of
the threshold and trapping-state checkers (``thresholds``, ``trapping_classes``; docs/ledger.md).

Every sentence is a lookup in the ledger: the theorems' statement verdicts, the claim-level verdicts and tiers,
the repairs' verdicts. A section whose key the ledger lacks is absent (``None``), not guessed.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .ledger import Ledger
from .text import fmt_value, phrase, slug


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
    description: str       #: the ledger's whole description (shown in the appendix)
    n: str
    field: str
    potential: str
    active_bounds: str
    ratios: str
    lambda_vanish: str
    witnesses: str
    certificate: str
    figure: str = ""       #: name of the class's picture (reports.trapfigs), '' when it has no critical point
    phrase: str = ""       #: a short phrase for the table (:func:`trap_phrase`); the cell links to the whole
    anchor: str = ""       #: the whole description's anchor (the appendix)

    @property
    def shortened(self) -> bool:
        return self.phrase != self.description

    @property
    def phrase_bounds(self) -> bool:
        """The phrase names the edges at each bound (so a table need not repeat them)."""
        return " at e^" in self.phrase


def trap_figure_name(class_id: str) -> str:
    """The picture's file stem (and, with "fig-", its anchor) of a trapping class."""
    return f"trap-{slug(class_id)}"


def _names(items) -> str:
    items = list(items)
    return ", ".join(items[:-1]) + (" and " if len(items) > 1 else "") + (items[-1] if items else "")


def _theorem_of(claim: str) -> str:
    m = re.search(r"thm(\d)", claim)
    return f"Theorem {m.group(1)}" if m else claim


#: "radius r = 10 (switching)" -> "switching graphs of radius r = 10"
_GRAPH_WORDS = re.compile(r"^(radius r = [^()]+?) \((\w+)\)$")


def _bound(v) -> str:
    """A failure bound to 2 significant digits, rounded up (a bound stays a bound)."""
    x = _num(v)
    if x is None or x <= 0:
        return _s(v)
    e = math.floor(math.log10(x)) - 1
    return f"{math.ceil(x / 10 ** e - 1e-9) * 10 ** e:.{max(0, -e)}f}"


def _threshold_sentence(rows: list) -> str:
    """What the thresholds support, in words: per theorem the N whose bracket is settled, with the lambda from
    which no sampled start failed and the bound on the failure probability (sampling: never "proved")."""
    settled = [r for r in rows if isinstance(r, dict) and r.get("status", "bracketed") == "bracketed"
               and r.get("lambda_c_hi") is not None and r.get("failure_bound") is not None
               and not (r.get("above") or {}).get("hit")]
    parts = {}
    for r in settled:
        pot = f", {r['potential'].replace('_', ' ')}" if r.get("potential") not in (None, "quadratic") else ""
        g = str(r.get("graph") or "")
        graphs = _GRAPH_WORDS.sub(r"\2 graphs of \1", g) if _GRAPH_WORDS.match(g) else f"{g} graphs"
        where = f" ({graphs}{pot})" if g else (f" ({pot[2:]})" if pot else "")   # no parentheses in parentheses
        parts.setdefault(f"{_theorem_of(str(r.get('claim', '')))} repaired{where}", []).append(
            f"N = {_s(r.get('n'))} for λ ≥ {_s(r.get('lambda_c_hi'))} (failure probability ≤ "
            f"{_bound(r.get('failure_bound'))})")
    if not parts:
        return ""
    return (" Converges from every sampled start (sampling, not a proof): "
            + "; ".join(f"{name}: {', '.join(p)}" for name, p in parts.items()) + ".")


def _full_only_sentence(rows: list) -> str:
    """Where the thresholds this ledger's profile does not run are (the ledger's ``thresholds_full_only``)."""
    parts: dict = {}
    for r in rows:
        if isinstance(r, dict) and r.get("n") is not None:
            parts.setdefault((_theorem_of(str(r.get("claim", ""))), str(r.get("field", ""))), []).append(_s(r.get("n")))
    if not parts:
        return ""
    cmd = next((r.get("command") for r in rows if isinstance(r, dict) and r.get("command")), "")
    return (" Thresholds of the full profile only" + (f" ({cmd})" if cmd else "") + ": "
            + "; ".join(f"{name}, {field} field: N = {', '.join(ns)}" for (name, field), ns in parts.items()) + ".")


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
    h += _threshold_sentence(th.get("thresholds") or [])
    h += _full_only_sentence(th.get("thresholds_full_only") or [])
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
        ev = _provenance(r.get("provenance")) + ev  # first: the rule's text after it is long
        out.append(ThresholdRow(str(r.get("claim", "")), str(r.get("graph", "")), _s(r.get("n")),
                                str(r.get("field", "")), str(r.get("potential", "")), _s(r.get("lambda_star")),
                                f"[{_s(r.get('lambda_c_lo'))}, {_s(r.get('lambda_c_hi'))}]", ev))
    return tuple(out)


def _provenance(p) -> str:
    """Where an entry's numbers came from (the full profile's ``provenance``: a saved run or this run)."""
    if not isinstance(p, dict):
        return ""
    if p.get("source") == "saved run":
        return (f"from the saved run {p.get('path', '?')} (commit {p.get('commit', '?')}, code hash "
                f"{p.get('code_hash', '?')}, the same as this run's), not recomputed; ")
    return f"{p.get('source', 'source not recorded')}; "


#: the ledger's repaired claim of a threshold entry -> the theorem the phase diagram names
_THEOREM_OF = {"repair_thm1_feasible": "Theorem 1", "repair_thm2_rational_feasible": "Theorem 2"}


#: how the table names the ledger's ``active_bounds`` groups
BOUND_WORDS = {"upper": "at the upper bound", "lower": "at the lower", "rest": "at rest"}
#: the one solver word of the checker's reason for the end of a class, in plain words
_FOLD = re.compile(r"Newton loses the branch \(([^()]*)\)")


def _plain(text: str) -> str:
    return _FOLD.sub(r"the branch ends (\1)", str(text))


def _bounds(v) -> str:
    """``active_bounds`` as counts in words ("3 at the upper bound, 3 at the lower, 0 at rest"); another JSON
    value as is."""
    if isinstance(v, dict) and isinstance(v.get("counts"), dict):
        return ", ".join(f"{v['counts'].get(k, 0)} {w}" for k, w in BOUND_WORDS.items())
    return _s(v)


def _ratios(v) -> str:
    """Distinct distance ratios to 3 digits, with their multiplicity ("1 ×3, 1.73 ×3")."""
    if not (isinstance(v, list) and v and all(_num(x) is not None for x in v)):
        return _s(v)
    seen: dict = {}
    for x in v:
        k = f"{float(x):.3g}"
        seen[k] = seen.get(k, 0) + 1
    return ", ".join(k + (f" ×{n}" if n > 1 else "") for k, n in seen.items())


def _vanish(v) -> str:
    """Where the class ends: the bracket and its reason (the method stays in the ledger)."""
    if not isinstance(v, dict):
        return _s(v)
    lo, hi = v.get("lambda_vanish_lo"), v.get("lambda_vanish_hi")
    if lo is None and hi is None:
        return str(v.get("reason", "")) or "not found"
    why = _plain(v.get("reason") or "")
    return (f"λ in [{_s(lo)}, {_s(hi)}]" if _s(lo) != _s(hi) else f"λ = {_s(lo)}") + (f": {why}" if why else "")


@dataclass(frozen=True)
class TrapPhrase:
    """How a trapping class is named in its table row: its shape (the description's clause that names one, e.g.
    "an equilateral triangle with its centre"), its saturated edges and where it ends, from the ledger's
    fields (``active_bounds.counts``, ``lambda_vanish``); the whole description is in the appendix."""

    max_chars: int = 110        #: a description this short is its own phrase
    digits: int = 5             #: significant digits of the end lambda
    shape: re.Pattern = re.compile(r"^an? (?P<shape>[^(;]+?)\s*(?:\(|$)")

    def __call__(self, r: dict, description: str) -> str:
        if len(description) <= self.max_chars:
            return description
        shape = next((m.group("shape") for piece in description.split("; ")
                      if (m := self.shape.match(piece.strip()))), "")
        parts = [p for p in (self._edges(r.get("active_bounds")), self._end(r.get("lambda_vanish"))) if p]
        if not parts:
            return phrase(description, self.max_chars)
        return (f"{shape}: " if shape else "") + "; ".join(parts)

    @staticmethod
    def _edges(v) -> str:
        c = v.get("counts") if isinstance(v, dict) else None
        if not isinstance(c, dict):
            return ""
        up, lo, rest = (int(c.get(k, 0) or 0) for k in ("upper", "lower", "rest"))
        return (f"{up} edge{'s' if up != 1 else ''} at e^λ, {lo} at e^-λ"
                + (f", {rest} at rest" if rest else ""))

    def _end(self, v) -> str:
        if isinstance(v, dict):
            lo, hi = _num(v.get("lambda_vanish_lo")), _num(v.get("lambda_vanish_hi"))
        else:
            lo = hi = _num(v)
        if lo is None and hi is None:
            return ""
        lo, hi = (hi if lo is None else lo), (lo if hi is None else hi)
        a, b = f"{lo:.{self.digits}g}", f"{hi:.{self.digits}g}"
        return f"ends at λ = {a}" if a == b else f"ends at λ in [{a}, {b}]"


TRAP_PHRASE = TrapPhrase()


def trap_description_anchor(class_id: str) -> str:
    """The anchor of a trapping class's whole description (the appendix)."""
    return f"trapdesc-{slug(class_id)}"


def _certificate(c) -> str:
    if not isinstance(c, dict):
        return _s(c)
    status = str(c.get("status") or "")
    why = str(c.get("reason") or "")
    return (f"{status} ({why})" if why and status != "PROVED" else status) or _s(c)


def trapping_classes(ledger: Ledger) -> tuple | None:
    """Rows of the ``trapping_classes`` key; None when the ledger has none."""
    rows = ledger.theory.get("trapping_classes")
    if rows is None:
        return None
    out = []
    for r in rows:
        wit = r.get("witnesses")
        field = r.get("field", "")
        desc = " ".join(_plain(r.get("description", "")).split())
        out.append(TrappingRow(
            str(r.get("id", "")), desc, _s(r.get("n")),
            ", ".join(map(str, field)) if isinstance(field, list) else str(field),
            str(r.get("potential", "")), _bounds(r.get("active_bounds")), _ratios(r.get("ratios")),
            _vanish(r.get("lambda_vanish")), str(len(wit)) if isinstance(wit, list) else _s(wit),
            _certificate(r.get("certificate")),
            trap_figure_name(str(r.get("id", ""))) if isinstance(r.get("critical_point_X"), list) else "",
            TRAP_PHRASE(r, desc), trap_description_anchor(str(r.get("id", "")))))
    return tuple(out)


def _num(v):
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def phase_data(ledger: Ledger) -> tuple:
    """The phase diagram's curves from ``thresholds``: per (theorem, graph, field, potential), lambda*(N) and the
    bracket [lambda_c lo, hi](N), as ((label, (N, ...), (value, ...)), ...); () when there is nothing to draw.
    Theorem 1's and Theorem 2's brackets are curves side by side; a lambda*(N) curve equal to one already drawn
    (the feasibility threshold does not depend on the graph) is drawn once."""
    groups: dict = {}
    for r in ledger.theory.get("thresholds") or []:
        n = _num(r.get("n"))
        if n is None:
            continue
        thm = _THEOREM_OF.get(r.get("claim"))  # each theorem's graph and potential are in the caption
        key = (f"{thm}, {r.get('field', '')} field" if thm else
               f"{r.get('claim', '')}: {r.get('graph', '')}, {r.get('field', '')}, {r.get('potential', '')}")
        for what, field in (("lambda*", "lambda_star"), ("lambda_c lo", "lambda_c_lo"), ("lambda_c hi", "lambda_c_hi")):
            v = _num(r.get(field))
            if v is not None and math.isfinite(v):  # hi = inf: a witness at the first upper end (nothing to draw)
                groups.setdefault(f"{what} ({key})", []).append((n, v))
    out, stars = [], []
    for lab, pts in groups.items():
        curve = (tuple(p[0] for p in sorted(pts)), tuple(p[1] for p in sorted(pts)))
        if lab.startswith("lambda* "):
            if any(dict(zip(*curve)).items() <= dict(zip(*c)).items() for c in stars):
                continue  # the same lambda*(N) on N already drawn
            lab = "lambda* (feasibility)" if not stars else lab
            stars.append(curve)
        out.append((lab, *curve))
    return tuple(out)


#: the phase diagram's curve names (:func:`phase_data`) -> their legend text (matplotlib mathtext)
PHASE_LEGEND = {"lambda*": r"$\lambda^*$", "lambda_c lo": r"$\lambda_c$, lower end",
                "lambda_c hi": r"$\lambda_c$, upper end"}


def phase_legend(label: str) -> str:
    """``"lambda_c lo (Theorem 1, quadratic field)"`` -> ``"$\\lambda_c$, lower end (Theorem 1, quadratic field)"``."""
    what, sep, rest = label.partition(" (")
    return PHASE_LEGEND.get(what, what) + sep + rest


def phase_figure(data: tuple):
    """lambda*(N) and lambda_c(N) against N (a reports.figures.Figure)."""
    from .figures import curves_figure
    curves = [(phase_legend(lab), list(ns), list(vs), None) for lab, ns, vs in data]
    return curves_figure("phase-diagram", "Phase diagram: the feasibility threshold lambda*(N) and the bracket "
                         "of the critical lambda_c(N) found by bisection, against the number of agents N "
                         "(Theorem 1: complete graphs, quadratic potential; Theorem 2: switching radius graph, "
                         "rational barrier).",
                         curves, xlabel="$N$ (agents)", ylabel="$\\lambda$ (dimensionless)")


__all__ = [
    "PHASE_LEGEND",
    "TRAP_PHRASE",
    "BottomLine",
    "ThresholdRow",
    "TrapPhrase",
    "TrappingRow",
    "bottom_line",
    "phase_data",
    "phase_figure",
    "phase_legend",
    "thresholds",
    "trap_description_anchor",
    "trap_figure_name",
    "trapping_classes",
]
