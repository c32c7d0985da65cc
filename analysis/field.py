"""Scalar fields J(x, y) and their derived gradient X = grad J and Hessian."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import sympy as sp

from ._parse import X, Y, parse_field_expr

#: the two fields of the paper's simulation section
BUILTIN_FIELDS: dict[str, sp.Expr] = {
    "quadratic": -X**2 - Y**2,
    "cubic": -Y**3 - 2 * (X**2 + Y),
}


@dataclass(frozen=True)
class Field:
    """A twice continuously differentiable field J(x, y).

    Attributes
    ----------
    name : str
        Built-in name or the user's expression text.
    J : sympy.Expr
        The field, in the symbols ``x`` and ``y`` of :mod:`analysis._parse`.
    """

    name: str
    J: sp.Expr

    @cached_property
    def grad(self) -> tuple[sp.Expr, sp.Expr]:
        """X = grad J = (J_x, J_y)."""
        return (sp.diff(self.J, X), sp.diff(self.J, Y))

    @cached_property
    def hessian(self) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
        """(J_xx, J_xy, J_yy); the Hessian is symmetric because J is C^2."""
        gx, gy = self.grad
        return (sp.diff(gx, X), sp.diff(gx, Y), sp.diff(gy, Y))

    @property
    def symbols(self) -> tuple[sp.Symbol, sp.Symbol]:
        return (X, Y)


def get_field(spec: str | Field) -> Field:
    """Resolve a built-in name or parse a user expression (whitelisted, see :mod:`analysis._parse`)."""
    if isinstance(spec, Field):
        return spec
    if spec in BUILTIN_FIELDS:
        return Field(spec, BUILTIN_FIELDS[spec])
    return Field(spec, parse_field_expr(spec))
