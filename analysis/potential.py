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
