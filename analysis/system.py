"""Whole closed loop for an explicit agent count and edge list, composed from the kernels.

State layout (length 3N + M): ``[x_0..x_{N-1}, y_0.., theta_0.., d_0..d_{M-1}]`` with one auxiliary
state d per undirected edge (the paper's e_ij = e_ji requires d_ij = d_ji). Parameter vector
``p = [d_nom, lambda, k_f, r]``.

An agent with no neighbour has N_i = 0: its G_i is zero and it does not move (we divide by
max(N_i, 1), which changes nothing else).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from flexflock_base.errors import InvalidArgument

from .lowered import kernels_of as kernels

if TYPE_CHECKING:
    from .model import Model


@dataclass(frozen=True)
class System:
    """CasADi functions of the closed loop on a fixed graph.

    Attributes
    ----------
    n, edges : int, tuple of (i, j) with i < j
    rhs : ca.Function (state[3N+M], p[4]) -> f[3N+M]
    V : ca.Function (state, p) -> V (eq. Lyapunov, includes the constant N/2)
    Vdot : ca.Function (state, p) -> closed-form dV/dt
    Vdot_terms : ca.Function (state, p) -> (agent term, spacing term) of eq. V_dot_final
    edge_metrics : ca.Function (state, p) -> mu[M], s[M], Dstar[M], e[M], ddot[M]
    controls : ca.Function (state, p) -> v[N], omega[N]
    """

    n: int
    edges: tuple
    rhs: ca.Function
    V: ca.Function
    Vdot: ca.Function
    Vdot_terms: ca.Function
    edge_metrics: ca.Function
    controls: ca.Function

    @property
    def nx(self) -> int:
        return 3 * self.n + len(self.edges)


def normalise_edges(n: int, edges) -> tuple:
    out = set()
    for e in edges:
        i, j = int(e[0]), int(e[1])
        if i == j or not (0 <= i < n and 0 <= j < n):
            raise InvalidArgument(f"bad edge {e!r} for {n} agents")
        out.add((min(i, j), max(i, j)))
    return tuple(sorted(out))


def complete_edges(n: int) -> tuple:
    return tuple((i, j) for i in range(n) for j in range(i + 1, n))


@lru_cache(maxsize=128)
def _build(model: Model, n: int, edges: tuple) -> System:
    k = kernels(model)
    m = len(edges)
    z = ca.SX.sym("z", 3 * n + m)
    p = ca.SX.sym("p", 4)
    x, y, th, d = z[:n], z[n:2 * n], z[2 * n:3 * n], z[3 * n:]
    Xs, Hs = [], []
    for i in range(n):
        Xi, Hi = k.field(x[i], y[i])
        Xs.append(Xi)
        Hs.append(Hi)
    G = [ca.SX.zeros(2) for _ in range(n)]
    deg = np.zeros(n)
    V = ca.SX(0)
    spacing_term = ca.SX(0)
    mus, ss, Ds, es, dds = [], [], [], [], []
    for kk, (i, j) in enumerate(edges):
        mu, s, Dst, e, ddot, pval, F, g_e, K, _H = k.edge(Xs[i], Xs[j], d[kk], p)
        G[i] = G[i] + F
        G[j] = G[j] - F  # p depends on X_i, X_j only through X_j - X_i
        deg[i] += 1
        deg[j] += 1
        V = V + 2 * pval  # P_i and P_j both contain this edge
        spacing_term = spacing_term - 2 * p[0] * g_e * K * ddot  # both ordered pairs
        mus.append(mu); ss.append(s); Ds.append(Dst); es.append(e); dds.append(ddot)
    agent_term = ca.SX(0)
    f_x, f_y, f_th, vs, ws = [], [], [], [], []
    for i in range(n):
        v, w, xd, yd, thd, _E, vt = k.agent(th[i], Hs[i], G[i], max(deg[i], 1.0), p[2])
        f_x.append(xd); f_y.append(yd); f_th.append(thd); vs.append(v); ws.append(w)
        agent_term = agent_term + vt
        V = V + 0.5 * (ca.cos(th[i]) ** 2 + ca.sin(th[i]) ** 2)
    f = ca.vertcat(*f_x, *f_y, *f_th, *dds)
    cat = (lambda lst: ca.vertcat(*lst)) if m else (lambda lst: ca.SX(0, 1))
    sys = System(
        n=n, edges=edges,
        rhs=ca.Function("rhs", [z, p], [f], ["z", "p"], ["f"]),
        V=ca.Function("V", [z, p], [V], ["z", "p"], ["V"]),
        Vdot=ca.Function("Vdot", [z, p], [agent_term + spacing_term], ["z", "p"], ["Vdot"]),
        Vdot_terms=ca.Function("Vdot_terms", [z, p], [agent_term, spacing_term], ["z", "p"],
                               ["agent_term", "spacing_term"]),
        edge_metrics=ca.Function("edge_metrics", [z, p], [cat(mus), cat(ss), cat(Ds), cat(es), cat(dds)],
                                 ["z", "p"], ["mu", "s", "Dstar", "e", "ddot"]),
        controls=ca.Function("controls", [z, p], [ca.vertcat(*vs), ca.vertcat(*ws)], ["z", "p"], ["v", "omega"]),
    )
    return sys


def build_system(model: Model, n: int, edges=None) -> System:
    """Closed loop of ``model`` with ``n`` agents on ``edges`` (default: complete graph)."""
    if n < 2:
        raise InvalidArgument("need at least two agents")
    edges = complete_edges(n) if edges is None else normalise_edges(n, edges)
    return _build(model, n, edges)


def ad_vdot(system: System) -> ca.Function:
    """grad V . f by CasADi's automatic differentiation (the cross-check of the closed form)."""
    z = ca.SX.sym("z", system.nx)
    p = ca.SX.sym("p", 4)
    Vz = system.V(z, p)
    f = system.rhs(z, p)
    return ca.Function("Vdot_ad", [z, p], [ca.jtimes(Vz, z, f)])
