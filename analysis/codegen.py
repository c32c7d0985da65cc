"""Lowering of the sympy trees to CasADi Functions (no equation is written again by hand).

The walker :func:`to_casadi` maps a sympy tree node by node onto CasADi SX operations. The kernels:

``flexflock_field``  (x, y) -> (X[2], H[3])                      field gradient and Hessian entries
``flexflock_edge``   (Xi[2], Xj[2], d, p[4]) -> mu, s, Dstar, e, ddot, pval, F[2], g_e, K, H
``flexflock_agent``  (theta, H[3], G[2], Ni, k_f) -> v, omega, xdot, ydot, thdot, E, vdot_term

``p = [d_nom, lambda, k_f, r]`` everywhere.
"""
from __future__ import annotations

from functools import lru_cache

import casadi as ca
import sympy as sp

from flexflock_base.errors import InvalidArgument

from . import model as M
from ._parse import X as SX_X
from ._parse import Y as SX_Y
from .kernelset import Kernels

_FUNCS = {
    sp.exp: ca.exp, sp.log: ca.log, sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan,
    sp.tanh: ca.tanh, sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.atan: ca.atan, sp.Abs: ca.fabs,
    sp.sign: ca.sign,
}


def to_casadi(expr: sp.Expr, symbols: dict) -> ca.SX:
    """Translate a sympy expression into CasADi, mapping sympy symbols through ``symbols``."""
    memo: dict = {}

    def rec(e):
        hit = memo.get(e)
        if hit is not None:
            return hit
        if e.is_Symbol:
            if e not in symbols:
                raise InvalidArgument(f"symbol {e} has no CasADi counterpart")
            out = symbols[e]
        elif e.is_Number or e.is_NumberSymbol:
            out = ca.SX(float(e))
        elif e.is_Add:
            out = rec(e.args[0])
            for a in e.args[1:]:
                out = out + rec(a)
        elif e.is_Mul:
            out = rec(e.args[0])
            for a in e.args[1:]:
                out = out * rec(a)
        elif e.is_Pow:
            base, ex = e.args
            b = rec(base)
            if ex == sp.S.Half:
                out = ca.sqrt(b)
            elif ex == -sp.S.Half:
                out = 1 / ca.sqrt(b)
            elif ex.is_Integer:
                n = int(ex)
                out = 1 / (b ** (-n)) if n < 0 else b ** n
            else:
                out = b ** rec(ex)
        elif e.func in _FUNCS:
            out = _FUNCS[e.func](*[rec(a) for a in e.args])
        else:
            raise InvalidArgument(f"cannot lower {e.func.__name__} to CasADi")
        memo[e] = out
        return out

    return rec(sp.sympify(expr))  # sympify of an existing sympy tree (never of user text)


EDGE_OUT = ("mu", "s", "Dstar", "e", "ddot", "pval", "F", "g_e", "K", "H")
AGENT_OUT = ("v", "omega", "xdot", "ydot", "thdot", "E", "vdot_term")
FIELD_OUT = ("X", "H")


def _param_syms():
    p = ca.SX.sym("p", 4)
    return p, {M.D_NOM: p[0], M.LAM: p[1], M.K_F: p[2], M.R: p[3]}


@lru_cache(maxsize=64)
def _kernels_cached(model: M.Model) -> Kernels:
    # field kernel
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    fs = {SX_X: x, SX_Y: y}
    gx, gy = model.field.grad
    hxx, hxy, hyy = model.field.hessian
    field = ca.Function("flexflock_field", [x, y],
                        [ca.vertcat(to_casadi(gx, fs), to_casadi(gy, fs)),
                         ca.vertcat(to_casadi(hxx, fs), to_casadi(hxy, fs), to_casadi(hyy, fs))],
                        ["x", "y"], list(FIELD_OUT))
    # edge kernel
    Xi, Xj, d = ca.SX.sym("Xi", 2), ca.SX.sym("Xj", 2), ca.SX.sym("d")
    p, ps = _param_syms()
    es = {M.XIX: Xi[0], M.XIY: Xi[1], M.XJX: Xj[0], M.XJY: Xj[1], M.D: d, **ps}
    ed = model.edge
    outs = [to_casadi(ed.mu, es), to_casadi(ed.s, es), to_casadi(ed.Dstar, es), to_casadi(ed.e, es),
            to_casadi(ed.ddot, es), to_casadi(ed.p, es),
            ca.vertcat(to_casadi(ed.F[0], es), to_casadi(ed.F[1], es)),
            to_casadi(ed.g_e, es), to_casadi(ed.K, es), to_casadi(ed.H, es)]
    edge = ca.Function("flexflock_edge", [Xi, Xj, d, p], outs, ["Xi", "Xj", "d", "p"], list(EDGE_OUT))
    # agent kernel
    th, H, G, Ni, kf = ca.SX.sym("theta"), ca.SX.sym("H", 3), ca.SX.sym("G", 2), ca.SX.sym("Ni"), ca.SX.sym("k_f")
    ags = {M.TH: th, M.HXX: H[0], M.HXY: H[1], M.HYY: H[2], M.GX: G[0], M.GY: G[1], M.NI: Ni, M.K_F: kf}
    ag = model.agent
    agent = ca.Function("flexflock_agent", [th, H, G, Ni, kf],
                        [to_casadi(getattr(ag, k), ags) for k in AGENT_OUT],
                        ["theta", "H", "G", "Ni", "k_f"], list(AGENT_OUT))
    return Kernels(field=field, edge=edge, agent=agent, model_key=model.key)


def kernels(model: M.Model) -> Kernels:
    """Generated kernels of ``model`` (cached per model)."""
    return _kernels_cached(model)
