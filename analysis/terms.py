"""The sides of the printed equations as structured data, evaluated on a concrete graph or on a generic edge.

A side is one of

* :class:`PerPair`: a quantity listed for every ordered pair (i, j) of the graph (e.g. mu_ij');
* :class:`PerAgent`: a quantity listed for every agent, optionally plus a sum over its neighbours;
* :class:`Lin`: a linear combination of edge sums (:func:`esum`), agent sums (:func:`asum`) and the derived
  whole-graph quantities :data:`VDOT` (dV/dt), :data:`PDOT_SUM` (sum_i P_i') and :data:`X_PART`
  (sum_i dV/dX_i X_i').

``side.instance(inst, conv)`` builds the sympy expression on an :class:`analysis.instance.Instance` (what the
numeric comparison evaluates). ``Lin.formal(ctx, conv)`` gives the normal form on a
:class:`analysis.generic.GenericPair`: a pair ``(U, A)`` meaning ``sum over undirected edges {a, b} of U(a, b)
+ sum over agents a of A(a)``, with the per-agent terms G_i, N_i opaque. An edge sum over ordered pairs gives
``U = f(a, b) + f(b, a)``, over unordered pairs (i < j) ``U = f(a, b)``.

The derived quantities in normal form (why each is exact for every graph):
``V = sum_i P_i + 1/2 sum_i (cos^2 + sin^2)`` and ``P_i = sum_{j in N_i} p_ij``, and ``sum_i sum_{j in N_i}`` is
the sum over ordered pairs; d/dt of a finite sum is the sum of the d/dt, and p_ij depends on the state only
through X_i, X_j and d_ij (checked by :func:`edge_term_is_local`), so its time derivative is the chain rule on
the generic edge. Likewise ``dV/dX_k = sum_{ordered (i,j)} dp_ij/dX_k`` picks the pairs that contain k.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from . import model as M


def flat(lst):
    return [c for item in lst for c in (item if isinstance(item, (tuple, list)) else (item,))]


def _vec(x):
    return tuple(x) if isinstance(x, (tuple, list)) else (x,)


def _vadd(a, b):
    a, b = _vec(a), _vec(b)
    if len(a) != len(b):
        raise ValueError("summands of a per-agent side have different lengths")
    return tuple(x + y for x, y in zip(a, b))


@dataclass(frozen=True)
class PerPair:
    """``f(ctx, i, j)`` for every ordered pair (i, j); a scalar or a tuple."""

    f: Callable

    def instance(self, inst, conv: str):
        return flat([self.f(inst, i, j) for i, j in inst.pairs("ordered")])

    def __call__(self, inst, conv: str):
        return self.instance(inst, conv)


@dataclass(frozen=True)
class PerAgent:
    """``f(ctx, i) + sum_{j in N_i} nsum(ctx, i, j)`` for every agent i (either part may be absent)."""

    f: Callable | None = None
    nsum: Callable | None = None

    def at(self, ctx, i, nbrs):
        total = self.f(ctx, i) if self.f is not None else None
        if self.nsum is not None:
            for j in nbrs:
                term = self.nsum(ctx, i, j)
                total = term if total is None else _vadd(total, term)
        return total if total is not None else sp.Integer(0)

    def instance(self, inst, conv: str):
        return flat([self.at(inst, i, inst.nbrs[i]) for i in range(inst.n)])

    def __call__(self, inst, conv: str):
        return self.instance(inst, conv)


# ---- linear combinations of sums ---------------------------------------------------------------------------

@dataclass(frozen=True)
class _ESum:
    f: Callable
    fixed: str | None = None  # a sum always over ordered pairs, whatever the convention

    def instance(self, inst, conv):
        c = self.fixed or (conv if conv != "n/a" else "ordered")
        return inst.esum(lambda i, j: self.f(inst, i, j), c)

    def formal(self, ctx, conv):
        c = self.fixed or (conv if conv != "n/a" else "ordered")
        u = self.f(ctx, 0, 1) + (self.f(ctx, 1, 0) if c == "ordered" else 0)
        return u, sp.Integer(0)


@dataclass(frozen=True)
class _ASum:
    f: Callable

    def instance(self, inst, conv):
        return inst.asum(lambda i: self.f(inst, i))

    def formal(self, ctx, conv):
        return sp.Integer(0), self.f(ctx, 0)


def _theta_term(t):
    return sp.Rational(1, 2) * (sp.cos(t) ** 2 + sp.sin(t) ** 2)


def _edge_p_dot(ctx):
    return ctx.ddt(ctx.edge("p", 0, 1)) + ctx.ddt(ctx.edge("p", 1, 0))


def _edge_x_part(ctx):
    out = sp.Integer(0)
    for i, j in ((0, 1), (1, 0)):
        p = ctx.edge("p", i, j)
        out += sum(sp.diff(p, ctx.X[k][c]) * ctx.Xdot[k][c] for k in (i, j) for c in range(2))
    return out


@dataclass(frozen=True)
class _Derived:
    name: str
    inst_fn: Callable
    formal_fn: Callable

    def instance(self, inst, conv):
        return self.inst_fn(inst)

    def formal(self, ctx, conv):
        return self.formal_fn(ctx)


VDOT_ATOM = _Derived("dV/dt", lambda inst: inst.Vdot,
                     lambda ctx: (_edge_p_dot(ctx), ctx.ddt(_theta_term(ctx.th[0]))))
PDOT_ATOM = _Derived("sum_i P_i'", lambda inst: inst.asum(lambda i: inst.ddt(inst.P[i])),
                     lambda ctx: (_edge_p_dot(ctx), sp.Integer(0)))
XPART_ATOM = _Derived("sum_i dV/dX_i X_i'", lambda inst: inst.asum(
    lambda i: sum(sp.diff(inst.V, inst.X[i][c]) * inst.Xdot[i][c] for c in range(2))),
    lambda ctx: (_edge_x_part(ctx), sp.Integer(0)))


@dataclass(frozen=True)
class Lin:
    """``sum_k coef_k atom_k`` with coefficients in the model parameters only."""

    terms: tuple  # ((coef, atom), ...)

    def __add__(self, other):
        return Lin(self.terms + _lin(other).terms)

    def __sub__(self, other):
        return self + (-1) * _lin(other)

    def __neg__(self):
        return (-1) * self

    def __rmul__(self, c):
        c = sp.sympify(c)  # a coefficient built in code from numbers and parameter symbols, never user text
        if c.free_symbols - set(M.PARAMS):
            raise ValueError(f"coefficient {c} is not a function of the parameters only")
        return Lin(tuple((c * k, a) for k, a in self.terms))

    __mul__ = __rmul__

    def instance(self, inst, conv: str):
        return sum((k * a.instance(inst, conv) for k, a in self.terms), sp.Integer(0))

    def __call__(self, inst, conv: str):
        return self.instance(inst, conv)

    def formal(self, ctx, conv: str):
        u, ag = sp.Integer(0), sp.Integer(0)
        for k, a in self.terms:
            du, da = a.formal(ctx, conv)
            u, ag = u + k * du, ag + k * da
        return u, ag


def _lin(x) -> Lin:
    if not isinstance(x, Lin):
        raise TypeError(f"cannot combine {type(x).__name__} with a sum")
    return x


def esum(f, fixed: str | None = None) -> Lin:
    """sum over (i, j) in E of ``f(ctx, i, j)`` (under the checked convention unless ``fixed``)."""
    return Lin(((sp.Integer(1), _ESum(f, fixed)),))


def asum(f) -> Lin:
    """sum over agents of ``f(ctx, i)``."""
    return Lin(((sp.Integer(1), _ASum(f)),))


VDOT = Lin(((sp.Integer(1), VDOT_ATOM),))
PDOT_SUM = Lin(((sp.Integer(1), PDOT_ATOM),))
X_PART = Lin(((sp.Integer(1), XPART_ATOM),))


def edge_term_is_local(model: M.Model) -> bool:
    """p_ij depends on the state only through X_i, X_j and d_ij (premise of the normal forms above)."""
    allowed = {M.XIX, M.XIY, M.XJX, M.XJY, M.D, *M.PARAMS}
    return model.edge.p.free_symbols <= allowed
