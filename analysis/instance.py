"""A symbolic instance of the closed loop with a *generic* field, used to check the printed equations.

The field enters the proofs only through X_i = grad J(x_i, y_i) and H_i = Hess J(x_i, y_i); here they
are independent symbols (H_i symmetric), and the kinematics give X_i' = H_i (cos th_i, sin th_i)^T v_i.
An identity that holds on this instance therefore holds for every C^2 field on that graph.

Edge sums: ``esum(f, "ordered")`` sums over both (i, j) and (j, i) for each undirected edge -- the
reading under which the paper's eq. (v_dot_expres) is exact; ``"unordered"`` sums once per edge.
"""
from __future__ import annotations

import math
from functools import cached_property

import sympy as sp

from . import model as M

CONVENTIONS = ("ordered", "unordered")


class Geometry:
    """The unit vectors of the proofs, from ``X`` (gradients), ``th`` (headings) and ``edge("mu", i, j)``:
    shared by the graph instances here and the generic edge of :mod:`analysis.generic`."""

    def o_mu(self, i, j):
        mu = self.edge("mu", i, j)
        return ((self.X[j][0] - self.X[i][0]) / mu, (self.X[j][1] - self.X[i][1]) / mu)

    def o(self, i):
        return (sp.cos(self.th[i]), sp.sin(self.th[i]))

    def o_perp(self, i):
        return (sp.sin(self.th[i]), -sp.cos(self.th[i]))


class Instance(Geometry):
    """Generic-field closed loop of ``model`` on ``n`` agents and undirected ``edges`` (i < j)."""

    def __init__(self, model: M.Model, n: int, edges, name: str):
        self.model, self.n, self.name = model, n, name
        self.edges = tuple(sorted((min(i, j), max(i, j)) for i, j in edges))
        self.X = [sp.symbols(f"X_{i}x X_{i}y", real=True) for i in range(n)]
        self.Hm = [sp.symbols(f"H_{i}xx H_{i}xy H_{i}yy", real=True) for i in range(n)]
        self.th = [sp.Symbol(f"theta_{i}", real=True) for i in range(n)]
        self.dsym = {e: sp.Symbol(f"d_{e[0]}{e[1]}", real=True) for e in self.edges}
        self.nbrs = {i: [j for e in self.edges for j in e if i in e and j != i] for i in range(n)}

    # ---- per-edge quantities -------------------------------------------------------------
    def _sub(self, i, j):
        d = self.dsym[(min(i, j), max(i, j))]
        return {M.XIX: self.X[i][0], M.XIY: self.X[i][1], M.XJX: self.X[j][0], M.XJY: self.X[j][1], M.D: d}

    def edge(self, attr: str, i: int, j: int):
        val = getattr(self.model.edge, attr)
        sub = self._sub(i, j)
        return tuple(v.xreplace(sub) for v in val) if isinstance(val, tuple) else val.xreplace(sub)

    def d(self, i, j):
        return self.dsym[(min(i, j), max(i, j))]

    def N(self, i):
        return len(self.nbrs[i])

    def Hmul(self, i, vec):
        hxx, hxy, hyy = self.Hm[i]
        return (hxx * vec[0] + hxy * vec[1], hxy * vec[0] + hyy * vec[1])

    # ---- derived agent quantities -----------------------------------------------------------
    @cached_property
    def P(self):
        return [sum((self.edge("p", i, j) for j in self.nbrs[i]), sp.Integer(0)) for i in range(self.n)]

    @cached_property
    def G(self):
        """G_i = dP_i/dX_i, derived by differentiation."""
        return [(sp.diff(self.P[i], self.X[i][0]), sp.diff(self.P[i], self.X[i][1])) for i in range(self.n)]

    def _agent(self, attr, i):
        hxx, hxy, hyy = self.Hm[i]
        sub = {M.TH: self.th[i], M.HXX: hxx, M.HXY: hxy, M.HYY: hyy,
               M.GX: self.G[i][0], M.GY: self.G[i][1], M.NI: sp.Integer(max(self.N(i), 1))}
        return getattr(self.model.agent, attr).xreplace(sub)  # keys are symbols: xreplace is exact and fast

    @cached_property
    def v(self):
        return [self._agent("v", i) for i in range(self.n)]

    @cached_property
    def omega(self):
        return [self._agent("omega", i) for i in range(self.n)]

    @cached_property
    def E(self):
        return [self._agent("E", i) for i in range(self.n)]

    @cached_property
    def Xdot(self):
        """X_i' = H_i (x_i', y_i')^T with the unicycle kinematics (chain rule)."""
        return [self.Hmul(i, (self.v[i] * sp.cos(self.th[i]), self.v[i] * sp.sin(self.th[i])))
                for i in range(self.n)]

    @cached_property
    def rates(self) -> dict:
        r = {}
        for i in range(self.n):
            r[self.X[i][0]], r[self.X[i][1]] = self.Xdot[i]
            r[self.th[i]] = self.omega[i]
        for (i, j), d in self.dsym.items():
            r[d] = self.edge("ddot", i, j)
        return r

    def ddt(self, expr):
        """Time derivative along the closed loop (chain rule over every state symbol)."""
        return sum((sp.diff(expr, s) * rate for s, rate in self.rates.items() if expr.has(s)), sp.Integer(0))

    @cached_property
    def V(self):
        return sum(self.P, sp.Integer(0)) + sp.Rational(1, 2) * sum(
            (sp.cos(t) ** 2 + sp.sin(t) ** 2 for t in self.th), sp.Integer(0))

    @cached_property
    def Vdot(self):
        return self.ddt(self.V)

    # ---- sums ---------------------------------------------------------------------------------
    def pairs(self, convention: str):
        if convention == "ordered":
            return [(i, j) for i, j in self.edges] + [(j, i) for i, j in self.edges]
        if convention == "unordered":
            return list(self.edges)
        raise ValueError(convention)

    def esum(self, f, convention: str):
        return sum((f(i, j) for i, j in self.pairs(convention)), sp.Integer(0))

    def asum(self, f):
        return sum((f(i) for i in range(self.n)), sp.Integer(0))

    # ---- numeric sampling domain --------------------------------------------------------------
    def free_symbols(self):
        syms = [s for xy in self.X for s in xy] + [s for h in self.Hm for s in h] + list(self.th)
        syms += list(self.dsym.values()) + list(M.PARAMS)
        return syms

    def sample(self, rng) -> dict:
        """One random point: X, H in [-3, 3], theta in [-pi, pi], d in d_nom + [-3, 3],
        d_nom in [1, 3], lambda in [0.2, 1.5], k_f in [0.5, 2], r = 1.5 max mu + 1 (so 0 < mu < r)."""
        vals = {}
        for xy in self.X:
            for s in xy:
                vals[s] = rng.uniform(-3, 3)
        for h in self.Hm:
            for s in h:
                vals[s] = rng.uniform(-3, 3)
        for t in self.th:
            vals[t] = rng.uniform(-math.pi, math.pi)
        dn = rng.uniform(1, 3)
        vals[M.D_NOM], vals[M.LAM], vals[M.K_F] = dn, rng.uniform(0.2, 1.5), rng.uniform(0.5, 2)
        for d in self.dsym.values():
            vals[d] = dn + rng.uniform(-3, 3)
        mus = [math.dist(tuple(vals[s] for s in self.X[i]), tuple(vals[s] for s in self.X[j]))
               for i, j in self.edges]
        vals[M.R] = 1.5 * max(mus + [1.0]) + 1.0
        return vals


def standard_instances(model: M.Model):
    """The graphs the printed equations are checked on: a path (degrees 1, 2, 1) and a triangle."""
    return [Instance(model, 3, [(0, 1), (1, 2)], "path P3"), Instance(model, 3, [(0, 1), (1, 2), (0, 2)], "triangle K3")]
