"""Named tolerances of the symbolic/numeric checks in :mod:`analysis` (one place, no magic numbers)."""
from __future__ import annotations

from dataclasses import dataclass

from flexflock_base.settings import settings_type


@settings_type("compare")
@dataclass(frozen=True)
class CompareOptions:
    """How a printed equation is compared with its derived form.

    Attributes
    ----------
    symbolic_max_ops : int
        Differences with more operations than this skip ``sympy.simplify`` (it can take minutes).
    witness_simplify_max_ops : int
        A not-equal difference is shown simplified only up to this size (simplify is for the reader).
    expand_max_ops : int
        Differences larger than this are not even expanded; they go straight to the numeric comparison.
    screen_points : int
        Points of the numeric screen run before any simplification (a difference there is definitive).
    n_points : int
        Random points for the numeric comparison.
    dps : int
        Decimal digits (mpmath) for numeric evaluation; witnesses are re-evaluated at ``2 * dps``.
    rel_tol : float
        |a - b| <= rel_tol * (1 + |a| + |b|) counts as equal at a point.
    """

    symbolic_max_ops: int = 250
    witness_simplify_max_ops: int = 80
    expand_max_ops: int = 600
    screen_points: int = 3
    n_points: int = 16
    dps: int = 30
    rel_tol: float = 1e-15
    seed: int = 20240101


@settings_type("codegen")
@dataclass(frozen=True)
class CodegenOptions:
    """Cross-checks of the generated CasADi functions.

    ``ad_rtol``: closed-form dV/dt against CasADi AD (both exact up to rounding).
    ``fd_step`` / ``fd_rtol``: central finite difference of V along f (truncation O(h^2)).
    """

    ad_rtol: float = 1e-9
    ad_atol: float = 1e-9
    fd_step: float = 1e-6
    fd_rtol: float = 1e-5
    fd_atol: float = 1e-6


COMPARE = CompareOptions()
CODEGEN = CodegenOptions()
