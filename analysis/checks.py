"""Run the printed-equation checks and the printed bounds; return result objects.

Each :class:`EquationCheck` is one (equation, potential, graph instance, edge-sum convention, link). A link
is first proved by structure (:mod:`analysis.structural`: one generic edge, per-agent terms opaque, so it
holds for every graph; instance ``GENERIC``); only when that is not shown is it compared on the instances
P3 and K3 (:mod:`analysis.compare`: a numeric screen, then sympy, then random points).
:func:`equation_verdicts` folds them into one verdict per (equation, potential, convention): ``not_equal`` if
any instance/link differs (with its witness), ``equal`` if all are equal -- its ``method`` names the proof and
its ``proof`` is ``structural``, ``instances`` or ``numeric`` -- else ``undecided``.
"""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

import sympy as sp

from flexflock_base import cache

from . import model as M
from .compare import EQUAL, NOT_EQUAL, UNDECIDED, Comparison, compare
from .instance import standard_instances
from .model import build_model
from .printed import EQUATIONS, PrintedEquation
from .structural import corrected_form, prove_link
from .tolerances import COMPARE, CompareOptions

_HERE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class EquationCheck:
    label: str
    ref: str
    potential: str
    instance: str
    convention: str
    link: str
    comparison: Comparison
    #: for a failing link: the derived (left) side of the link as LaTeX (:func:`analysis.structural.corrected_form`)
    corrected_latex: str = ""
    corrected_domain: str = ""
    corrected_side: str = ""
    corrected_lines: tuple = ()   #: the corrected LaTeX cut into lines for a page

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in ("label", "ref", "potential", "instance", "convention", "link")}
        d.update(self.comparison.to_dict())
        if self.comparison.verdict == NOT_EQUAL:
            d.update(corrected_latex=self.corrected_latex, corrected_domain=self.corrected_domain,
                     corrected_side=self.corrected_side, corrected_latex_lines=list(self.corrected_lines))
        return d


@dataclass(frozen=True)
class EquationVerdict:
    label: str
    ref: str
    potential: str
    convention: str
    verdict: str
    method: str
    checks: tuple = field(default_factory=tuple)
    note: str = ""
    proof: str = ""  #: for "equal": "structural" (any graph), "instances" (symbolic on P3/K3) or "numeric"

    @property
    def failing(self):
        return [c for c in self.checks if c.comparison.verdict == NOT_EQUAL]

    @property
    def symbolic(self) -> bool:
        """Equal and shown symbolically (by structure for every graph, or on every instance)."""
        return self.verdict == EQUAL and self.proof in (STRUCTURAL, INSTANCES)

    @property
    def domain(self) -> str:
        """Where the verdict holds, for the ledger's evidence."""
        if self.proof == STRUCTURAL:
            return "every graph and every C^2 field (one edge of an arbitrary graph; dP_i/dX_i and N_i left unspecified)"
        return ("generic C^2 field; instances path P3, triangle K3; random points X,H in [-3,3], theta in [-pi,pi], "
                "d in d_nom+[-3,3]")

    @property
    def corrected(self) -> EquationCheck | None:
        """The first failing check (it carries the corrected form of its link), None unless not_equal."""
        return self.failing[0] if self.verdict == NOT_EQUAL and self.failing else None

    def to_dict(self) -> dict:
        d = {"label": self.label, "ref": self.ref, "potential": self.potential, "convention": self.convention,
             "verdict": self.verdict, "method": self.method, "proof": self.proof, "domain": self.domain,
             "note": self.note, "checks": [c.to_dict() for c in self.checks]}
        fix = self.corrected
        if fix is not None:
            # the corrected form of the first failing link: its derived side, or why there is none
            d.update(corrected_link=fix.link, corrected_side=fix.corrected_side,
                     corrected_latex=fix.corrected_latex, corrected_latex_lines=list(fix.corrected_lines),
                     corrected_domain=fix.corrected_domain or "no corrected form was produced for this link")
        return d


def check_equation(eq: PrintedEquation, potential: str, *, tol: CompareOptions = COMPARE,
                   use_cache: bool = True) -> list[EquationCheck]:
    """All links of ``eq`` for ``potential`` on the standard instances (cached by content hash)."""
    k = cache.key("equation", eq.label, potential, _eq_source_hash(), tol.__dict__)
    if use_cache:
        hit = _decode(cache.get("equations", k))
        if hit is not None:
            return hit
    out = _check_equation(eq, potential, tol)
    if use_cache:
        cache.put("equations", k, [c.to_dict() for c in out])
    return out


def _eq_source_hash() -> str:
    """The modules an equation check depends on (not the CLI, cache or code generation)."""
    return cache.source_hash(_HERE, "_parse", "field", "spacing", "potential", "model", "instance", "compare", "printed",
                             "tolerances", "checks", "terms", "generic", "structural", "mpeval")


def _decode(hit) -> list[EquationCheck] | None:
    """A cached entry as checks, or None when it is missing or not of the stored shape (a corrupt entry is a miss)."""
    if not isinstance(hit, list) or not hit:
        return None
    try:
        return [_check_from_dict(d) for d in hit]
    except (KeyError, TypeError, ValueError):
        return None


def _check_from_dict(d: dict) -> EquationCheck:
    cmp_fields = Comparison.__dataclass_fields__
    return EquationCheck(d["label"], d["ref"], d["potential"], d["instance"], d["convention"], d["link"],
                         Comparison(**{k: d[k] for k in cmp_fields}), str(d.get("corrected_latex", "")),
                         str(d.get("corrected_domain", "")), str(d.get("corrected_side", "")),
                         tuple(str(x) for x in d.get("corrected_latex_lines", [])))


#: the "instance" of a check proved by structure (it holds for every graph)
GENERIC = "any graph (generic edge)"
STRUCTURAL, INSTANCES, NUMERIC = "structural", "instances", "numeric"


def _check_equation(eq: PrintedEquation, potential: str, tol: CompareOptions) -> list[EquationCheck]:
    """Each link: a proof by structure (any graph) when one is found, else the comparison on P3 and K3."""
    model = build_model("cubic", "asp", potential)  # the field is generic in the instances
    out = []
    convs = ("ordered", "unordered") if eq.uses_convention else ("n/a",)
    instances = None
    for conv in convs:
        for (n0, a), (n1, b) in zip(eq.sides, eq.sides[1:]):
            link = f"{n0} = {n1}"
            res = prove_link(a, b, model, conv)
            if res.proved:
                out.append(EquationCheck(eq.label, eq.ref, potential, GENERIC, conv, link, Comparison(EQUAL, res.method)))
                continue
            instances = instances or standard_instances(model)
            fix = None
            for inst in instances:
                c = conv if conv != "n/a" else "ordered"
                cmp = compare(a(inst, c), b(inst, c), inst, tol=tol)
                if cmp.verdict == EQUAL and cmp.method != "symbolic":
                    cmp = replace(cmp, method=f"{cmp.method}; by structure: {res.reason}")
                if cmp.verdict == NOT_EQUAL:
                    # the link's left side is the derived one (side 0, or what the earlier links equal)
                    fix = fix or corrected_form(n0, a, b, model, conv, instances[0])
                    out.append(EquationCheck(eq.label, eq.ref, potential, inst.name, conv, link, cmp,
                                             fix.latex, fix.domain, fix.name, fix.lines))
                else:
                    out.append(EquationCheck(eq.label, eq.ref, potential, inst.name, conv, link, cmp))
    return out


def proof_kind(checks) -> str:
    """How an all-equal set of checks was shown: every link by structure, symbolically, or numerically only."""
    if all(c.instance == GENERIC for c in checks):
        return STRUCTURAL
    if all(c.instance == GENERIC or c.comparison.method == "symbolic" for c in checks):
        return INSTANCES
    return NUMERIC


def _fold(checks) -> tuple[str, str, str]:
    """(verdict, method, proof kind) of one (equation, potential, convention)."""
    verdicts = [c.comparison.verdict for c in checks]
    if NOT_EQUAL in verdicts:
        return NOT_EQUAL, "; ".join(sorted({c.comparison.method for c in checks if c.comparison.verdict == NOT_EQUAL})), ""
    if all(v == EQUAL for v in verdicts):
        kind = proof_kind(checks)
        if kind == STRUCTURAL:
            return EQUAL, "; ".join(dict.fromkeys(c.comparison.method for c in checks)), kind
        names = ", ".join(dict.fromkeys(c.instance for c in checks if c.instance != GENERIC))
        if kind == INSTANCES:
            by_structure = list(dict.fromkeys(c.comparison.method for c in checks if c.instance == GENERIC))
            rest = f"; other links: {'; '.join(by_structure)}" if by_structure else ""
            return EQUAL, f"symbolic on the instances {names}{rest}", kind
        numeric = [c.comparison.method for c in checks if c.instance != GENERIC and c.comparison.method != "symbolic"]
        return EQUAL, "numeric only: " + "; ".join(dict.fromkeys(numeric)), kind
    return UNDECIDED, "; ".join(sorted({c.comparison.method for c in checks if c.comparison.verdict == UNDECIDED})), ""


def _work(args):
    label, pot, tol = args
    eq = next(e for e in EQUATIONS if e.label == label)
    return label, pot, [c.to_dict() for c in check_equation(eq, pot, tol=tol, use_cache=True)]


def equation_verdicts(labels=None, *, tol: CompareOptions = COMPARE, use_cache: bool = True,
                      progress=None, workers: int | None = None, potential: str | None = None) -> list[EquationVerdict]:
    """One verdict per (printed equation, potential, convention).

    ``potential``: only that potential for the equations checked under it, and their own potentials for the
    others (what ``flexflock derive --potential`` shows); default every potential of every equation.
    ``progress(done, total, label, potential)`` is called after each (equation, potential).
    Entries missing from the cache are computed in a process pool (``workers``, default: CPU count) -- the
    sympy work is independent per (equation, potential).
    """
    jobs = [(eq.label, pot) for eq in EQUATIONS if labels is None or eq.label in labels
            for pot in ((potential,) if potential in eq.potentials else eq.potentials)]
    done: dict = {}
    missing = []
    for label, pot in jobs:
        k = cache.key("equation", label, pot, _eq_source_hash(), tol.__dict__)
        hit = _decode(cache.get("equations", k)) if use_cache else None
        if hit is not None:
            done[(label, pot)] = hit
        else:
            missing.append((label, pot))

    def report(label, pot):
        if progress is not None:
            progress(len(done), len(jobs), label, pot)

    n_workers = workers or min(len(missing), os.cpu_count() or 1)
    if use_cache and len(missing) > 1 and n_workers > 1:
        with ProcessPoolExecutor(max_workers=n_workers) as pool:
            for label, pot, dicts in pool.map(_work, [(lab, pot, tol) for lab, pot in missing]):
                done[(label, pot)] = [_check_from_dict(d) for d in dicts]
                report(label, pot)
    for label, pot in missing:
        if (label, pot) not in done:
            eq = next(e for e in EQUATIONS if e.label == label)
            done[(label, pot)] = check_equation(eq, pot, tol=tol, use_cache=use_cache)
            report(label, pot)
    res = []
    for eq in EQUATIONS:
        for pot in eq.potentials:
            if (eq.label, pot) not in done:
                continue
            checks = done[(eq.label, pot)]
            for conv in sorted({c.convention for c in checks}):
                sub = tuple(c for c in checks if c.convention == conv)
                v, m, kind = _fold(sub)
                res.append(EquationVerdict(eq.label, eq.ref, pot, conv, v, m, sub, eq.note, kind))
    return res


# ---- printed bounds (eq. sij, eq. d_dot): limits and monotonicity, symbolically ---------------------------

@dataclass(frozen=True)
class BoundCheck:
    label: str
    ref: str
    statement: str
    verdict: str
    method: str
    detail: str

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def bound_checks(*, use_cache: bool = True) -> list[BoundCheck]:
    """The printed bounds (cached by the source hash: ``sympy.limit`` takes seconds)."""
    k = cache.key("bounds", _eq_source_hash())
    hit = cache.get("bounds", k) if use_cache else None
    if isinstance(hit, list):
        try:
            return [BoundCheck(**d) for d in hit]
        except TypeError:
            pass  # a corrupt entry is a miss
    out = _bound_checks()
    if use_cache:
        cache.put("bounds", k, [b.to_dict() for b in out])
    return out


def _bound_checks() -> list[BoundCheck]:
    """s(d) in (e^-lambda, e^lambda) and d-dot = tanh(e/2) in (-1, 1), D* in (d_nom e^-lambda, d_nom e^lambda).

    Symbolic: the limits at d -> +-oo equal the printed endpoints, and the derivative is a product of
    factors each positive for all real d (so the function is strictly increasing and never attains them).
    """
    ed = build_model("cubic", "asp", "quadratic").edge
    d, e = M.D, sp.Symbol("e", real=True)
    out = []
    s = ed.s
    lo, hi = sp.limit(s, d, -sp.oo), sp.limit(s, d, sp.oo)
    ds = sp.diff(s, d)
    # ds/dd = s * lambda/2 * sech^2((d - d_nom)/2): every factor is > 0 for real d and lambda > 0
    pos = sp.simplify(ds - s * M.LAM / 2 * (1 - sp.tanh((d - M.D_NOM) / 2) ** 2)) == 0
    ok = sp.simplify(lo - sp.exp(-M.LAM)) == 0 and sp.simplify(hi - sp.exp(M.LAM)) == 0 and pos
    out.append(BoundCheck("sij_range", "eq. (sij)", "s_ij in (e^-lambda, e^lambda)", EQUAL if ok else NOT_EQUAL,
                          "symbolic limits + derivative form",
                          f"lim d->-oo s = {lo}, lim d->+oo s = {hi}, ds/dd = s*lambda/2*(1 - tanh^2((d-d_nom)/2)) "
                          f"{'(strictly positive: exp > 0, lambda > 0, |tanh| < 1)' if pos else '(form not confirmed)'}"))
    dd = sp.tanh(e / 2)
    lo2, hi2 = sp.limit(dd, e, -sp.oo), sp.limit(dd, e, sp.oo)
    ok2 = lo2 == -1 and hi2 == 1
    out.append(BoundCheck("d_dot_range", "eq. (d_dot)", "d_ij-dot in (-1, 1)", EQUAL if ok2 else NOT_EQUAL,
                          "symbolic limits + monotone tanh", f"limits {lo2}, {hi2}; d/de tanh(e/2) = (1 - tanh^2)/2 > 0"))
    Dl, Dh = sp.limit(ed.Dstar, d, -sp.oo), sp.limit(ed.Dstar, d, sp.oo)
    ok3 = sp.simplify(Dl - M.D_NOM * sp.exp(-M.LAM)) == 0 and sp.simplify(Dh - M.D_NOM * sp.exp(M.LAM)) == 0 and pos
    out.append(BoundCheck("Dstar_range", "eq. (D*) with eq. (sij)", "D*_ij in (d_nom e^-lambda, d_nom e^lambda)",
                          EQUAL if ok3 else NOT_EQUAL, "symbolic limits", f"limits {Dl}, {Dh}"))
    return out
