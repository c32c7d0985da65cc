"""Flocking potentials, written per directed edge: P_i = sum_{j in N_i} p(e_ij, mu_ij; r).

A potential is a builder ``p(e, mu, r)``; the registry :data:`POTENTIALS` is a dict, so a third
potential is one entry.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp


@dataclass(frozen=True)
class Potential:
    """Per-edge potential term p(e, mu; r).

    Attributes
    ----------
    name : str
    p : callable (e, mu, r) -> sympy.Expr
    needs_r : bool
        True when the potential uses the sensing range r (barrier at mu = r).
    paper_eq : str
    """

    name: str
    p: Callable[[sp.Expr, sp.Expr, sp.Expr], sp.Expr]
    needs_r: bool
    paper_eq: str


POTENTIALS: dict[str, Potential] = {
    "quadratic": Potential("quadratic", lambda e, mu, r: e**2 / 2, False, "eq:poten"),
    "log_barrier": Potential(
        "log_barrier",
        lambda e, mu, r: e**2 / 2 * (sp.log((r - mu) * mu) ** 2 + 1),
        True,
        "eq:potential_constr",
    ),
}


# Repaired Theorem 2 (issue 12): a barrier whose only critical point in mu on (0, r) is mu = D* (e = 0) for
# every D* in (0, r). p = r^2 e^2 / (2 mu (r - mu)): the factor r^2 makes it dimensionally an e^2 (like eq.
# poten) and scale-free, with mu = r t, D* = r q: p = r^2 (t - q)^2 / (2 t (1 - t)) >= 2 e^2 (equality at
# mu = r/2). dp/dmu = r^2 (mu - D*) (mu (r - 2 D*) + D* r) / (2 mu^2 (r - mu)^2), whose second factor is
# affine in mu and positive at mu = 0 (D* r) and at mu = r (r (r - D*)); p is infinite at mu -> 0 and
# mu -> r for e != 0 (rules 1-2 of the paper). The log barrier's factor ln^2((r - mu) mu) + 1 has a minimum
# at (r - mu) mu = 1, which creates its spurious critical points (proofs_numeric.equilibria.root_causes).
POTENTIALS["rational_barrier"] = Potential(
    "rational_barrier",
    lambda e, mu, r: r**2 * e**2 / (2 * mu * (r - mu)),
    True,
    "repair of eq:potential_constr (issue 12)",
)
