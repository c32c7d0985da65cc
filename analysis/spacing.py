"""Spacing policies: the scaling factor s(d) (eq. sij) and the auxiliary dynamics d-dot (eq. d_dot).

A policy is an object holding two sympy builders; the registry :data:`POLICIES` is a dict so a
new policy is one entry.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp


@dataclass(frozen=True)
class SpacingPolicy:
    """s_ij = s(d_ij; d_nom, lambda) and d_ij-dot = ddot(e_ij).

    Attributes
    ----------
    name : str
    s : callable (d, d_nom, lam) -> sympy.Expr
    ddot : callable (e,) -> sympy.Expr
    adaptive : bool
        False when D* does not depend on d (the standard law).
    """

    name: str
    s: Callable[[sp.Expr, sp.Expr, sp.Expr], sp.Expr]
    ddot: Callable[[sp.Expr], sp.Expr]
    adaptive: bool
    description: str


POLICIES: dict[str, SpacingPolicy] = {
    "asp": SpacingPolicy(
        "asp",
        s=lambda d, dn, lam: sp.exp(lam * sp.tanh((d - dn) / 2)),
        ddot=lambda e: sp.tanh(e / 2),
        adaptive=True,
        description="adaptive spacing policy, eqs. (sij)-(d_dot): s = exp(lambda tanh((d-d_nom)/2)), "
                    "d' = tanh(e/2)",
    ),
    "fixed": SpacingPolicy(
        "fixed",
        s=lambda d, dn, lam: sp.Integer(1),
        ddot=lambda e: sp.Integer(0),
        adaptive=False,
        description="standard flocking, D* = d_nom (d is inert)",
    ),
}
