"""Numeric evaluation of sympy trees with mpmath, once per distinct subexpression.

The derived expressions share large subtrees (every edge term repeats mu, s, e, ...); ``sympy.lambdify``
prints the tree as text, which costs more than the evaluation itself for the instance expressions here.
"""
from __future__ import annotations

import mpmath
import sympy as sp

MP_FUNCS = {sp.exp: "exp", sp.log: "log", sp.sin: "sin", sp.cos: "cos", sp.tan: "tan", sp.tanh: "tanh",
             sp.sinh: "sinh", sp.cosh: "cosh", sp.atan: "atan"}


def mp_eval(expr, values: dict):
    """Evaluate a sympy tree with mpmath, once per distinct subexpression (the trees here share subtrees)."""
    memo: dict = {}

    def rec(e):
        hit = memo.get(e)
        if hit is not None:
            return hit
        if e.is_Symbol:
            out = values[e]
        elif e.is_Number or e.is_NumberSymbol:
            out = mpmath.mpmathify(e.evalf(mpmath.mp.dps))
        elif e.is_Add:
            out = mpmath.fsum(rec(a) for a in e.args)
        elif e.is_Mul:
            out = mpmath.fprod(rec(a) for a in e.args)
        elif e.is_Pow:
            out = mpmath.power(rec(e.args[0]), rec(e.args[1]))
        elif e.func in MP_FUNCS:
            out = getattr(mpmath, MP_FUNCS[e.func])(*[rec(a) for a in e.args])
        else:
            raise ValueError(f"no mpmath counterpart for {e.func}")
        memo[e] = out
        return out

    return rec(expr)
