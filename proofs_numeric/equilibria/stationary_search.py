"""Multi-start search for stationary points of the compactified closed loop with max|e| >= delta.

Per start, every edge gets a *mode* (rest / at upper bound / at lower bound) -- half the starts take the
mode the reduced flow suggests, half a random one -- and IPOPT minimises sum_i (v_i^2 + omega_i^2) at
theta = 0 subject to the mode's constraints and |e_k| >= delta on one saturated edge k. A point is accepted
only after a float64 re-check of residuals and modes that does not trust IPOPT's flags, then re-solved at
a tighter tolerance.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from analysis.codegen import kernels
from analysis.system import build_system
from flexflock_base.settings import settings_type
from proofs_numeric.core.odeint import integrate
from proofs_numeric.equilibria.stationary_model import (
    HI,
    LO,
    REST,
    StationaryProblem,
    compact_dynamics,
    s_direct_model,
)

__all__ = ["SearchResult", "StationaryPoint", "StationarySearchOptions", "check_point", "search"]

@settings_type("stationary_search")
@dataclass(frozen=True)
class StationarySearchOptions:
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
    recheck_slack : float
        Relative slack of the float64 re-check on the |e| >= delta and mu >= mu_min bounds (IPOPT lands on
        an active bound to rounding), and of the mu < r upper bound of the log barrier.
    flow_rtol, flow_atol : float
        CVODES tolerances of the seeding flow (it only chooses starts).
    g_tol : float
        ||G_i|| below this counts as zero when naming a point's mechanisms.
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
    recheck_slack: float = 1e-9
    flow_rtol: float = 1e-6
    flow_atol: float = 1e-8
    g_tol: float = 1e-6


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
    g_tol: float = 1e-6      #: set from StationarySearchOptions.g_tol by :func:`search`

    @property
    def max_abs_e(self) -> float:
        return float(np.max(np.abs(self.e)))

    def mechanisms(self) -> list[str]:
        g_tol = self.g_tol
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
    config: StationarySearchOptions = field(repr=False)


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
    mu_hi = r * (1 - cfg.recheck_slack) if prob.model.potential.needs_r else np.inf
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


def check_point(prob: StationaryProblem, w: np.ndarray, modes, cfg: StationarySearchOptions, residual_tol: float):
    """Float64 re-check of a candidate (residual, modes, |e| >= delta); None when it fails."""
    _, diag = _search_functions(prob)
    n, m = prob.n, len(prob.edges)
    lo, hi = prob.bounds
    Gn, HGn, v, om, mu, e = (np.asarray(a).ravel() for a in diag(w))
    if not np.all(np.isfinite(np.concatenate([v, om, mu, e]))):
        return None
    res = float(np.max(np.hypot(v, om)))
    s = w[2 * n:]
    ok = res <= residual_tol and np.max(np.abs(e)) >= cfg.delta * prob.params[0] * (1 - cfg.recheck_slack)
    ok = ok and np.all(mu >= cfg.mu_min_rel * prob.params[0] * (1 - cfg.recheck_slack))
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
        zT = integrate(reduced, z0, [0.0, cfg.flow_time], rtol=cfg.flow_rtol, atol=cfg.flow_atol)[-1]
    except RuntimeError:
        return None
    if not np.all(np.isfinite(zT)):
        return None
    return zT[:2 * prob.n], (zT[2 * prob.n:] if prob.adaptive else s0)


def search(prob: StationaryProblem, cfg: StationarySearchOptions = StationarySearchOptions()) -> SearchResult:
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
                                     HGn.tolist(), st, cfg.g_tol)
    pts = tuple(sorted(found.values(), key=lambda p: -p.max_abs_e))
    return SearchResult(prob, pts, cfg.n_starts, n_success, n_accepted, cfg)
