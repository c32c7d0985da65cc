"""Compare a printed form with a derived form: symbolic first, then numeric at random points.

Returns a :class:`Comparison`: ``equal`` (method ``symbolic`` or ``numeric``, labelled), ``not_equal``
(with the simplified difference and a witness point re-evaluated at twice the precision), or
``undecided``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import mpmath
import numpy as np
import sympy as sp

from .mpeval import mp_eval
from .tolerances import COMPARE, CompareOptions

EQUAL, NOT_EQUAL, UNDECIDED = "equal", "not_equal", "undecided"


@dataclass(frozen=True)
class Comparison:
    verdict: str
    method: str
    difference: str = ""
    witness: dict = field(default_factory=dict)
    lhs_at_witness: str = ""
    rhs_at_witness: str = ""
    ratio_at_witness: str = ""
    component: int | None = None
    points: int = 0

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _atomize_sqrt(expr):
    """Replace sqrt(b) by a positive symbol so that polynomial cancellation can see through it."""
    bases = {a.base for a in expr.atoms(sp.Pow) if a.exp.is_Rational and a.exp.q == 2}
    sub = {sp.sqrt(b): sp.Symbol(f"_m{k}", positive=True) for k, b in enumerate(sorted(bases, key=sp.default_sort_key))}
    return expr.subs(sub) if sub else expr


def symbolic_zero(expr, tol: CompareOptions = COMPARE) -> bool:
    """True when a cheap symbolic pipeline reduces ``expr`` to 0 (False means: not shown)."""
    if expr == 0:
        return True
    if tol.expand_max_ops <= 0:
        # numbers only: just an atom (no operation) would pass the size gate below, and an atom other than 0
        # never reduces to 0; count_ops would walk the whole tree to find that out
        return False
    if sp.count_ops(expr) > tol.expand_max_ops:
        return False
    t = sp.expand(expr)
    if t == 0:
        return True
    t = sp.expand(_atomize_sqrt(t))
    if t == 0:
        return True
    if sp.count_ops(expr) <= tol.symbolic_max_ops:
        try:
            if sp.simplify(expr.rewrite(sp.exp)) == 0:
                return True
            if sp.simplify(sp.together(_atomize_sqrt(expr.rewrite(sp.exp)))) == 0:
                return True
        # sympy's simplify fails on exotic forms with no fixed set of types (PolynomialError, TypeError,
        # NotImplementedError, RecursionError, ...); any failure only means "not shown", the safe answer
        except Exception:  # noqa: BLE001
            return False
    return False


def _fmt(v) -> str:
    return mpmath.nstr(v, 12) if v is not None else "nan"


def _eval(expr, values):
    try:
        v = mp_eval(expr, values)
    except (ZeroDivisionError, ValueError, OverflowError, TypeError):
        return None
    v = mpmath.mpmathify(v)
    if isinstance(v, mpmath.mpc):
        if abs(v.imag) > 0:
            return None
        v = v.real
    if not mpmath.isfinite(v):
        return None
    return v


def compare(lhs, rhs, instance, *, tol: CompareOptions = COMPARE, seed: int | None = None) -> Comparison:
    """Compare two sympy expressions (or equal-length lists of them) on ``instance``."""
    lhs = list(lhs) if isinstance(lhs, (list, tuple)) else [lhs]
    rhs = list(rhs) if isinstance(rhs, (list, tuple)) else [rhs]
    if len(lhs) != len(rhs):
        raise ValueError("sides have different lengths")
    diffs = [sp.sympify(a) - sp.sympify(b) for a, b in zip(lhs, rhs)]
    syms = instance.free_symbols()
    rng = np.random.default_rng(tol.seed if seed is None else seed)
    points = [instance.sample(rng) for _ in range(tol.n_points)]
    fns = [(sp.sympify(a), sp.sympify(b)) for a, b in zip(lhs, rhs)]  # evaluated by mp_eval (shared subtrees once)
    # A cheap numeric screen first: a difference found here is re-verified at twice the precision and is
    # a definitive "not equal"; only sides that pass the screen are worth symbolic simplification.
    found, evaluated = _scan(fns, syms, points[: tol.screen_points], tol)
    if found is not None:
        k, pt = found
        return _witness(k, *fns[k], syms, pt, diffs[k], tol, evaluated)
    if all(symbolic_zero(dd, tol) for dd in diffs):
        return Comparison(EQUAL, "symbolic")
    found, evaluated = _scan(fns, syms, points, tol)
    if found is not None:
        k, pt = found
        return _witness(k, *fns[k], syms, pt, diffs[k], tol, evaluated)
    if evaluated == 0:
        return Comparison(UNDECIDED, "numeric: no point where both sides are defined", points=0)
    return Comparison(EQUAL, f"numeric: {len(points)} random points x {len(fns)} components at "
                      f"{tol.dps} digits (symbolic simplification inconclusive)", points=evaluated)


def _scan(fns, syms, points, tol):
    """((component, point) of the first difference beyond ``tol.rel_tol`` or None, number of evaluations)."""
    evaluated = 0
    for pt in points:
        with mpmath.workdps(tol.dps):
            args = {s: mpmath.mpf(pt[s]) for s in syms}
            for k, (fa, fb) in enumerate(fns):
                a, b = _eval(fa, args), _eval(fb, args)
                if a is None or b is None:
                    continue
                evaluated += 1
                if abs(a - b) > tol.rel_tol * (1 + abs(a) + abs(b)):
                    return (k, pt), evaluated
    return None, evaluated


_PRINT_MAX_NODES = 3000


def _tree_size(expr, cap: int) -> int:
    """Number of nodes of ``expr``'s tree, counted up to ``cap``."""
    n = 0
    for _ in sp.preorder_traversal(expr):
        n += 1
        if n >= cap:
            break
    return n


def _witness(k, fa, fb, syms, pt, diff, tol, evaluated) -> Comparison:
    with mpmath.workdps(2 * tol.dps):  # re-verify at twice the precision before calling it a witness
        args = {s: mpmath.mpf(pt[s]) for s in syms}
        a, b = _eval(fa, args), _eval(fb, args)
        if a is None or b is None or abs(a - b) <= tol.rel_tol * (1 + abs(a) + abs(b)):
            return Comparison(UNDECIDED, "numeric difference vanished at higher precision", points=evaluated)
        ratio = _fmt(a / b) if b != 0 else "inf"
    # the difference is for the reader: simplified when small, printed when moderate, else only its size (printing
    # a large sympy tree costs more than finding the witness)
    nodes = _tree_size(diff, _PRINT_MAX_NODES)
    if nodes <= 4 * tol.witness_simplify_max_ops and sp.count_ops(diff) <= tol.witness_simplify_max_ops:
        try:
            dstr = str(sp.simplify(diff))
        except Exception:  # noqa: BLE001  (as in symbolic_zero: only the text for the reader, shown unsimplified)
            dstr = str(diff)
    elif nodes < _PRINT_MAX_NODES:
        text = str(diff)
        dstr = text if len(text) <= 400 else f"{text[:400]}... ({nodes} tree nodes; not simplified)"
    else:
        dstr = f"(more than {_PRINT_MAX_NODES} tree nodes; not printed)"
    used = {str(s): float(pt[s]) for s in diff.free_symbols & set(syms)}
    return Comparison(NOT_EQUAL, f"numeric witness at {2 * tol.dps} digits", difference=dstr, witness=used,
                      lhs_at_witness=_fmt(a), rhs_at_witness=_fmt(b), ratio_at_witness=ratio, component=k,
                      points=evaluated)
