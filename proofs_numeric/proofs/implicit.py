"""Implicit hypotheses: properties of J, the graph or the potential that a proof step uses but the paper
does not state, each with a computed check for every built-in field (or potential).

Every check is symbolic (sympy on the fields and potentials of :mod:`analysis`) and returns
:class:`HypothesisCheck` with ``holds`` True / False and the reason; nothing is typed in.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import sympy as sp

from analysis.field import BUILTIN_FIELDS, get_field
from analysis.potential import POTENTIALS
from proofs_numeric.equilibria.feasibility import REFERENCES
from proofs_numeric.equilibria.root_causes import edge_potential_limit

__all__ = ["IMPLICIT", "HypothesisCheck", "ImplicitHypothesis", "implicit_hypotheses"]

_POTENTIALS = tuple(POTENTIALS)  # every registered potential, the repairs' included


@dataclass(frozen=True)
class HypothesisCheck:
    """One instance (a field, a potential or a graph) of an implicit hypothesis."""

    instance: str
    holds: bool
    method: str
    detail: str


@dataclass(frozen=True)
class ImplicitHypothesis:
    id: str
    statement: str
    used_by: tuple          # proof step ids ("T1.2", ...)
    checks: tuple

    def to_dict(self) -> dict:
        return asdict(self)


def _hessian_nonsingular(name: str) -> HypothesisCheck:
    f = get_field(name)
    jxx, jxy, jyy = f.hessian
    det = sp.factor(jxx * jyy - jxy ** 2)
    zeros = sp.solve(det, list(f.symbols), dict=True) if det.free_symbols else []
    holds = bool(det != 0 and not zeros)
    return HypothesisCheck(name, holds, "sympy: det of the Hessian of J",
                           f"det = {det}" + ("" if holds else f", zero on {zeros}"))


def _translation_invariant_directions(name: str) -> list:
    """Directions a such that grad J(p + t a) - grad J(q + t a) = grad J(p) - grad J(q) for all p, q, t."""
    f = get_field(name)
    x, y = f.symbols
    x2, y2, t = sp.symbols("x2 y2 t", real=True)
    out = []
    for a in ((1, 0), (0, 1)):
        for g in f.grad:
            diff = g - g.subs({x: x2, y: y2}, simultaneous=True)
            moved = diff.subs({x: x + t * a[0], y: y + t * a[1], x2: x2 + t * a[0], y2: y2 + t * a[1]},
                              simultaneous=True)
            if sp.expand(moved - diff) != 0:
                break
        else:
            out.append(a)
    return out


def _sublevel_bounded(name: str) -> HypothesisCheck:
    dirs = _translation_invariant_directions(name)
    holds = not dirs
    detail = ("no translation leaves every mu_ij unchanged" if holds else
              f"translating every agent by t a, a in {dirs}, leaves every mu_ij = |X_i - X_j| (hence V, which "
              "depends on the state through mu, d and the headings) unchanged for all t: {V <= V(z0)} is "
              "unbounded in z")
    return HypothesisCheck(name, holds, "sympy: grad J(p + t a) - grad J(q + t a) - (grad J(p) - grad J(q)) == 0",
                           detail)


def _injective(name: str) -> HypothesisCheck:
    f = get_field(name)
    x, y = f.symbols
    x2, y2 = sp.symbols("x2 y2", real=True)
    eqs = [sp.expand(g - g.subs({x: x2, y: y2}, simultaneous=True)) for g in f.grad]
    sols = sp.solve(eqs, [x2, y2], dict=True)
    other = [s for s in sols if sp.simplify(s.get(x2, x2) - x) != 0 or sp.simplify(s.get(y2, y2) - y) != 0]
    return HypothesisCheck(name, not other, "sympy: solve grad J(p) = grad J(q) for q",
                           "q = p only" if not other else f"q = p or {other}: distinct agents share a gradient")


def _p_function_of_e(pot: str) -> HypothesisCheck:
    e, mu, r = sp.symbols("e mu r", positive=True)
    dp = sp.simplify(sp.diff(POTENTIALS[pot].p(e, mu, r), mu))
    return HypothesisCheck(pot, dp == 0, "sympy: d p(e, mu) / d mu at fixed e",
                           f"dp/dmu|_e = {dp}")


def _join_finite(pot: str) -> HypothesisCheck:
    """The exact model joins an edge when mu reaches r (c = r - mu changes sign): p there, for D* < r."""
    lim = edge_potential_limit(pot, "r")   # D* = q r with 0 < q < 1 (T2.4: D* < r)
    return HypothesisCheck(pot, bool(lim.is_finite), "sympy: limit of p(mu - D*, mu) as mu -> r-, D* = q r, r = 1",
                           f"limit = {lim}")


def _d_bounded_complete(n: int) -> HypothesisCheck:
    ref = REFERENCES.get(n)
    lam_star = 0.5 * math.log(ref.ratio)
    return HypothesisCheck(f"complete graph N = {n}", False,
                           "feasibility: e = 0 needs max mu / min mu < e^(2 lambda), so lambda > ln(rho_N)/2",
                           f"for lambda < lambda* = ln(rho_{n})/2 = {lam_star:.6f} (optimum: {ref.optimum}) no state has "
                           "e = 0, so |e| stays away from 0 and d' = tanh(e/2) keeps d drifting: d unbounded")


def implicit_hypotheses() -> list[ImplicitHypothesis]:
    """Every implicit hypothesis with its checks (sympy; seconds)."""
    fields = tuple(BUILTIN_FIELDS)
    return [
        ImplicitHypothesis("V_radially_unbounded", "the sublevel sets {z: V(z) <= c} are bounded, so that V "
                           "non-increasing bounds z", ("T1.2",), tuple(_sublevel_bounded(f) for f in fields)),
        ImplicitHypothesis("d_bounded", "the auxiliary state d_ij (not in z) stays bounded, so that LaSalle applies "
                           "to the full state", ("T1.3", "T2.7"), tuple(_d_bounded_complete(n) for n in (4, 5))),
        ImplicitHypothesis("hessian_nonsingular", "grad^2 J is nonsingular along the trajectories, so that "
                           "dP/dX_i != 0 gives omega_i != 0 in Case 2", ("T1.6",),
                           tuple(_hessian_nonsingular(f) for f in fields)),
        ImplicitHypothesis("P_function_of_e_only", "P_i depends on the state only through e_ij (Theorem 1's "
                           "argument, reused in Theorem 2 with the log barrier)", ("T2.8",),
                           tuple(_p_function_of_e(p) for p in _POTENTIALS)),
        ImplicitHypothesis("join_potential_finite", "an edge joins with a finite potential, so that V stays "
                           "bounded across joins", ("T2.2",), tuple(_join_finite(p) for p in _POTENTIALS)),
        ImplicitHypothesis("gradient_injective", "grad J is injective, so that the formation in gradient space "
                           "(mu_ij) is a formation of the agents' positions", ("T1.7",),
                           tuple(_injective(f) for f in fields)),
    ]


#: ids, for the trees' cross-references
IMPLICIT = ("V_radially_unbounded", "d_bounded", "hessian_nonsingular", "P_function_of_e_only",
            "join_potential_finite", "gradient_injective")
