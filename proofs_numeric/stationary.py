"""Search for spurious stationary points of the closed loop (the LaSalle step of both proofs).

Both proofs end with "the largest invariant set in {V' = 0} contains only e = 0". We look for states
where the closed loop does not move although max_ij |e_ij| >= delta:

* every agent at rest: v_i = omega_i = 0, equivalently H_i G_i^T = 0 (o_i, o_i^perp span R^2);
* every edge either at rest (e_ij = 0, s_ij inside its range) or with s_ij **at a bound** and e_ij of the
  matching sign -- the limit d_ij -> +-infinity of the ASP, where s saturates and K = ds/dd -> 0.

To express that limit, s_ij is the unknown, not d_ij: :func:`s_direct_model` swaps the model's policy for
one whose "d" *is* s (s(d) = d) and keeps its d-dot, so :func:`analysis.system.build_system` composes the
same generated kernels with s as the edge state. On the s-scale the ASP reads s' = K_s(s) tanh(e/2) with
K_s = ds/dd expressed in s (derived by sympy from the policy, :func:`s_rate_factor`), which vanishes
smoothly at the bounds: s at a bound is then an ordinary equilibrium of the compactified system.

Per start, every edge gets a *mode* (rest / at upper bound / at lower bound) -- half the starts take the
mode their random start configuration suggests, half a random one -- and IPOPT minimises
sum_i (v_i^2 + omega_i^2) at theta = 0 subject to the mode's constraints and |e_k| >= delta on one
saturated edge k. A point is accepted only after a float64 re-check of residuals and modes that does not
trust IPOPT's flags, then re-solved at a tighter tolerance. Characterisation (Jacobians by CasADi AD,
LMI) and attraction (CVODES simulation of the *original* model, finite d) follow the search.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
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

from .feasibility import reference_lambda
from .odeint import integrate
from .verdict import Evidence, Kind, Verdict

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


# ---- problem and configuration ------------------------------------------------------------------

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


@dataclass(frozen=True)
class SearchConfig:
    """Multi-start settings and the acceptance tolerances (all float64 re-checks).

    Attributes
    ----------
    delta : float
        Required max |e_ij| (relative to d_nom: the constraint is |e_k| >= delta * d_nom).
    residual_tol : float
        Accept when max_i ||(v_i, omega_i)|| <= residual_tol.
    tight_residual_tol, tight_ipopt_tol : float
        The re-verification: re-solve from the point at ``tight_ipopt_tol`` and demand this residual.
    edge_tol : float
        |e| on rest edges, wrong-sign slack on saturated edges.
    mu_min_rel : float
        mu_ij >= mu_min_rel * d_nom (mu = 0 is a singularity of the kernels).
    dedup_decimals : int
    """

    n_starts: int = 24
    seed: int = 20240502
    delta: float = 0.02
    box: float = 1.5
    ipopt_tol: float = 1e-12
    max_iter: int = 400
    residual_tol: float = 1e-8
    tight_residual_tol: float = 1e-11
    tight_ipopt_tol: float = 1e-15
    edge_tol: float = 1e-8
    mu_min_rel: float = 1e-3
    dedup_decimals: int = 5
    mode_rounds: int = 4
    flow_time: float = 40.0
    sat_band: float = 0.02   #: s within this fraction of the log-range of a bound counts as saturated


@dataclass(frozen=True)
class StationaryPoint:
    """A stationary point of the compactified closed loop with max|e| >= delta.

    Attributes
    ----------
    positions : list, shape (N, 2)
    s : list, shape (M,)
    modes : list of int, shape (M,)   (0 rest, +1 s at upper bound, -1 s at lower bound)
    mu, e : list, shape (M,)
    residual : float
        max_i ||(v_i, omega_i)|| (float64, theta-independent).
    G_norm, HG_norm : list, shape (N,)
        ||G_i|| and ||H_i G_i^T||: an agent with HG ~ 0 but G != 0 sits where the Hessian is singular.
    """

    positions: list
    s: list
    modes: list
    mu: list
    e: list
    residual: float
    G_norm: list
    HG_norm: list
    start: int

    @property
    def max_abs_e(self) -> float:
        return float(np.max(np.abs(self.e)))

    def mechanisms(self, g_tol: float = 1e-6) -> list[str]:
        out = []
        if any(m != REST for m in self.modes):
            out.append("saturation: s at a bound, d -> +-inf, K -> 0")
        if any(g > g_tol and hg <= g_tol * max(1.0, g) for g, hg in zip(self.G_norm, self.HG_norm)):
            out.append("singular Hessian: H_i G_i^T = 0 with G_i != 0")
        if all(g <= g_tol for g in self.G_norm):
            out.append("critical point of sum p with e != 0 (G_i = 0 for all i)")
        return out

    def to_dict(self) -> dict:
        d = asdict(self)
        d["max_abs_e"] = self.max_abs_e
        d["mechanisms"] = self.mechanisms()
        return d


@dataclass(frozen=True)
class SearchResult:
    problem: StationaryProblem
    points: tuple
    n_starts: int
    n_success: int          #: IPOPT reported success
    n_accepted: int         #: starts whose point passed the float64 re-check (before de-duplication)
    config: SearchConfig = field(repr=False)


# ---- the search ---------------------------------------------------------------------------------

@lru_cache(maxsize=64)
def _search_functions(prob: StationaryProblem):
    """CasADi NLP pieces on w = [x(N), y(N), s(M)] (theta = 0 in the controls: residual is theta-free)."""
    sys_s = build_system(s_direct_model(prob.model), prob.n, prob.edges)
    n, m = prob.n, len(prob.edges)
    w = ca.SX.sym("w", 2 * n + m)
    z = ca.vertcat(w[:2 * n], ca.SX.zeros(n), w[2 * n:])
    p = ca.DM(prob.params)
    v, om = sys_s.controls(z, p)
    mu, _s, _D, e, _dd = sys_s.edge_metrics(z, p)
    obj = ca.sumsqr(v) + ca.sumsqr(om)
    g = ca.vertcat(mu, e)
    # G_i and H_i G_i^T for the report: G from AD of sum_i P_i wrt X is not needed -- use the kernels
    from analysis.codegen import kernels
    k = kernels(s_direct_model(prob.model))
    Gs = [ca.SX.zeros(2) for _ in range(n)]
    Hs = [k.field(w[i], w[n + i])[1] for i in range(n)]
    Xs = [k.field(w[i], w[n + i])[0] for i in range(n)]
    for kk, (i, j) in enumerate(prob.edges):
        F = k.edge(Xs[i], Xs[j], w[2 * n + kk], p)[6]
        Gs[i] = Gs[i] + F
        Gs[j] = Gs[j] - F
    HG = [ca.vertcat(H[0] * G[0] + H[1] * G[1], H[1] * G[0] + H[2] * G[1]) for H, G in zip(Hs, Gs)]
    diag = ca.Function("diag", [w], [ca.vertcat(*[ca.norm_2(G) for G in Gs]),
                                     ca.vertcat(*[ca.norm_2(h) for h in HG]), v, om, mu, e])
    nlp = {"x": w, "f": obj, "g": g}
    return nlp, diag


def _solver(prob, tol, max_iter):
    nlp, _ = _search_functions(prob)
    return ca.nlpsol("S", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                                         "ipopt.tol": tol, "ipopt.max_iter": max_iter,
                                         "show_eval_warnings": False})


def _draw_start(prob, rng, cfg, natural: bool, diag):
    n, m = prob.n, len(prob.edges)
    lo, hi = prob.bounds
    d_nom = prob.params[0]
    pos = rng.uniform(-cfg.box, cfg.box, size=2 * n)
    if not prob.adaptive:
        return pos, np.ones(m), np.zeros(m, dtype=int)
    s0 = np.exp(rng.uniform(math.log(lo), math.log(hi), size=m))
    mu0 = np.asarray(diag(np.concatenate([pos, s0]))[4]).ravel()
    if natural:  # the mode the start suggests: where mu falls relative to [d lo, d hi]
        modes = np.where(mu0 > d_nom * hi, HI, np.where(mu0 < d_nom * lo, LO, REST))
    else:
        modes = rng.choice([REST, HI, LO], size=m)
    if not np.any(modes != REST):
        modes[rng.integers(m)] = rng.choice([HI, LO])
    return pos, s0, modes


def _bounds(prob, cfg, modes, k_edge, sign, rng_s0):
    n, m = prob.n, len(prob.edges)
    lo, hi = prob.bounds
    d_nom, r = prob.params[0], prob.params[3]
    lbx = np.full(2 * n + m, -np.inf)
    ubx = np.full(2 * n + m, np.inf)
    s_lb = np.where(modes == HI, hi, lo)
    s_ub = np.where(modes == LO, lo, hi)
    lbx[2 * n:], ubx[2 * n:] = s_lb, s_ub
    mu_hi = r * (1 - 1e-9) if prob.model.potential.needs_r else np.inf
    lbg = np.concatenate([np.full(m, cfg.mu_min_rel * d_nom), np.where(modes == HI, 0.0, -np.inf)])
    ubg = np.concatenate([np.full(m, mu_hi), np.where(modes == LO, 0.0, np.inf)])
    if prob.adaptive:  # the fixed policy has no edge state: e is free there
        rest = modes == REST
        lbg[m:][rest] = 0.0
        ubg[m:][rest] = 0.0
    else:
        lbg[m:], ubg[m:] = -np.inf, np.inf
    if sign > 0:
        lbg[m + k_edge] = cfg.delta * d_nom
    else:
        ubg[m + k_edge] = -cfg.delta * d_nom
    return lbx, ubx, lbg, ubg


def check_point(prob: StationaryProblem, w: np.ndarray, modes, cfg: SearchConfig, residual_tol: float):
    """Float64 re-check of a candidate (residual, modes, |e| >= delta); None when it fails."""
    _, diag = _search_functions(prob)
    n, m = prob.n, len(prob.edges)
    lo, hi = prob.bounds
    Gn, HGn, v, om, mu, e = (np.asarray(a).ravel() for a in diag(w))
    if not np.all(np.isfinite(np.concatenate([v, om, mu, e]))):
        return None
    res = float(np.max(np.hypot(v, om)))
    s = w[2 * n:]
    ok = res <= residual_tol and np.max(np.abs(e)) >= cfg.delta * prob.params[0] * (1 - 1e-9)
    ok = ok and np.all(mu >= cfg.mu_min_rel * prob.params[0] * (1 - 1e-9))
    for kk in range(m if prob.adaptive else 0):
        if modes[kk] == REST:
            ok = ok and abs(e[kk]) <= cfg.edge_tol and lo <= s[kk] <= hi
        elif modes[kk] == HI:
            ok = ok and s[kk] == hi and e[kk] >= -cfg.edge_tol
        else:
            ok = ok and s[kk] == lo and e[kk] <= cfg.edge_tol
    if not ok:
        return None
    return res, Gn, HGn, mu, e


def _modes_from_state(prob, w, diag, cfg):
    """Modes a state suggests: saturated where s is near a bound with e of the matching sign."""
    m = len(prob.edges)
    if not prob.adaptive:
        return np.zeros(m, dtype=int)
    lo, hi = prob.bounds
    e = np.asarray(diag(w)[5]).ravel()
    ls = np.log(w[2 * prob.n:])
    near = cfg.sat_band * (math.log(hi) - math.log(lo))
    return np.where((ls >= math.log(hi) - near) & (e > 0), HI,
                    np.where((ls <= math.log(lo) + near) & (e < 0), LO, REST))


def _flow_start(prob, pos, s0, cfg):
    """Follow the reduced compactified flow for a while: lands near attracting points (seeded start)."""
    _, reduced = compact_dynamics(prob)
    z0 = np.concatenate([pos, s0]) if prob.adaptive else pos
    try:
        zT = integrate(reduced, z0, [0.0, cfg.flow_time], rtol=1e-6, atol=1e-8)[-1]
    except RuntimeError:
        return None
    if not np.all(np.isfinite(zT)):
        return None
    return zT[:2 * prob.n], (zT[2 * prob.n:] if prob.adaptive else s0)


def search(prob: StationaryProblem, cfg: SearchConfig = SearchConfig()) -> SearchResult:
    """Multi-start search for stationary points with max|e| >= delta (seeded, see module doc).

    Even starts follow the reduced flow first (:func:`_flow_start`) and take the modes it suggests; odd
    starts take random modes. A failed solve updates the modes from the signs of e and retries
    (``cfg.mode_rounds`` times), an active-set iteration on the edge modes.
    """
    _nlp, diag = _search_functions(prob)
    solver = _solver(prob, cfg.ipopt_tol, cfg.max_iter)
    tight = _solver(prob, cfg.tight_ipopt_tol, cfg.max_iter)
    rng = np.random.default_rng(cfg.seed)
    n, m = prob.n, len(prob.edges)
    lo, hi = prob.bounds
    found: dict = {}
    n_success = n_accepted = 0
    for st in range(cfg.n_starts):
        flow = st % 2 == 0
        pos, s0, modes = _draw_start(prob, rng, cfg, natural=False, diag=diag)
        if flow:
            fs = _flow_start(prob, pos, s0, cfg)
            if fs is not None:
                pos, s0 = fs
                modes = _modes_from_state(prob, np.concatenate([pos, s0]), diag, cfg)
        pick = rng.random()  # consumed on every start so that the stream does not depend on outcomes
        sign_pick = rng.random()
        chk = None
        for _round in range(cfg.mode_rounds):
            w_start = np.concatenate([pos, np.clip(s0, lo, hi)])
            e0 = np.asarray(diag(w_start)[5]).ravel()
            cand = np.flatnonzero(modes != REST) if prob.adaptive else np.arange(m)
            if len(cand) == 0:
                break
            # the constrained edge: the largest |e| of the start when following the flow, else random
            k_edge = int(cand[np.argmax(np.abs(e0[cand]))]) if flow else int(cand[int(pick * len(cand))])
            sign = int(modes[k_edge]) if prob.adaptive else (int(np.sign(e0[k_edge])) or 1 if flow
                                                              else (1 if sign_pick < 0.5 else -1))
            lbx, ubx, lbg, ubg = _bounds(prob, cfg, modes, k_edge, sign, None)
            w0 = np.clip(w_start, lbx, ubx)
            sol = solver(x0=w0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            n_success += bool(solver.stats()["success"])
            w = np.clip(np.asarray(sol["x"]).ravel(), lbx, ubx)  # IPOPT may sit 1e-16 outside a bound
            if check_point(prob, w, modes, cfg, cfg.residual_tol) is not None:
                # re-verification at tighter tolerance, from the accepted point
                sol2 = tight(x0=w, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
                w2 = np.clip(np.asarray(sol2["x"]).ravel(), lbx, ubx)
                chk = check_point(prob, w2, modes, cfg, cfg.tight_residual_tol)
                break
            if not prob.adaptive:
                break
            e = np.asarray(diag(w)[5]).ravel()
            new = np.where(e > cfg.edge_tol, HI, np.where(e < -cfg.edge_tol, LO, REST))
            if np.array_equal(new, modes):
                break
            modes, pos, s0 = new, w[:2 * n], w[2 * n:]
        if chk is None:
            continue
        n_accepted += 1
        res, Gn, HGn, mu, e = chk
        # label-free key: the multiset of (mu, e, mode) over the edges
        key = tuple(sorted(zip(np.round(mu, cfg.dedup_decimals), np.round(e, cfg.dedup_decimals),
                               (int(x) for x in modes))))
        if key in found and found[key].residual <= res:
            continue
        found[key] = StationaryPoint(np.column_stack([w2[:n], w2[n:2 * n]]).tolist(), w2[2 * n:].tolist(),
                                     [int(x) for x in modes], mu.tolist(), e.tolist(), res, Gn.tolist(),
                                     HGn.tolist(), st)
    pts = tuple(sorted(found.values(), key=lambda p: -p.max_abs_e))
    return SearchResult(prob, pts, cfg.n_starts, n_success, n_accepted, cfg)


# ---- local character and attraction -------------------------------------------------------------

@dataclass(frozen=True)
class AnalysisConfig:
    """Tolerances of :func:`characterise` and :func:`attraction`.

    Attributes
    ----------
    zero_tol : float
        |Re(eig)| <= zero_tol * max(1, ||J||) counts as a zero eigenvalue. Not 1e-8: the zero eigenvalues
        here come in Jordan blocks (free heading + lateral direction), and a block of size k is split by
        rounding into eigenvalues of size u^(1/k) ||J|| (1.5e-8 for k = 2, 6e-6 for k = 3).
    perturbation : float
        Std of the position perturbation, relative to d_nom.
    d_saturated : float
        A saturated edge starts at d = d_nom +- d_saturated (s within ~4 lambda e^-d_saturated of its bound).
    horizons : tuple of float
    attract_dist, attract_residual : float
        Attracting when, at the last horizon, max_ij |mu_ij - mu*_ij| <= attract_dist * d_nom, the agents'
        residual max ||(v_i, omega_i)|| <= attract_residual and max|e| >= delta d_nom / 2.
    rtol, tight_rtol : float
        CVODES tolerances of the simulation and of its re-verification.
    """

    zero_tol: float = 1e-5
    perturbation: float = 0.01
    d_saturated: float = 8.0
    horizons: tuple = (100.0, 300.0, 600.0)
    attract_dist: float = 0.05
    growth: float = 1.5
    rtol: float = 1e-8
    tight_rtol: float = 1e-11
    seed: int = 20240503


def _eig_counts(J: np.ndarray, zero_tol: float) -> dict:
    ev = np.linalg.eigvals(J) if J.size else np.zeros(0)
    thr = zero_tol * max(1.0, float(np.linalg.norm(J, 2)) if J.size else 1.0)
    return {"n_pos": int(np.sum(ev.real > thr)), "n_zero": int(np.sum(np.abs(ev.real) <= thr)),
            "n_neg": int(np.sum(ev.real < -thr)), "max_re": float(ev.real.max()) if ev.size else float("nan"),
            "eigenvalues_re_sorted": sorted(float(x) for x in ev.real)}


def characterise(prob: StationaryProblem, pt: StationaryPoint, cfg: AnalysisConfig = AnalysisConfig()) -> dict:
    """Jacobian eigenvalues (full unicycle and holonomic reduction, CasADi AD) and an LMI certificate.

    Degenerate directions: every agent with H_i G_i^T = 0 has a free heading (zero column in theta) and,
    for the unicycle, a zero lateral direction; translations/rotations of the formation (quadratic field)
    and x-translations (cubic field) are symmetries. The LMI is therefore solved on the stable invariant
    subspace of the *reduced* Jacobian (:func:`proofs_numeric.lmi.lyapunov_certificate`).
    """
    from .lmi import LMITolerances, lyapunov_certificate
    full, reduced = compact_dynamics(prob)
    n = prob.n
    pos = np.asarray(pt.positions)
    xy = np.concatenate([pos[:, 0], pos[:, 1]])
    s = np.asarray(pt.s)
    th = np.random.default_rng(cfg.seed).uniform(-np.pi, np.pi, n)  # heading is free at the point
    zf = np.concatenate([xy, th, s]) if prob.adaptive else np.concatenate([xy, th])
    zr = np.concatenate([xy, s]) if prob.adaptive else xy
    zs = ca.SX.sym("z", zf.size)
    Jf = np.asarray(ca.Function("Jf", [zs], [ca.jacobian(full(zs), zs)])(zf))
    zrs = ca.SX.sym("z", zr.size)
    Jr = np.asarray(ca.Function("Jr", [zrs], [ca.jacobian(reduced(zrs), zrs)])(zr))
    cert = lyapunov_certificate(Jr, tol=LMITolerances(zero_tol=cfg.zero_tol))
    red = _eig_counts(Jr, cfg.zero_tol)
    if red["n_pos"]:
        character = "unstable (reduced Jacobian has an eigenvalue with Re > 0)"
    elif cert.certified:
        character = (f"transversally stable: LMI certificate on the {cert.subspace_dim}-dim stable subspace of "
                     f"the reduced Jacobian, {red['n_zero']} degenerate direction(s) not certified")
    else:
        character = "undetermined by linearisation"
    return {"full_jacobian": _eig_counts(Jf, cfg.zero_tol), "reduced_jacobian": red,
            "lmi": cert.summary(), "character": character, "theta_used": th.tolist()}


def attraction(prob: StationaryProblem, pt: StationaryPoint, cfg: AnalysisConfig = AnalysisConfig(), *,
               rtol: float | None = None, seed_offset: int = 0) -> dict:
    """Simulate the *original* closed loop (finite d) from a small perturbation of ``pt``.

    Returns a dict with per-horizon distance to the point's mu, agent residual and max|e|, the d drift
    rates of the saturated edges, and ``attracting`` (criteria in :class:`AnalysisConfig`).
    """
    sysm = build_system(prob.model, prob.n, prob.edges)
    n, m = prob.n, len(prob.edges)
    d_nom = prob.params[0]
    rng = np.random.default_rng(cfg.seed + seed_offset)
    pos = np.asarray(pt.positions) + cfg.perturbation * d_nom * rng.standard_normal((n, 2))
    th = rng.uniform(-np.pi, np.pi, n)
    if prob.adaptive:
        lo, hi = prob.bounds
        d_of_s = s_inverse(prob.model.policy)
        margin = 1e-9 * (hi - lo)
        d = np.array([d_nom + mode * cfg.d_saturated if mode != REST else
                      float(d_of_s(min(max(sv, lo + margin), hi - margin), prob.params))
                      for sv, mode in zip(pt.s, pt.modes)])
    else:
        d = np.full(m, d_nom)
    z0 = np.concatenate([pos[:, 0], pos[:, 1], th, d])
    times = [0.0, *cfg.horizons]
    rt = cfg.rtol if rtol is None else rtol
    try:
        zs = integrate(sysm.rhs, z0, times, rtol=rt, atol=rt * 1e-2, p=prob.params)
    except RuntimeError as exc:
        return {"attracting": False, "error": str(exc)}
    mu_star = np.asarray(pt.mu)
    rows = []
    for t, z in zip(cfg.horizons, zs):
        mu, _s, _D, e, _dd = (np.asarray(a).ravel() for a in sysm.edge_metrics(z, prob.params))
        v, om = (np.asarray(a).ravel() for a in sysm.controls(z, prob.params))
        rows.append({"t": t, "dist": float(np.max(np.abs(mu - mu_star))), "residual": float(np.max(np.hypot(v, om))),
                     "max_abs_e": float(np.max(np.abs(e))), "sum_e": float(np.sum(e)), "d": z[3 * n:].tolist()})
    dists = [r["dist"] for r in rows]
    attracting = bool(all(np.isfinite(dists)) and max(dists) <= cfg.attract_dist * d_nom
                      and min(r["max_abs_e"] for r in rows) >= 0.5 * pt.max_abs_e
                      and dists[-1] <= cfg.growth * dists[0] + cfg.perturbation * d_nom)
    if len(rows) >= 2:
        dt = rows[-1]["t"] - rows[-2]["t"]
        rates = ((np.asarray(rows[-1]["d"]) - np.asarray(rows[-2]["d"])) / dt).tolist()
    else:
        rates = []
    return {"attracting": attracting, "horizons": rows, "d_rates_last_window": rates, "rtol": rt,
            "perturbation": cfg.perturbation, "seed": cfg.seed + seed_offset}


# ---- verdicts -----------------------------------------------------------------------------------

CHECKER = "proofs_numeric.stationary"

#: which proof step a mechanism breaks (keys: substrings of StationaryPoint.mechanisms())
FAILED_STEP = {
    "saturation": "boundedness: d_ij is not in the Lyapunov state z and runs to +-inf, so LaSalle does not apply "
                  "to the full state; in the limit K_ij = ds/dd -> 0, so H_ij K_ij -> 0 with e_ij != 0 "
                  "(the step 'H K = 0 only when e = 0' needs K > 0, i.e. bounded d)",
    "singular Hessian": "Case 1/Case 2: H_i G_i^T = 0 with G_i != 0 gives v_i = omega_i = 0 for every heading, "
                        "so Case 2's 'omega_i != 0' is false and the agent rests with e != 0",
    "critical point": "Case 1: dP_i/dX_i = 0 does not imply dP_i/de_ij = 0 -- edge forces can cancel "
                      "(and a potential with explicit mu-dependence, e.g. the log-barrier, has dp/dmu = 0 at e != 0)",
}


def _failed_steps(pt: StationaryPoint, policy_adaptive: bool) -> list[str]:
    out = [text for key, text in FAILED_STEP.items() if any(key in m for m in pt.mechanisms())]
    if not policy_adaptive:
        out.append("no adaptive spacing: the H K term of V' is absent, nothing forces e = 0 (not Theorem 1's setting)")
    return out


def analyse_problem(prob: StationaryProblem, scfg: SearchConfig, acfg: AnalysisConfig, max_points: int = 6) -> dict:
    """Search, then characterise and simulate the (at most ``max_points``) points found."""
    res = search(prob, scfg)
    points = []
    for pt in res.points[:max_points]:
        ch = characterise(prob, pt, acfg)
        at = attraction(prob, pt, acfg)
        at_tight = attraction(prob, pt, acfg, rtol=acfg.tight_rtol, seed_offset=1) if at["attracting"] else None
        points.append({"point": pt.to_dict(), "character": ch, "attraction": at, "attraction_tight": at_tight,
                       # a positive eigenvalue of the true (unicycle) linearisation means unstable, whatever
                       # a finite simulation shows; otherwise both simulations must stay captured
                       "attracting_verified": bool(ch["full_jacobian"]["n_pos"] == 0 and at["attracting"]
                                                   and at_tight and at_tight["attracting"]),
                       "failed_proof_steps": _failed_steps(pt, prob.adaptive)})
    return {"problem": prob.label(), "edges": [list(e) for e in prob.edges], "n_starts": res.n_starts,
            "n_success": res.n_success, "n_accepted": res.n_accepted, "n_points": len(res.points),
            "n_analysed": len(points), "points": points,
            "search_config": asdict(scfg), "analysis_config": asdict(acfg)}


def verdict_from_analysis(an: dict, scfg: SearchConfig) -> Verdict:
    lab = an["problem"]
    params = {k: lab[k] for k in ("field", "potential", "policy", "n", "graph", "lambda")}
    domain = (f"positions uniform in [-{scfg.box}, {scfg.box}]^2, log s uniform in its range, half the starts "
              f"after the reduced flow; seed {scfg.seed}; |e_k| >= {scfg.delta} d_nom")
    tol = {"residual_tol": scfg.residual_tol, "tight_residual_tol": scfg.tight_residual_tol,
           "edge_tol": scfg.edge_tol, **{k: an["analysis_config"][k] for k in ("attract_dist", "rtol", "tight_rtol")}}
    rerun = (f"flexflock stationary --field {lab['field']} --potential {lab['potential']} --policy {lab['policy']} "
             f"--n {lab['n']} --lambda {lab['lambda']!r} --starts {an['n_starts']} --seed {scfg.seed} --json")
    attracting = [p for p in an["points"] if p["attracting_verified"]]
    details = {"n_points": an["n_points"], "n_success": an["n_success"], "n_accepted": an["n_accepted"],
               "characters": [p["character"]["character"] for p in an["points"]],
               "max_abs_e": [p["point"]["max_abs_e"] for p in an["points"]]}
    if attracting:
        best = attracting[0]
        kind, reason = Kind.FALSIFIED, ""
        summary = (f"attracting stationary point with max|e| = {best['point']['max_abs_e']:.4f} "
                   f"({'; '.join(best['point']['mechanisms'])}), re-verified at rtol {an['analysis_config']['tight_rtol']}")
        witness = {"point": best["point"], "character": best["character"], "attraction": best["attraction"],
                   "attraction_tight": best["attraction_tight"], "failed_proof_steps": best["failed_proof_steps"],
                   "rerun": rerun}
    elif an["n_success"] == 0:
        kind, summary, reason, witness = Kind.INCONCLUSIVE, "IPOPT failed at every start", "IPOPT failed everywhere", {}
    elif an["points"]:
        kind, witness = Kind.INCONCLUSIVE, {}
        reason = (f"{an['n_points']} stationary point(s) with e != 0 found, none attracting: the claim is false as "
                  "stated (they lie in {V' = 0}), but only an attracting point counts as a falsification of convergence")
        summary = f"{an['n_points']} non-attracting e != 0 stationary point(s)"
    else:
        kind, reason, witness = Kind.SUPPORTED, "", {}
        summary = f"no stationary point with max|e| >= {scfg.delta} d_nom in {an['n_starts']} starts"
    ev = Evidence("multi-start CasADi+IPOPT stationary search, AD Jacobians, Lyapunov LMI (Clarabel), "
                  "simulation (CVODES)", summary, samples=an["n_starts"], domain=domain, tolerances=tol,
                  witness=witness, reason=reason, details=details)
    return Verdict("invariant_set_only_e0", params, kind, ev, CHECKER)


def _profile_problems(profile: str):
    if profile == "quick":
        ns, extra_radius = (5,), ()
    elif profile == "full":
        ns, extra_radius = (3, 4, 5, 6, 7, 8), (5, 6, 7, 8)
    else:
        raise InvalidArgument(f"unknown profile {profile!r} (known: quick, full)")
    probs = []
    for fld in ("quadratic", "cubic"):
        for pot in ("quadratic", "log_barrier"):
            for n in ns:
                probs.append(make_problem(fld, "asp", pot, n, lam=1.0))
                lam_star = reference_lambda(n)
                if lam_star:
                    probs.append(make_problem(fld, "asp", pot, n, lam=0.5 * lam_star))
                probs.append(make_problem(fld, "fixed", pot, n, lam=1.0))
    rng = np.random.default_rng(20240505)
    for n in extra_radius or ((5,) if profile == "quick" else ()):
        pos = rng.uniform(-2.0, 2.0, (n, 2))
        edges = radius_edges(pos, 2.5)
        if edges:
            probs.append(make_problem("quadratic", "asp", "log_barrier", n, edges, lam=1.0, graph="radius"))
    return probs


STATIONARY_PROFILES = {"quick": {"n_starts": 10, "max_points": 3}, "full": {"n_starts": 60, "max_points": 8}}


def stationary_verdicts(profile: str = "quick") -> list[Verdict]:
    """One "invariant_set_only_e0" verdict per (field, potential, policy, N, lambda, graph) of the profile."""
    if profile not in STATIONARY_PROFILES:
        raise InvalidArgument(f"unknown profile {profile!r} (known: {', '.join(STATIONARY_PROFILES)})")
    prof = STATIONARY_PROFILES[profile]
    scfg, acfg = SearchConfig(n_starts=prof["n_starts"]), AnalysisConfig()
    return [verdict_from_analysis(analyse_problem(pr, scfg, acfg, prof["max_points"]), scfg)
            for pr in _profile_problems(profile)]
