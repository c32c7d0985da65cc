"""One generic edge of an arbitrary graph, with opaque per-agent terms: the context of the structural proofs.

:class:`GenericPair` offers the interface of :class:`analysis.instance.Instance` (``edge``, ``o_mu``, ``G``,
``Xdot``, ``rates``, ``ddt``, ...) for two agents ``0`` and ``1`` joined by one undirected edge, the
representative of *every* edge of *every* graph. What depends on the rest of the graph is opaque:

* ``G_i = dP_i/dX_i`` is a free 2-vector per agent (it sums over all of agent i's neighbours);
* ``N_i`` is a free positive symbol (the degree);
* at :data:`ANY_INPUTS` level also the inputs ``v_i``, ``omega_i`` and the rate ``d_ij'`` are free symbols,
  so a lemma proved there holds for any motion obeying the unicycle kinematics ``X_i' = H_i o_i^T v_i``.

At :data:`CLOSED_LOOP` level the inputs are the controller of eq. (flocking_controller) in the opaque G_i
and ``d_ij' = tanh(e_ij / 2)``. The field enters only through X_i and the (symmetric) Hessian H_i, both
free symbols, so every lemma proved here holds for every C^2 field.
"""
from __future__ import annotations

from functools import cached_property

import mpmath
import numpy as np
import sympy as sp

from . import model as M
from .instance import Geometry
from .mpeval import MP_FUNCS, mp_eval

ANY_INPUTS, CLOSED_LOOP = "any inputs", "closed loop"
LEVELS = (ANY_INPUTS, CLOSED_LOOP)
#: what a lemma proved at a level holds for (appears in the verdict's method)
LEVEL_SCOPE = {ANY_INPUTS: "for any inputs v_i, omega_i and any rate of d_ij",
               CLOSED_LOOP: "along the closed loop, dP_i/dX_i left unspecified"}


class GenericPair(Geometry):
    """Agents 0 and 1 of an arbitrary graph, joined by one edge (its auxiliary state ``d_01``).

    Parameters
    ----------
    model : analysis.model.Model
    level : str
        :data:`ANY_INPUTS` or :data:`CLOSED_LOOP`.
    """

    n = 2
    name = "generic edge"

    def __init__(self, model: M.Model, level: str = CLOSED_LOOP):
        if level not in LEVELS:
            raise ValueError(f"unknown level {level!r}")
        self.model, self.level = model, level
        self.X = [sp.symbols(f"X_{i}x X_{i}y", real=True) for i in range(2)]
        self.Hm = [sp.symbols(f"H_{i}xx H_{i}xy H_{i}yy", real=True) for i in range(2)]
        self.th = [sp.Symbol(f"theta_{i}", real=True) for i in range(2)]
        self.dsym = {(0, 1): sp.Symbol("d_01", real=True)}
        self.Gs = [sp.symbols(f"G_{i}x G_{i}y", real=True) for i in range(2)]
        self.Nsym = [sp.Symbol(f"N_{i}", positive=True) for i in range(2)]
        self.vin = [sp.Symbol(f"v_{i}", real=True) for i in range(2)]
        self.win = [sp.Symbol(f"omega_{i}", real=True) for i in range(2)]
        self.drate = sp.Symbol("ddot_01", real=True)

    # ---- per-edge quantities (same substitution as Instance) ------------------------------
    def d(self, i, j):
        return self.dsym[(0, 1)]

    def edge(self, attr: str, i: int, j: int):
        val = getattr(self.model.edge, attr)
        sub = {M.XIX: self.X[i][0], M.XIY: self.X[i][1], M.XJX: self.X[j][0], M.XJY: self.X[j][1],
               M.D: self.d(i, j)}
        return tuple(v.xreplace(sub) for v in val) if isinstance(val, tuple) else val.xreplace(sub)

    def N(self, i):
        return self.Nsym[i]

    def Hmul(self, i, vec):
        hxx, hxy, hyy = self.Hm[i]
        return (hxx * vec[0] + hxy * vec[1], hxy * vec[0] + hyy * vec[1])

    # ---- per-agent quantities (G_i opaque) ---------------------------------------------------
    @property
    def G(self):
        return self.Gs

    def _agent(self, attr, i):
        hxx, hxy, hyy = self.Hm[i]
        sub = {M.TH: self.th[i], M.HXX: hxx, M.HXY: hxy, M.HYY: hyy,
               M.GX: self.Gs[i][0], M.GY: self.Gs[i][1], M.NI: self.Nsym[i]}
        return getattr(self.model.agent, attr).xreplace(sub)  # keys are symbols: xreplace is exact and fast

    @cached_property
    def v(self):
        if self.level == ANY_INPUTS:
            return list(self.vin)
        return [self._agent("v", i) for i in range(2)]

    @cached_property
    def omega(self):
        if self.level == ANY_INPUTS:
            return list(self.win)
        return [self._agent("omega", i) for i in range(2)]

    @cached_property
    def E(self):
        return [self._agent("E", i) for i in range(2)]

    @cached_property
    def Xdot(self):
        return [self.Hmul(i, (self.v[i] * sp.cos(self.th[i]), self.v[i] * sp.sin(self.th[i]))) for i in range(2)]

    @cached_property
    def rates(self) -> dict:
        r = {}
        for i in range(2):
            r[self.X[i][0]], r[self.X[i][1]] = self.Xdot[i]
            r[self.th[i]] = self.omega[i]
        r[self.dsym[(0, 1)]] = self.drate if self.level == ANY_INPUTS else self.edge("ddot", 0, 1)
        return r

    def ddt(self, expr):
        """Time derivative by the chain rule over the pair's states (all a per-edge term depends on)."""
        return sum((sp.diff(expr, s) * rate for s, rate in self.rates.items() if expr.has(s)), sp.Integer(0))

    # ---- structure ----------------------------------------------------------------------------
    @cached_property
    def swap(self) -> dict:
        """Agent 0's symbols -> agent 1's (an agent term of agent 0 rewritten for agent 1)."""
        pairs = [(self.X[0], self.X[1]), (self.Hm[0], self.Hm[1]), ((self.th[0],), (self.th[1],)),
                 (self.Gs[0], self.Gs[1]), ((self.Nsym[0],), (self.Nsym[1],)), ((self.vin[0],), (self.vin[1],)),
                 ((self.win[0],), (self.win[1],))]
        return {a: b for s0, s1 in pairs for a, b in zip(s0, s1)}

    def agent_only(self, expr) -> bool:
        """True when ``expr`` depends on agent 0's quantities and the parameters only (a per-agent term: no edge
        state, nothing of agent 1), the premise of moving it between agent and edge sums."""
        allowed = set(self.swap) | set(M.PARAMS)
        return sp.sympify(expr).free_symbols <= allowed


#: the numeric screen of :func:`canonical_zero`: digits, points, and the magnitude that counts as nonzero
SCREEN_DPS, SCREEN_POINTS, SCREEN_NONZERO = 30, 2, 1e-15


def _screen_value(sym, rng):
    """A random value in the domain of the generic edge (r large enough that 0 < mu < r)."""
    name = sym.name
    if sym in M.PARAMS:
        return {"d_nom": rng.uniform(1, 3), "lambda": rng.uniform(0.2, 1.5), "k_f": rng.uniform(0.5, 2),
                "r": rng.uniform(20, 30)}[name]
    if sym.is_positive:
        return rng.uniform(1, 4)
    if name.startswith("d_"):
        return rng.uniform(-1, 5)
    return rng.uniform(-3, 3)


def numerically_nonzero(expr, seed: int = 0) -> bool:
    """True when ``expr`` is seen to be nonzero at a random real point (so no simplification can give 0).

    Evaluated with mpmath at :data:`SCREEN_DPS` digits; a point where it is undefined or complex is skipped, so
    False only means "not seen"."""
    syms = sorted(expr.free_symbols, key=lambda x: x.name)
    rng = np.random.default_rng(seed)
    for _ in range(SCREEN_POINTS):
        with mpmath.workdps(SCREEN_DPS):
            values = {x: mpmath.mpf(_screen_value(x, rng)) for x in syms}
            try:
                v = mpmath.mpmathify(mp_eval(expr, values))
            except (ZeroDivisionError, ValueError, OverflowError, TypeError):
                continue
            if isinstance(v, mpmath.mpc):
                if abs(v.imag) > SCREEN_NONZERO:
                    return True
                v = v.real
            if mpmath.isfinite(v) and abs(v) > SCREEN_NONZERO:
                return True
    return False


def _atomized(expr):
    """``expr`` with each square root of an (expanded) base replaced by a positive symbol and then each function
    application by a symbol of its canonical argument: a zero of this form is a zero of ``expr`` (the atoms are
    treated as independent, which can only lose identities, never create one)."""
    roots: dict = {}

    def root(e):
        b = sp.expand(e.base)
        if b not in roots:
            roots[b] = sp.Symbol(f"_r{len(roots)}", positive=True)
        return roots[b] ** (2 * e.exp)

    t = expr.replace(lambda e: e.is_Pow and e.exp.is_Rational and e.exp.q == 2, root)
    funcs: dict = {}

    def atom(e):
        key = e.func(*[sp.expand(a) for a in e.args])
        if key not in funcs:
            funcs[key] = sp.Symbol(f"_f{len(funcs)}")
        return funcs[key]

    t = t.replace(lambda e: isinstance(e, sp.Function) and e.func in MP_FUNCS, atom)
    return t, roots


def canonical_zero(expr) -> bool:
    """True when ``expr`` reduces to 0 (False means: not shown).

    An expression seen to be nonzero at a random point is not simplified at all (that could only fail, slowly).
    Then: square roots and function applications become symbols (:func:`_atomized`) and the result is expanded
    and cancelled; if that is not 0, the full pipeline: expand with canonical square roots, exponentials, cancel,
    and the square-root symbols reduced modulo r^2 = base."""
    expr = sp.sympify(expr)
    if expr == 0:
        return True
    if numerically_nonzero(expr):
        return False
    t, _ = _atomized(expr)
    t = sp.expand(t)
    if t == 0 or sp.cancel(sp.together(t)) == 0:
        return True
    expr = sp.expand(expr)
    if expr == 0:
        return True
    roots = {a for a in expr.atoms(sp.Pow) if a.exp.is_Rational and a.exp.q == 2}
    bases = sorted({sp.expand(a.base) for a in roots}, key=sp.default_sort_key)
    syms = {b: sp.Symbol(f"_r{k}", positive=True) for k, b in enumerate(bases)}
    rep = {a: syms[sp.expand(a.base)] ** (2 * a.exp) for a in roots}
    t = sp.expand(expr.xreplace(rep))
    if t == 0:
        return True
    t = sp.expand(t.rewrite(sp.exp))
    if t == 0:
        return True
    if sp.cancel(sp.together(t)) == 0:
        return True
    # the square-root symbols are not independent: reduce r^n modulo r^2 = base, then cancel again
    for b, r in syms.items():
        t = t.replace(lambda e, r=r: e.is_Pow and e.base == r and e.exp.is_Integer and abs(e.exp) >= 2,
                      lambda e, r=r, b=b: b ** (int(e.exp) // 2) * r ** (int(e.exp) % 2))
    return sp.cancel(sp.together(sp.expand(t))) == 0
