"""A trapping state as a constrained critical point in X-space, its interval certificate and its lambda range.

A trapping state of the ASP closed loop (every agent at rest, the run not converged) has every edge either at
rest (e_ij = 0, s_ij strictly inside (e^-lambda, e^lambda)) or with s_ij **at a bound** (d_ij -> +-inf, K -> 0)
and e_ij of the matching sign (e > 0 at the upper bound, e < 0 at the lower). Where the field's Hessian is
nonsingular, "at rest" is G_i = dP_i/dX_i = 0 for every agent, so the gradient points X_i = grad J(p_i) are a
critical point of

    W(X) = sum over saturated edges of p(mu_ij - D_ij, mu_ij; r),   D_ij = d_nom e^(+-lambda) frozen,

(rest edges carry no force: dp/dmu = 0 at e = 0) subject to the sign conditions above, mu_ij inside
(d_nom e^-lambda, d_nom e^lambda) on rest edges, mu_ij < r on barrier edges and mu above the join threshold on
the pairs that are not edges. W depends on the X_i only, so the state is field-independent in X-space: for
the two built-in fields every X configuration is reachable up to a translation (quadratic: X = -2 p; cubic:
X_y <= -2, a half-plane), so one class serves both.

Gauge: W is invariant under rigid motions, so X_0 = 0 and X_1 = (u_0, 0); the unknowns are u = (X_1x, X_kx,
X_ky for k >= 2), 2N - 3 of them, and the equations G_1x = 0, G_k = 0 (k >= 2). The dropped three follow from
sum_i G_i = 0 and the torque identity when X_1x != 0.

* :func:`solve` -- Newton (scipy ``root``) from a witness's final state;
* :func:`krawczyk` -- python-flint arb: the Krawczyk operator K(B) inside the interior of a box B around the
  float solution proves a unique zero of the gauge-fixed system in B; the sign conditions are then checked
  on enclosures over B, so every point of B is a trapping state of the class (a certificate, not sampling);
* :func:`vanishing_lambda` -- continuation of the branch in lambda from the witness's lambda upward, then
  bisection of the first lambda where a condition fails (a saturated edge's e reaches 0, a rest edge's mu
  leaves its range, Newton loses the branch at a fold) or the admissible range ends.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp
from flint import arb, arb_mat
from scipy.optimize import root

from analysis.potential import POTENTIALS
from flexflock_base.errors import InvalidArgument

from ..interval import ArbExpr, ball, precision

__all__ = ["Certificate", "CriticalTolerances", "TrapProblem", "Vanishing", "conditions", "gauge", "follow",
           "krawczyk", "residual", "solve", "vanishing_lambda"]

LAM = sp.Symbol("lam", positive=True)
HI, REST, LO = 1, 0, -1


@dataclass(frozen=True)
class CriticalTolerances:
    """Named tolerances of the Newton solve, the certificate and the continuation.

    Attributes
    ----------
    newton_tol : float
        Accept a Newton solution with max |G| below this.
    box_radius : float
        Half-width of the Krawczyk box around the float solution, relative to max(1, |u|).
    prec_bits : int
        arb working precision.
    lam_step : float
        Continuation step in lambda.
    bisect_iters : int
        Bisections of the bracket [last lambda with the class, first without].
    sign_margin : float
        A sign condition counts as holding in floats when it holds by this (relative to d_nom).
    lam_cap : float
        Continuation stops at this lambda for potentials without a range (no admissible maximum).
    """

    newton_tol: float = 1e-11
    box_radius: float = 1e-7
    prec_bits: int = 128
    lam_step: float = 0.004
    bisect_iters: int = 36
    sign_margin: float = 1e-9
    lam_cap: float = 3.0


TOL = CriticalTolerances()


@dataclass(frozen=True)
class TrapProblem:
    """One class's system: the agents, the final edge set, each edge's mode, the potential and its numbers.

    Attributes
    ----------
    n : int
    edges : tuple of (i, j), i < j
        The edges at the end of the run (all pairs for the complete graph).
    modes : tuple of int, one per edge
        +1 s at its upper bound, -1 at its lower bound, 0 at rest (e = 0).
    potential : str
    d_nom, r : float
    join_mu : float or None
        Pairs that are not edges must keep mu above this (radius graph: r (1 - join_margin)); None: no
        constraint (static graph).
    """

    n: int
    edges: tuple
    modes: tuple
    potential: str
    d_nom: float = 2.0
    r: float = 10.0
    join_mu: float | None = None

    def __post_init__(self):
        if len(self.edges) != len(self.modes):
            raise InvalidArgument(f"{len(self.edges)} edges but {len(self.modes)} modes")
        if self.potential not in POTENTIALS:
            raise InvalidArgument(f"unknown potential {self.potential!r}")
        if not any(m != REST for m in self.modes):
            raise InvalidArgument("a trapping class needs at least one edge with s at a bound")

    @property
    def lam_max(self) -> float:
        """The admissible maximum of lambda: ln(r/d_nom) for the barriers (Theorem 2), none for quadratic."""
        return math.log(self.r / self.d_nom) if POTENTIALS[self.potential].needs_r else TOL.lam_cap


def _positions(u, n):
    """X_0 = 0, X_1 = (u_0, 0), X_k = (u_{2k-3}, u_{2k-2})."""
    pts = [(0, 0), (u[0], 0)]
    pts += [(u[2 * k - 3], u[2 * k - 2]) for k in range(2, n)]
    return pts


@lru_cache(maxsize=64)
def _system(prob: TrapProblem):
    """(symbols u, G(u, lam) as sympy list, Jacobian, mu list, e list) of the gauge-fixed system."""
    n = prob.n
    # u_0 = X_1x > 0 by the gauge (positive: sqrt(u_0^2) stays u_0, no Abs/sign in the derivatives)
    u = (sp.Symbol("u0", positive=True),) + sp.symbols(f"u1:{2 * n - 3}", real=True)
    X = _positions(u, n)
    pot = POTENTIALS[prob.potential]
    G = [[sp.Integer(0), sp.Integer(0)] for _ in range(n)]
    mus, es = [], []
    for (i, j), m in zip(prob.edges, prob.modes):
        dx, dy = X[i][0] - X[j][0], X[i][1] - X[j][1]
        mu = sp.sqrt(dx ** 2 + dy ** 2)
        mus.append(mu)
        if m == REST:
            es.append(sp.Integer(0))
            continue
        D = prob.d_nom * sp.exp(m * LAM)
        es.append(mu - D)
        mm = sp.Symbol("mm", positive=True)
        phi = sp.diff(pot.p(mm - D, mm, prob.r), mm).subs(mm, mu)
        G[i][0] += phi * dx / mu
        G[i][1] += phi * dy / mu
        G[j][0] -= phi * dx / mu
        G[j][1] -= phi * dy / mu
    eqs = [G[1][0]] + [G[k][c] for k in range(2, n) for c in (0, 1)]
    jac = sp.Matrix(eqs).jacobian(sp.Matrix(u))
    others = [(i, j) for i in range(n) for j in range(i + 1, n) if (i, j) not in set(prob.edges)]
    other_mu = [sp.sqrt((X[i][0] - X[j][0]) ** 2 + (X[i][1] - X[j][1]) ** 2) for i, j in others]
    return u, eqs, jac, mus, es, other_mu


@lru_cache(maxsize=64)
def _numeric(prob: TrapProblem):
    u, eqs, jac, mus, es, other = _system(prob)
    args = (u, LAM)
    return (sp.lambdify(args, eqs, "numpy"), sp.lambdify(args, jac, "numpy"), sp.lambdify(args, mus, "numpy"),
            sp.lambdify(args, other, "numpy"))


def gauge(X: np.ndarray) -> np.ndarray:
    """Gauge coordinates u of X (shape (N, 2)): X_0 to the origin, X_1 onto the positive x-axis."""
    Y = np.asarray(X, float) - X[0]
    a = math.atan2(Y[1, 1], Y[1, 0])
    c, s = math.cos(-a), math.sin(-a)
    Y = Y @ np.array([[c, s], [-s, c]])
    return np.concatenate([[Y[1, 0]], Y[2:].ravel()])


def residual(prob: TrapProblem, u: np.ndarray, lam: float) -> float:
    F, _J, _m, _o = _numeric(prob)
    return float(np.max(np.abs(np.asarray(F(u, lam), float))))


def solve(prob: TrapProblem, u0: np.ndarray, lam: float, tol: CriticalTolerances = TOL) -> np.ndarray | None:
    """Newton (scipy ``root``, hybrid method) from ``u0``; None unless max|G| < tol.newton_tol."""
    F, J, _m, _o = _numeric(prob)
    with np.errstate(all="ignore"):
        sol = root(lambda v: np.asarray(F(v, lam), float), np.asarray(u0, float),
                   jac=lambda v: np.asarray(J(v, lam), float), method="hybr", options={"xtol": 1e-14})
    u = np.asarray(sol.x, float)
    if not np.all(np.isfinite(u)) or residual(prob, u, lam) >= tol.newton_tol:
        return None
    return u


def conditions(prob: TrapProblem, u: np.ndarray, lam: float, tol: CriticalTolerances = TOL) -> tuple[bool, str]:
    """Do the class's sign and range conditions hold at ``u`` (floats, with ``sign_margin``)? (ok, what fails)."""
    _F, _J, M, O = _numeric(prob)
    mu = np.asarray(M(u, lam), float)
    lo, hi = prob.d_nom * math.exp(-lam), prob.d_nom * math.exp(lam)
    mg = tol.sign_margin * prob.d_nom
    for (i, j), m, v in zip(prob.edges, prob.modes, mu):
        if v <= mg:
            return False, f"mu of edge ({i}, {j}) reaches 0"
        if POTENTIALS[prob.potential].needs_r and v >= prob.r - mg:
            return False, f"mu of edge ({i}, {j}) reaches r"
        if m == HI and v - hi <= mg:
            return False, f"e of edge ({i}, {j}) at the upper bound reaches 0"
        if m == LO and lo - v <= mg:
            return False, f"e of edge ({i}, {j}) at the lower bound reaches 0"
        if m == REST and not (lo + mg < v < hi - mg):
            return False, f"mu of rest edge ({i}, {j}) leaves (d_nom e^-lambda, d_nom e^lambda)"
    if prob.join_mu is not None and len(O(u, lam)) and np.min(np.asarray(O(u, lam), float)) <= prob.join_mu:
        return False, "a pair that is not an edge comes within the join distance"
    return True, ""


@dataclass(frozen=True)
class Certificate:
    """The arb certificate of one class at one lambda.

    ``status`` "PROVED": the Krawczyk operator maps the box into its interior (a unique zero of the
    gauge-fixed G in the box) and every sign/range condition holds on the enclosures over the box;
    "INCONCLUSIVE" otherwise, with ``reason``.
    """

    status: str
    lam: float
    box_radius: float
    prec_bits: int
    reason: str
    margins: dict

    def to_dict(self) -> dict:
        return {"status": self.status, "lambda": self.lam, "box_radius": self.box_radius,
                "prec_bits": self.prec_bits, "reason": self.reason, "margins": self.margins,
                "method": "Krawczyk operator in arb (python-flint) on the gauge-fixed G_i = 0, then the sign and "
                          "range conditions on enclosures over the box"}


def _lower(val: arb) -> float:
    """A float at or below the ball's lower end (rounded outward by one ulp)."""
    return float(np.nextafter(float(val.mid() - val.rad()), -np.inf))


@lru_cache(maxsize=64)
def _arb_system(prob: TrapProblem):
    u, eqs, jac, mus, _es, other = _system(prob)
    syms = tuple(u) + (LAM,)
    return ([ArbExpr(e, syms) for e in eqs], [[ArbExpr(jac[a, b], syms) for b in range(jac.shape[1])]
                                              for a in range(jac.shape[0])],
            [ArbExpr(m, syms) for m in mus], [ArbExpr(m, syms) for m in other])


def krawczyk(prob: TrapProblem, u: np.ndarray, lam: float, tol: CriticalTolerances = TOL) -> Certificate:
    """Prove, in arb, a unique zero of the gauge-fixed system near ``u`` at ``lam`` and the class conditions."""
    Fa, Ja, Ma, Oa = _arb_system(prob)
    _F, J, _M, _O = _numeric(prob)
    k = len(u)
    rad = tol.box_radius * max(1.0, float(np.max(np.abs(u))))
    Jm = np.asarray(J(u, lam), float)
    if not np.all(np.isfinite(Jm)) or np.linalg.cond(Jm) > 1e12:
        return Certificate("INCONCLUSIVE", lam, rad, tol.prec_bits, "Jacobian singular at the solution (a fold or "
                           "a degenerate gauge)", {})
    Y = np.linalg.inv(Jm)
    with precision(tol.prec_bits):
        lam_b = ball(lam, lam)
        pt = [ball(float(v), float(v)) for v in u]
        box = [ball(float(v) - rad, float(v) + rad) for v in u]
        f_pt = arb_mat([[f(pt + [lam_b])] for f in Fa])
        j_box = arb_mat([[Ja[a][b](box + [lam_b]) for b in range(k)] for a in range(k)])
        Ya = arb_mat([[arb(float(Y[a, b])) for b in range(k)] for a in range(k)])
        eye = arb_mat([[arb(1 if a == b else 0) for b in range(k)] for a in range(k)])
        dx = arb_mat([[box[a] - pt[a]] for a in range(k)])
        K = arb_mat([[pt[a]] for a in range(k)]) - Ya * f_pt + (eye - Ya * j_box) * dx
        inside = all(box[a].contains_interior(K[a, 0]) for a in range(k))
        if not inside:
            return Certificate("INCONCLUSIVE", lam, rad, tol.prec_bits, "the Krawczyk image is not inside the box",
                               {})
        lo_b, hi_b = prob.d_nom * (-lam_b).exp(), prob.d_nom * lam_b.exp()
        margins = {"sat_e_min": math.inf, "rest_range_min": math.inf, "nonedge_min": math.inf}
        for (i, j), m, f in zip(prob.edges, prob.modes, Ma):
            mu = f(box + [lam_b])
            checks = {HI: [("sat_e_min", mu - hi_b)], LO: [("sat_e_min", lo_b - mu)],
                      REST: [("rest_range_min", mu - lo_b), ("rest_range_min", hi_b - mu)]}[m]
            checks.append(("mu_positive", mu))
            if POTENTIALS[prob.potential].needs_r:
                checks.append(("below_r", prob.r - mu))
            for name, val in checks:
                if not (val > 0):
                    return Certificate("INCONCLUSIVE", lam, rad, tol.prec_bits,
                                       f"{name} not proved on edge ({i}, {j}): enclosure {val.str(radius=True)}",
                                       margins)
                margins[name] = min(margins.get(name, math.inf), _lower(val))
        if prob.join_mu is not None:
            for f in Oa:
                val = f(box + [lam_b]) - prob.join_mu
                if not (val > 0):
                    return Certificate("INCONCLUSIVE", lam, rad, tol.prec_bits,
                                       "a pair that is not an edge is not proved beyond the join distance", margins)
                margins["nonedge_min"] = min(margins["nonedge_min"], _lower(val))
    return Certificate("PROVED", lam, rad, tol.prec_bits, "", {k: v for k, v in margins.items() if math.isfinite(v)})


@dataclass(frozen=True)
class Vanishing:
    """Where the class's branch stops existing: lambda in [lam_lo, lam_hi] (lam_hi None: persists to lam_max)."""

    lam_from: float
    lam_lo: float
    lam_hi: float | None
    reason: str
    steps: int
    u_at_lo: tuple

    def to_dict(self) -> dict:
        return {"lambda_from": self.lam_from, "lambda_vanish_lo": self.lam_lo, "lambda_vanish_hi": self.lam_hi,
                "reason": self.reason, "continuation_steps": self.steps,
                "method": "continuation in lambda (Newton on the gauge-fixed G = 0) + bisection of the first "
                          "lambda where a class condition fails or Newton loses the branch (floats)"}


def _alive(prob, u, lam, tol):
    v = solve(prob, u, lam, tol)
    if v is None:
        return None, "Newton loses the branch (a fold: the critical point merges with another)"
    ok, why = conditions(prob, v, lam, tol)
    return (v, "") if ok else (None, why)


def follow(prob: TrapProblem, u: np.ndarray, lam_from: float, lam_to: float,
           tol: CriticalTolerances = TOL) -> np.ndarray | None:
    """The branch through ``u`` at ``lam_from`` carried to ``lam_to`` in steps of ``lam_step`` (None if lost)."""
    k = max(1, math.ceil(abs(lam_to - lam_from) / tol.lam_step))
    v = np.asarray(u, float)
    for lam in np.linspace(lam_from, lam_to, k + 1)[1:]:
        v = solve(prob, v, float(lam), tol)
        if v is None:
            return None
    return v


def vanishing_lambda(prob: TrapProblem, u: np.ndarray, lam: float, tol: CriticalTolerances = TOL) -> Vanishing:
    """Follow the class from ``lam`` (where ``u`` solves it) upward; bracket the lambda where it stops existing."""
    lam_max = prob.lam_max
    good_lam, good_u, steps = lam, np.asarray(u, float), 0
    bad_lam, reason = None, ""
    step = tol.lam_step
    while good_lam < lam_max:
        nxt = min(good_lam + step, lam_max)
        v, why = _alive(prob, good_u, nxt, tol)
        steps += 1
        if v is None:
            bad_lam, reason = nxt, why
            break
        good_lam, good_u = nxt, v
    if bad_lam is None:
        return Vanishing(lam, good_lam, None, f"persists up to the admissible maximum lambda = {lam_max:.6g}", steps,
                         tuple(good_u))
    for _ in range(tol.bisect_iters):
        mid = 0.5 * (good_lam + bad_lam)
        v, why = _alive(prob, good_u, mid, tol)
        steps += 1
        if v is None:
            bad_lam, reason = mid, why
        else:
            good_lam, good_u = mid, v
    return Vanishing(lam, good_lam, bad_lam, reason, steps, tuple(good_u))
