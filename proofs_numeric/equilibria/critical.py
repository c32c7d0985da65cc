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

Each saturated edge pushes its agents with f = phi(mu) Delta/mu, Delta = X_i - X_j, phi(mu) = d/dmu p(mu - D, mu),
and df/dDelta = phi' Delta Delta^T/mu^2 + (phi/mu)(I - Delta Delta^T/mu^2): G and its Jacobian are assembled from
these 2 x 2 blocks (floats with numpy, balls with python-flint arb), so only phi and phi' are symbolic.

Gauge: W is invariant under rigid motions, so X_a = 0 and X_b = (u_0, 0) for two agents a, b; the unknowns are
the other coordinates, 2N - 3 of them, with the matching components of G as equations (the dropped three follow
from sum_i G_i = 0 and the torque identity when u_0 != 0).

* :func:`solve` -- Newton (scipy ``root``: MINPACK hybrid, then Levenberg-Marquardt) from a witness's state;
* :func:`krawczyk` -- the certificate: saturated edges whose force vanishes at the solution (a lone edge at a
  spurious critical point of the barrier) are certified one by one by interval Newton on phi(mu) = 0 and their
  far agents placed at the certified distance; the agents the remaining forces join are certified together by
  the Krawczyk operator (K(B) inside the interior of B: a unique zero in B); then every sign and range
  condition is checked on the enclosures. PROVED means every point of the boxes is a trapping state of the class;
* :func:`vanishing_lambda` -- continuation in lambda upward from the witness's lambda and bisection of the first
  lambda where a condition fails (a saturated edge's e reaches 0, a rest edge's mu leaves its range, mu reaches
  r) or Newton loses the branch (a fold), or the admissible range ends (floats).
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
from flexflock_base.settings import settings_type
from proofs_numeric.core.interval import ArbExpr, ball, precision

__all__ = [
    "Certificate",
    "CriticalOptions",
    "TrapProblem",
    "Vanishing",
    "conditions",
    "edge_mu",
    "family_dimension",
    "follow",
    "gauge",
    "hessian_min_eig",
    "krawczyk",
    "positions",
    "residual",
    "solve",
    "vanishing_lambda",
]

HI, REST, LO = 1, 0, -1


@settings_type("critical")
@dataclass(frozen=True)
class CriticalOptions:
    """Named tolerances of the Newton solve, the certificate and the continuation.

    Attributes
    ----------
    newton_tol : float
        Accept a Newton solution with max |G| below this.
    box_radii : tuple of float
        Half-widths of the Krawczyk box around the float solution, relative to max(1, |X|), tried in turn (a
        wide box proves uniqueness in more room; an ill-conditioned one needs a narrow box).
    prec_bits : int
        arb working precision.
    zero_force : float
        A saturated edge with |phi(mu)| below this (relative to max(1, max|phi|)) has zero force at the solution
        (certified separately, by interval Newton on phi).
    cond_max : float
        The Jacobian counts as singular above this condition number.
    lam_step : float
        Continuation step in lambda (with a secant predictor from the last two solutions).
    max_fev : int
        Newton's evaluation budget per unknown (a point past a fold should fail fast).
    bisect_iters : int
        Bisections of the bracket [last lambda with the class, first without].
    sign_margin : float
        A sign condition counts as holding in floats when it holds by this (relative to d_nom).
    lam_cap : float
        Continuation stops at this lambda for potentials without a range (no admissible maximum).
    """

    newton_tol: float = 1e-11
    box_radii: tuple = (1e-7, 1e-9, 1e-11)
    prec_bits: int = 128
    zero_force: float = 1e-7
    cond_max: float = 1e12
    lam_step: float = 0.02
    bisect_iters: int = 24
    max_fev: int = 20
    sign_margin: float = 1e-9
    lam_cap: float = 3.0


TOL = CriticalOptions()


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

    @property
    def saturated(self) -> tuple:
        return tuple(k for k, m in enumerate(self.modes) if m != REST)

    def others(self) -> tuple:
        es = set(self.edges)
        return tuple((i, j) for i in range(self.n) for j in range(i + 1, self.n) if (i, j) not in es)


# ---- phi(mu; D) = d/dmu p(mu - D, mu; r), symbolic once per potential --------------------------------------

_MU, _D, _R = sp.symbols("mu D r", positive=True)


@lru_cache(maxsize=16)
def edge_force(potential: str, r: float):
    """The edge force phi = dp/dmu and phi' = d2p/dmu2, as numpy callables of (mu, D) and as ArbExpr over
    (mu, D): ``(phi, phi', phi_arb, phi'_arb)``."""
    p = POTENTIALS[potential].p(_MU - _D, _MU, _R).subs(_R, sp.Float(r) if POTENTIALS[potential].needs_r else _R)
    f = sp.diff(p, _MU)
    f1 = sp.diff(f, _MU)
    return (sp.lambdify((_MU, _D), f, "numpy"), sp.lambdify((_MU, _D), f1, "numpy"),
            ArbExpr(f, (_MU, _D)), ArbExpr(f1, (_MU, _D)))


# ---- gauge ------------------------------------------------------------------------------------------

def _layout(n: int, a: int, b: int) -> list:
    """(agent, coordinate) of each unknown: agent a is the origin, agent b's x is u_0, its y is 0."""
    return [(b, 0)] + [(k, c) for k in range(n) if k not in (a, b) for c in (0, 1)]


def gauge(X: np.ndarray, a: int = 0, b: int = 1) -> np.ndarray:
    """Gauge coordinates u of X (shape (N, 2)): X_a to the origin, X_b onto the positive x-axis."""
    return _unknowns(gauge_frame(X, a, b), a, b)


def gauge_frame(X: np.ndarray, a: int = 0, b: int = 1) -> np.ndarray:
    Y = np.asarray(X, float) - X[a]
    ang = math.atan2(Y[b, 1], Y[b, 0])
    c, s = math.cos(ang), math.sin(ang)
    return Y @ np.array([[c, -s], [s, c]])


def _unknowns(Y, a, b):
    return np.array([Y[k, c] for k, c in _layout(len(Y), a, b)])


def positions(u, n: int, a: int = 0, b: int = 1) -> np.ndarray:
    """X (shape (N, 2)) of gauge coordinates u."""
    X = np.zeros((n, 2))
    for v, (k, c) in zip(u, _layout(n, a, b)):
        X[k, c] = v
    return X


# ---- floats -----------------------------------------------------------------------------------------

def _forces(prob: TrapProblem, X: np.ndarray, lam: float, edges_idx=None):
    """G (N, 2) and the full Jacobian dG/dX (2N, 2N) of the saturated edges (or of ``edges_idx``)."""
    f0, f1, _a0, _a1 = edge_force(prob.potential, prob.r)
    n = prob.n
    idx = np.asarray(prob.saturated if edges_idx is None else edges_idx, int)
    G = np.zeros((n, 2))
    H = np.zeros((n, 2, n, 2))
    if not len(idx):
        return G, H.reshape(2 * n, 2 * n)
    E = np.asarray(prob.edges)[idx]
    D = prob.d_nom * np.exp(np.asarray(prob.modes)[idx] * lam)
    dl = X[E[:, 0]] - X[E[:, 1]]
    mu = np.hypot(dl[:, 0], dl[:, 1])
    ph, ph1 = np.asarray(f0(mu, D), float) * np.ones_like(mu), np.asarray(f1(mu, D), float) * np.ones_like(mu)
    w = dl / mu[:, None]
    ww = w[:, :, None] * w[:, None, :]
    B = ph1[:, None, None] * ww + (ph / mu)[:, None, None] * (np.eye(2)[None] - ww)
    f = ph[:, None] * w
    np.add.at(G, E[:, 0], f)
    np.add.at(G, E[:, 1], -f)
    for (i, j), b in zip(E, B):     # m <= N(N-1)/2 small blocks
        H[i, :, i, :] += b
        H[j, :, j, :] += b
        H[i, :, j, :] -= b
        H[j, :, i, :] -= b
    return G, H.reshape(2 * n, 2 * n)


def _sel(n, a, b):
    return [2 * k + c for k, c in _layout(n, a, b)]


def _F(prob, u, lam, a=0, b=1):
    G, _H = _forces(prob, positions(u, prob.n, a, b), lam)
    return G.ravel()[_sel(prob.n, a, b)]


def _J(prob, u, lam, a=0, b=1):
    _G, H = _forces(prob, positions(u, prob.n, a, b), lam)
    s = _sel(prob.n, a, b)
    return H[np.ix_(s, s)]


def edge_mu(prob: TrapProblem, u, a: int = 0, b: int = 1) -> np.ndarray:
    X = positions(u, prob.n, a, b)
    return np.array([math.hypot(*(X[i] - X[j])) for i, j in prob.edges])


def family_dimension(prob: TrapProblem, u: np.ndarray, lam: float, tol: CriticalOptions = TOL) -> int:
    """Rank deficiency of the gauge-fixed Jacobian at ``u`` (0: an isolated critical point)."""
    if not len(u):
        return 0
    sv = np.linalg.svd(_J(prob, u, lam), compute_uv=False)
    return int(np.sum(sv <= sv[0] / tol.cond_max)) if sv[0] > 0 else len(u)


def hessian_min_eig(prob: TrapProblem, u: np.ndarray, lam: float) -> float:
    """Smallest eigenvalue of the gauge-fixed Hessian of W (the Jacobian of G, symmetric) at ``u``: > 0 means a
    strict local minimum of W with D* frozen at its bounds (rest edges not counted), a necessary sign of a trap
    that attracts, not a proof of it."""
    if not len(u):
        return 0.0
    Jm = _J(prob, u, lam)
    return float(np.min(np.linalg.eigvalsh(0.5 * (Jm + Jm.T))))


def residual(prob: TrapProblem, u: np.ndarray, lam: float) -> float:
    return float(np.max(np.abs(_F(prob, u, lam)))) if len(u) else 0.0


def solve(prob: TrapProblem, u0: np.ndarray, lam: float, tol: CriticalOptions = TOL) -> np.ndarray | None:
    """Newton from ``u0`` (MINPACK hybrid, then Levenberg-Marquardt for rank-deficient families); None unless
    max|G| < tol.newton_tol."""
    u = np.asarray(u0, float)
    k = max(1, len(u))
    for method in ("hybr", "lm"):
        opts = ({"xtol": 1e-14, "maxfev": tol.max_fev * k} if method == "hybr"
                else {"xtol": 1e-15, "ftol": 1e-15, "maxiter": tol.max_fev * k})
        with np.errstate(all="ignore"):
            sol = root(lambda v: _F(prob, v, lam), u, jac=lambda v: _J(prob, v, lam), method=method, options=opts)
        v = np.asarray(sol.x, float)
        if np.all(np.isfinite(v)) and residual(prob, v, lam) < tol.newton_tol:
            return v
    return None


def conditions(prob: TrapProblem, u: np.ndarray, lam: float, tol: CriticalOptions = TOL) -> tuple[bool, str]:
    """Do the class's sign and range conditions hold at ``u`` (floats, with ``sign_margin``)? (ok, what fails)."""
    mu = edge_mu(prob, u)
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
    if prob.join_mu is not None:
        X = positions(u, prob.n)
        for i, j in prob.others():
            if math.hypot(*(X[i] - X[j])) <= prob.join_mu:
                return False, f"the pair ({i}, {j}), not an edge, comes within the join distance"
    return True, ""


# ---- the certificate ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Certificate:
    """The arb certificate of one class at one lambda ("PROVED" or "INCONCLUSIVE" with ``reason``)."""

    status: str
    lam: float
    box_radius: float
    prec_bits: int
    reason: str
    margins: dict
    zero_force_edges: tuple = ()
    krawczyk_agents: tuple = ()

    def to_dict(self) -> dict:
        return {"status": self.status, "lambda": self.lam, "box_radius": self.box_radius,
                "prec_bits": self.prec_bits, "reason": self.reason, "margins": self.margins,
                "zero_force_edges": [list(e) for e in self.zero_force_edges],
                "krawczyk_agents": list(self.krawczyk_agents),
                "method": "arb (python-flint): interval Newton on phi(mu) = 0 for the edges whose force vanishes, "
                          "Krawczyk operator on the gauge-fixed G = 0 of the agents the other saturated edges "
                          "join, then the sign and range conditions on the enclosures"}


def _lower(val: arb) -> float:
    """A float at or below the ball's lower end."""
    return float(np.nextafter(float(val.mid() - val.rad()), -np.inf))


def _b(v: float) -> arb:
    return ball(float(v), float(v))


def _root_1d(prob, k, mu0, lam, tol) -> arb | None:
    """Interval Newton on phi(mu; D_k) = 0 around mu0: a ball holding its unique root, or None."""
    _f0, _f1, fa, fa1 = edge_force(prob.potential, prob.r)
    D = prob.d_nom * _b(lam * prob.modes[k]).exp()
    rad = tol.box_radii[0] * max(1.0, mu0)
    B = ball(mu0 - rad, mu0 + rad)
    m = _b(mu0)
    N = m - fa([m, D]) / fa1([B, D])
    return N if (N.is_finite() and B.contains_interior(N)) else None


def _arb_forces(prob, Xb, lam_b, idx):
    """G (list of 2 balls per agent) and the Jacobian blocks of the edges ``idx`` at ball positions Xb."""
    _f0, _f1, fa, fa1 = edge_force(prob.potential, prob.r)
    n = prob.n
    G = [[arb(0), arb(0)] for _ in range(n)]
    H = [[arb(0) for _ in range(2 * n)] for _ in range(2 * n)]
    for k in idx:
        i, j = prob.edges[k]
        D = prob.d_nom * (lam_b * prob.modes[k]).exp()
        dl = [Xb[i][0] - Xb[j][0], Xb[i][1] - Xb[j][1]]
        mu = (dl[0] * dl[0] + dl[1] * dl[1]).sqrt()
        ph, ph1 = fa([mu, D]), fa1([mu, D])
        w = [dl[0] / mu, dl[1] / mu]
        for c in (0, 1):
            G[i][c] += ph * w[c]
            G[j][c] -= ph * w[c]
        for c in (0, 1):
            for d in (0, 1):
                blk = ph1 * w[c] * w[d] + ph / mu * ((1 if c == d else 0) - w[c] * w[d])
                for p_, q_, sg in ((i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)):
                    H[2 * p_ + c][2 * q_ + d] += sg * blk
    return G, H


def _fail(lam, rad, tol, why, margins=None, zf=(), ka=()):
    return Certificate("INCONCLUSIVE", lam, rad, tol.prec_bits, why, margins or {}, zf, ka)


def krawczyk(prob: TrapProblem, u: np.ndarray, lam: float, tol: CriticalOptions = TOL) -> Certificate:
    """Prove, in arb, a trapping state of the class near ``u`` at ``lam`` (see the module docstring); the box
    radii of ``tol.box_radii`` are tried in turn, the first proof (or the last failure) is returned."""
    cert = None
    for rad in tol.box_radii:
        cert = _krawczyk(prob, u, lam, tol, rad)
        if cert.status == "PROVED":
            break
    return cert


def _krawczyk(prob: TrapProblem, u: np.ndarray, lam: float, tol: CriticalOptions, rel: float) -> Certificate:
    X = positions(u, prob.n)
    f0 = edge_force(prob.potential, prob.r)[0]
    phis = {k: float(f0(math.hypot(*(X[prob.edges[k][0]] - X[prob.edges[k][1]])),
                        prob.d_nom * math.exp(prob.modes[k] * lam))) for k in prob.saturated}
    scale = max(1.0, max(abs(v) for v in phis.values()))
    zero = tuple(k for k, v in phis.items() if abs(v) <= tol.zero_force * scale)
    force = tuple(k for k in prob.saturated if k not in zero)
    agents = tuple(sorted({a for k in force for a in prob.edges[k]}))
    rad = rel * max(1.0, float(np.max(np.abs(X))))
    zf = tuple(prob.edges[k] for k in zero)
    with precision(tol.prec_bits):
        lam_b = _b(lam)
        Xb: dict = {}
        if agents:
            a, b = agents[0], agents[1]
            Y = gauge_frame(X, a, b)
            sub = [(k, c) for k, c in _layout(prob.n, a, b) if k in agents]
            uu = np.array([Y[k, c] for k, c in sub])
            _G, H = _forces(prob, Y, lam, force)
            sidx = [2 * k + c for k, c in sub]
            Jm = H[np.ix_(sidx, sidx)]
            if not np.all(np.isfinite(Jm)) or np.linalg.cond(Jm) > tol.cond_max:
                return _fail(lam, rad, tol, "Jacobian of the force-carrying agents singular: a family of critical "
                             "points (free rotation or translation of a sub-configuration), no isolated zero to "
                             "certify", zf=zf, ka=agents)
            Yinv = np.linalg.inv(Jm)
            box = [ball(v - rad, v + rad) for v in uu]
            pt = [_b(v) for v in uu]

            def place(vals):
                out = {a: [arb(0), arb(0)], b: [arb(0), arb(0)]}
                for (k, c), v in zip(sub, vals):
                    out.setdefault(k, [arb(0), arb(0)])[c] = v
                return out
            Gp, _Hp = _arb_forces(prob, place(pt), lam_b, force)
            _Gb, Hb = _arb_forces(prob, place(box), lam_b, force)
            m = len(sub)
            Fp = arb_mat([[Gp[k][c]] for k, c in sub])
            Jb = arb_mat([[Hb[si][sj] for sj in sidx] for si in sidx])
            Ya = arb_mat([[arb(float(Yinv[p_, q_])) for q_ in range(m)] for p_ in range(m)])
            eye = arb_mat([[arb(1 if p_ == q_ else 0) for q_ in range(m)] for p_ in range(m)])
            K = arb_mat([[v] for v in pt]) - Ya * Fp + (eye - Ya * Jb) * arb_mat([[box[q_] - pt[q_]] for q_ in range(m)])
            if not all(box[q_].contains_interior(K[q_, 0]) for q_ in range(m)):
                return _fail(lam, rad, tol, "the Krawczyk image is not inside the box", zf=zf, ka=agents)
            Xb = place(box)
        else:
            a, b = 0, 1
            Y = gauge_frame(X, a, b)
        roots = {}
        for k in zero:
            i, j = prob.edges[k]
            rt = _root_1d(prob, k, math.hypot(*(Y[i] - Y[j])), lam, tol)
            if rt is None:
                return _fail(lam, rad, tol, f"interval Newton did not isolate the root of dp/dmu on edge ({i}, {j})",
                             zf=zf, ka=agents)
            roots[k] = rt
        # agents outside the force system: reached through zero-force edges (at the certified distance, along the
        # float direction) or free (at the float position)
        pending = [k for k in zero]
        progress = True
        while pending and progress:
            progress = False
            for k in list(pending):
                i, j = prob.edges[k]
                if i in Xb and j in Xb:
                    return _fail(lam, rad, tol, f"zero-force edge ({i}, {j}) closes a cycle: its length is an extra "
                                 "equation not certified here", zf=zf, ka=agents)
                if i in Xb or j in Xb:
                    src, dst = (i, j) if i in Xb else (j, i)
                    dx = [_b(Y[dst, 0] - Y[src, 0]), _b(Y[dst, 1] - Y[src, 1])]
                    nr = (dx[0] * dx[0] + dx[1] * dx[1]).sqrt()
                    Xb[dst] = [Xb[src][0] + roots[k] * dx[0] / nr, Xb[src][1] + roots[k] * dx[1] / nr]
                    pending.remove(k)
                    progress = True
            if pending and not progress:   # a component without a placed agent: anchor one at its float position
                i = prob.edges[pending[0]][0]
                Xb[i] = [_b(Y[i, 0]), _b(Y[i, 1])]
                progress = True
        for k in range(prob.n):
            Xb.setdefault(k, [_b(Y[k, 0]), _b(Y[k, 1])])
        return _check_all(prob, Xb, lam_b, roots, rad, tol, zf, agents, lam)


def _check_all(prob, Xb, lam_b, roots, rad, tol, zf, agents, lam) -> Certificate:
    lo_b, hi_b = prob.d_nom * (-lam_b).exp(), prob.d_nom * lam_b.exp()
    margins: dict = {}

    def mu_of(i, j):
        dx, dy = Xb[i][0] - Xb[j][0], Xb[i][1] - Xb[j][1]
        return (dx * dx + dy * dy).sqrt()
    for k, ((i, j), m) in enumerate(zip(prob.edges, prob.modes)):
        mu = roots.get(k, mu_of(i, j))
        checks = {HI: [("sat_e_min", mu - hi_b)], LO: [("sat_e_min", lo_b - mu)],
                  REST: [("rest_range_min", mu - lo_b), ("rest_range_min", hi_b - mu)]}[m]
        checks.append(("mu_positive", mu))
        if POTENTIALS[prob.potential].needs_r:
            checks.append(("below_r", prob.r - mu))
        for name, val in checks:
            if not (val > 0):
                return _fail(lam, rad, tol, f"{name} not proved on edge ({i}, {j}): enclosure {val.str(radius=True)}",
                             margins, zf, agents)
            margins[name] = min(margins.get(name, math.inf), _lower(val))
        if m != REST:    # the largest saturated |e| bounded below: the state's max|e| (what the convergence rule reads)
            margins["sat_e_max_lower"] = max(margins.get("sat_e_max_lower", 0.0), _lower(checks[0][1]))
    if prob.join_mu is not None:
        for i, j in prob.others():
            val = mu_of(i, j) - prob.join_mu
            if not (val > 0):
                return _fail(lam, rad, tol, f"the pair ({i}, {j}) is not proved beyond the join distance", margins,
                             zf, agents)
            margins["nonedge_min"] = min(margins.get("nonedge_min", math.inf), _lower(val))
    return Certificate("PROVED", lam, rad, tol.prec_bits, "", margins, zf, agents)


# ---- the branch in lambda -------------------------------------------------------------------------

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


def follow(prob: TrapProblem, u: np.ndarray, lam_from: float, lam_to: float,
           tol: CriticalOptions = TOL) -> np.ndarray | None:
    """The branch through ``u`` at ``lam_from`` carried to ``lam_to`` in steps of ``lam_step`` (None if lost)."""
    k = max(1, math.ceil(abs(lam_to - lam_from) / tol.lam_step))
    v = np.asarray(u, float)
    for lam in np.linspace(lam_from, lam_to, k + 1)[1:]:
        v = solve(prob, v, float(lam), tol)
        if v is None:
            return None
    return v


def _alive(prob, u, lam, tol):
    v = solve(prob, u, lam, tol)
    if v is None:
        return None, "Newton loses the branch (a fold: the critical point merges with another)"
    ok, why = conditions(prob, v, lam, tol)
    return (v, "") if ok else (None, why)


def vanishing_lambda(prob: TrapProblem, u: np.ndarray, lam: float, tol: CriticalOptions = TOL) -> Vanishing:
    """Follow the class from ``lam`` (where ``u`` solves it) upward; bracket the lambda where it stops existing."""
    lam_max = prob.lam_max
    good_lam, good_u, steps = lam, np.asarray(u, float), 0
    bad_lam, reason = None, ""
    prev = None      # (lambda, u) before good: the secant predictor
    while good_lam < lam_max:
        nxt = min(good_lam + tol.lam_step, lam_max)
        guess = good_u if prev is None else good_u + (good_u - prev[1]) * (nxt - good_lam) / (good_lam - prev[0])
        v, why = _alive(prob, guess, nxt, tol)
        if v is None and prev is not None:
            v, why = _alive(prob, good_u, nxt, tol)
        steps += 1
        if v is None:
            bad_lam, reason = nxt, why
            break
        prev, good_lam, good_u = (good_lam, good_u), nxt, v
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
