"""The stationary search's model: the closed loop on the s-scale (s as the edge state) and the problem.

To express the limit d -> +-infinity of the ASP, s_ij is the unknown, not d_ij: :func:`s_direct_model`
swaps the model's policy for one whose "d" *is* s (s(d) = d) and keeps its d-dot, so
:func:`analysis.system.build_system` composes the same generated kernels with s as the edge state. On the
s-scale the ASP reads s' = K_s(s) tanh(e/2) with K_s = ds/dd expressed in s (derived by sympy from the
policy, :func:`s_rate_factor`), which vanishes smoothly at the bounds: s at a bound is then an ordinary
equilibrium of the compactified system.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
import sympy as sp

from analysis import model as M
from analysis.codegen import to_casadi
from analysis.model import Model
from analysis.spacing import SpacingPolicy
from analysis.system import build_system, complete_edges, normalise_edges
from flexflock_base.errors import InvalidArgument

__all__ = ["HI", "LO", "MODE_NAMES", "REST", "StationaryProblem", "compact_dynamics", "make_problem",
           "radius_edges", "s_direct_model", "s_inverse", "s_rate_factor"]

REST, HI, LO = 0, 1, -1
MODE_NAMES = {REST: "rest", HI: "s_at_upper_bound (d -> +inf)", LO: "s_at_lower_bound (d -> -inf)"}


# ---- the s-scale model --------------------------------------------------------------------------

@lru_cache(maxsize=32)
def s_direct_model(model: Model) -> Model:
    """``model`` with the edge state read as s itself (s(d) = d); d-dot (a function of e) is kept."""
    pol = model.policy
    direct = SpacingPolicy(f"{pol.name}@s", s=lambda d, dn, lam: d, ddot=pol.ddot, adaptive=pol.adaptive,
                           description=f"{pol.name} with s as the edge state (stationary search)")
    return Model(model.field, direct, model.potential)


@lru_cache(maxsize=32)
def s_rate_factor(policy: SpacingPolicy) -> ca.Function:
    """K_s(s; p) = (ds/dd) at d = s^{-1}(s), derived by sympy from the policy (smooth at the bounds).

    Returns a CasADi Function (s, p[4]) -> K_s.
    """
    S = sp.Symbol("S", positive=True)
    s_expr = policy.s(M.D, M.D_NOM, M.LAM)
    sols = sp.solve(sp.Eq(S, s_expr), M.D)
    if len(sols) != 1:
        raise InvalidArgument(f"policy {policy.name}: s(d) is not invertible in closed form")
    K_s = sp.factor(sp.simplify(sp.diff(s_expr, M.D).subs(M.D, sols[0]).rewrite(sp.exp)))
    if K_s.has(M.D):
        raise InvalidArgument(f"policy {policy.name}: K_s still depends on d")
    s, p = ca.SX.sym("s"), ca.SX.sym("p", 4)
    fn = ca.Function("K_s", [s, p], [to_casadi(K_s, {S: s, M.D_NOM: p[0], M.LAM: p[1], M.K_F: p[2], M.R: p[3]})])
    return fn


@lru_cache(maxsize=32)
def s_inverse(policy: SpacingPolicy):
    """d = s^{-1}(s; d_nom, lambda) as a CasADi Function (s, p) -> d (finite inside the range)."""
    S = sp.Symbol("S", positive=True)
    sol = sp.solve(sp.Eq(S, policy.s(M.D, M.D_NOM, M.LAM)), M.D)[0]
    s, p = ca.SX.sym("s"), ca.SX.sym("p", 4)
    return ca.Function("d_of_s", [s, p], [to_casadi(sol, {S: s, M.D_NOM: p[0], M.LAM: p[1], M.K_F: p[2], M.R: p[3]})])


@lru_cache(maxsize=64)
def compact_dynamics(prob: StationaryProblem):
    """Right-hand sides on the s-scale (the compactified closed loop), by composition of the kernels.

    Returns
    -------
    full : ca.Function  zeta = [x(N), y(N), theta(N), s(M)] -> zeta'   (ASP; fixed policy: no s block)
    reduced : ca.Function  zeta = [x(N), y(N), s(M)] -> [(v_i, omega_i) at theta = 0, s']
        The holonomic reduction p_i' = -(k_f/N_i) H_i G_i^T (= (v_i, omega_i) at theta_i = 0): the
        unicycle's linearisation has a zero eigenvalue per agent in the lateral direction, so local
        stability is judged on this reduction and by simulating the real unicycle.
    """
    n, m = prob.n, len(prob.edges)
    sys_s = build_system(s_direct_model(prob.model), n, prob.edges)
    p = ca.DM(prob.params)
    zf = ca.SX.sym("z", 3 * n + m)
    f = sys_s.rhs(zf, p)
    zr = ca.SX.sym("zr", 2 * n + m)
    zr_full = ca.vertcat(zr[:2 * n], ca.SX.zeros(n), zr[2 * n:])
    v, om = sys_s.controls(zr_full, p)
    if prob.adaptive:
        K = s_rate_factor(prob.model.policy)
        sdot_f = ca.vertcat(*[K(zf[3 * n + k], p) * f[3 * n + k] for k in range(m)])
        fr = sys_s.rhs(zr_full, p)
        sdot_r = ca.vertcat(*[K(zr[2 * n + k], p) * fr[3 * n + k] for k in range(m)])
        full = ca.Function("full", [zf], [ca.vertcat(f[:3 * n], sdot_f)])
        reduced = ca.Function("reduced", [zr], [ca.vertcat(v, om, sdot_r)])
    else:  # s = 1 is not a state: the fixed policy's full state is (x, y, theta)
        zf3 = ca.SX.sym("z", 3 * n)
        f3 = sys_s.rhs(ca.vertcat(zf3, ca.DM.ones(m)), p)[:3 * n]
        zr2 = ca.SX.sym("zr", 2 * n)
        v2, om2 = sys_s.controls(ca.vertcat(zr2, ca.SX.zeros(n), ca.DM.ones(m)), p)
        full = ca.Function("full", [zf3], [f3])
        reduced = ca.Function("reduced", [zr2], [ca.vertcat(v2, om2)])
    return full, reduced


@dataclass(frozen=True)
class StationaryProblem:
    """One (model, graph, parameters) to search.

    Attributes
    ----------
    model : Model
    n : int
    edges : tuple of (i, j), i < j
    params : tuple (d_nom, lambda, k_f, r)
    graph : str
        Label for reports ("complete", "radius", ...).
    """

    model: Model
    n: int
    edges: tuple
    params: tuple = (2.0, 1.0, 1.0, 10.0)
    graph: str = "complete"

    @property
    def adaptive(self) -> bool:
        return self.model.policy.adaptive

    @property
    def bounds(self) -> tuple[float, float]:
        lam = self.params[1]
        return (math.exp(-lam), math.exp(lam)) if self.adaptive else (1.0, 1.0)

    def label(self) -> dict:
        return {"field": self.model.field.name, "potential": self.model.potential.name,
                "policy": self.model.policy.name, "n": self.n, "graph": self.graph,
                "lambda": self.params[1], "d_nom": self.params[0], "k_f": self.params[2], "r": self.params[3]}


def make_problem(field="quadratic", policy="asp", potential="quadratic", n=5, edges=None, *,
                 lam=1.0, d_nom=2.0, k_f=1.0, r=10.0, graph=None) -> StationaryProblem:
    model = M.build_model(field, policy, potential)
    e = complete_edges(n) if edges is None else normalise_edges(n, edges)
    g = graph or ("complete" if len(e) == n * (n - 1) // 2 else "custom")
    return StationaryProblem(model, n, e, (float(d_nom), float(lam), float(k_f), float(r)), g)


def radius_edges(positions: np.ndarray, r: float) -> tuple:
    """Edges of the radius graph of physical ``positions`` (shape (N, 2)): pairs closer than r."""
    n = len(positions)
    return tuple((i, j) for i in range(n) for j in range(i + 1, n)
                 if np.linalg.norm(positions[i] - positions[j]) < r)
