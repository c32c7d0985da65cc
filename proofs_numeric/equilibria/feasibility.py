"""Feasibility of the adaptive spacing policy: the smallest lambda for which e = 0 is reachable.

With s_ij in (e^-lambda, e^lambda), a configuration with every e_ij = 0 exists iff there are positions
whose gradient points X_i = grad J(p_i) have every mu_ij = ||X_j - X_i|| in the *open* interval
(d_nom e^-lambda, d_nom e^lambda). Let

    lambda* = inf { max_ij |ln(mu_ij / d_nom)| : positions }            (closure of the problem)

then e = 0 configurations exist for every lambda > lambda* and for no lambda <= lambda* when the infimum
is attained (strictness: at lambda = lambda* the bounds would have to be met with equality).

Upper bound (computed): multi-start CasADi + IPOPT on ``min t s.t. e^-2t <= mu_ij^2/d_nom^2 <= e^2t``.
Every returned configuration is a *witness*: lambda_w = max |ln(mu_ij/d_nom)| re-evaluated in float64
and in mpmath (50 digits) gives lambda* <= lambda_w. The best found value is an upper bound only.

Lower bound (theorem, not computed): for the complete graph the mu_ij are the pairwise distances of N
distinct planar points X_i, so max mu / min mu >= rho_N, the minimum distance ratio of N planar points,
for *every* field. Hence lambda* >= ln(rho_N)/2. rho_4 = sqrt 2 and rho_5 = golden ratio have an
elementary proof (:data:`LOWER_BOUND_PROOFS`); the values for N = 6, 7, 8 are literature results we do
not re-prove. In the quadratic field (X = -2 p) every planar configuration is reachable, so lambda* equals
ln(rho_N)/2; in the cubic field the gradient image {X_y <= -2} is a half-plane, which contains a translate
of every bounded set, so lambda* is the same there too (checked numerically below).

Quantitative consequence used by the verdicts: if max|e_ij| < eps then mu_min > d_nom e^-lambda - eps and
mu_max < d_nom e^lambda + eps, so rho_N (d_nom e^-lambda - eps) < d_nom e^lambda + eps, i.e. **every**
state satisfies max_ij |e_ij| >= d_nom (rho_N e^-lambda - e^lambda) / (1 + rho_N), positive for
lambda < ln(rho_N)/2.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import casadi as ca
import mpmath
import numpy as np
import sympy as sp

from analysis.codegen import kernels
from analysis.model import Model, build_model
from analysis.system import complete_edges, normalise_edges
from flexflock_base.errors import InvalidArgument
from flexflock_base.settings import settings_type
from proofs_numeric.core.profiles import RunProfile
from proofs_numeric.core.verdict import Evidence, Kind, Verdict

CHECKER = "proofs_numeric.equilibria.feasibility"


@dataclass(frozen=True)
class Reference:
    """Known minimum ratio rho_N = min (max distance / min distance) over N distinct planar points."""

    n: int
    ratio: float
    optimum: str      #: an optimal configuration
    status: str       #: "elementary theorem (proof in LOWER_BOUND_PROOFS)" or "literature result"


_PHI = (1 + math.sqrt(5)) / 2
#: the reference problem library (answers known from discrete geometry)
REFERENCES: dict[int, Reference] = {
    2: Reference(2, 1.0, "two points", "trivial"),
    3: Reference(3, 1.0, "equilateral triangle", "trivial"),
    4: Reference(4, math.sqrt(2), "square", "elementary theorem (proof in LOWER_BOUND_PROOFS)"),
    5: Reference(5, _PHI, "regular pentagon", "elementary theorem (proof in LOWER_BOUND_PROOFS)"),
    6: Reference(6, 2 * math.sin(math.radians(72)), "regular pentagon + centre",
                 "literature result (Bateman-Erdos 1951 era; not re-proved here)"),
    7: Reference(7, 2.0, "regular hexagon + centre", "literature result (Bateman-Erdos 1951; not re-proved here)"),
    8: Reference(8, 1 / (2 * math.sin(math.pi / 14)), "regular heptagon + centre",
                 "literature result (Bezdek-Fodor 1999; not re-proved here)"),
}

#: elementary proofs of the two lower bounds the FALSIFIED verdict rests on
LOWER_BOUND_PROOFS = {
    4: ("Among 4 distinct planar points some three a, b, c have angle(abc) >= 90 deg: if the convex hull is a "
        "quadrilateral its angles sum to 360 deg; if one point lies in the triangle of the others (or on a "
        "side) the three angles at it sum to 360 deg, so one is >= 120 deg; collinear triples give 180 deg. "
        "With |ba|, |bc| >= m and cos(abc) <= 0, |ac|^2 = |ba|^2 + |bc|^2 - 2|ba||bc|cos >= 2 m^2 (1 - cos 90) "
        "= 2 m^2, so max/min >= sqrt 2 (equality: the square)."),
    5: ("Among 5 distinct planar points some angle is >= 108 deg: a convex pentagon hull has angle sum 540 deg; "
        "otherwise a point lies in a triangle of three others (hull = quadrilateral: split by a diagonal; "
        "hull = triangle: directly) and sees it under angles summing to 360 deg, one >= 120 deg; collinear "
        "triples give 180 deg. With both sides >= m and cos(angle) <= cos 108 deg < 0, the opposite side is "
        ">= m sqrt(2 - 2 cos 108 deg) = 2 m sin 54 deg = m (1 + sqrt 5)/2, so max/min >= golden ratio."),
}


def reference_lambda(n: int) -> float | None:
    """ln(rho_N)/2 for the complete graph in the quadratic field (None when N has no reference)."""
    ref = REFERENCES.get(n)
    return None if ref is None else 0.5 * math.log(ref.ratio)


def error_lower_bound(ratio: float, lam: float, d_nom: float) -> float:
    """Every state of the complete graph has max|e_ij| >= d_nom (rho e^-lam - e^lam)/(1 + rho) (module doc)."""
    return d_nom * (ratio * math.exp(-lam) - math.exp(lam)) / (1 + ratio)


@settings_type("feasibility")
@dataclass(frozen=True)
class FeasibilityOptions:
    """Multi-start settings and re-check tolerances.

    Attributes
    ----------
    n_starts, seed : int
        Starts are drawn from ``numpy.random.default_rng(seed)``.
    d_nom : float
    box : float
        Start positions uniform in [-box, box]^2.
    ipopt_tol : float
    max_iter : int
    recheck_rtol : float
        A witness passes when every re-evaluated mu lies in [d e^-t (1 - rtol), d e^t (1 + rtol)] for IPOPT's t,
        in float64 and in mpmath.
    mp_dps : int
    match_rtol : float
        |best - reference| <= match_rtol * max(1, reference) counts as "reached the known optimum".
    """

    n_starts: int = 40
    seed: int = 20240501
    d_nom: float = 2.0
    box: float = 1.5
    ipopt_tol: float = 1e-12
    max_iter: int = 600
    recheck_rtol: float = 1e-7
    mp_dps: int = 50
    match_rtol: float = 1e-5


@dataclass(frozen=True)
class FeasibilityResult:
    """Outcome of :func:`min_lambda`.

    Attributes
    ----------
    lam_best : float
        Smallest witness value lambda_w (mpmath re-evaluation) over the accepted starts: lambda* <= lam_best.
    positions : list of [x, y], shape (N, 2)
        The best witness.
    mu : list of float, shape (M,)
        Its mu_ij (float64), edge order as ``edges``.
    """

    field: str
    n: int
    edges: tuple
    d_nom: float
    n_starts: int
    n_success: int          #: IPOPT reported success
    n_accepted: int         #: witnesses that passed the float64 + mpmath re-check
    lam_best: float
    lam_best_float64: float
    positions: list
    mu: list
    start_values: list = field(repr=False)   #: lambda_w per accepted start (sorted)
    seed: int = 0

    def to_dict(self) -> dict:
        return asdict(self)


def _nlp(model: Model, n: int, edges: tuple, d_nom: float):
    k = kernels(model)
    w = ca.SX.sym("w", 2 * n + 1)
    xs, ys, t = w[:n], w[n:2 * n], w[2 * n]
    X = [k.field(xs[i], ys[i])[0] for i in range(n)]
    mu2 = ca.vertcat(*[ca.sumsqr(X[j] - X[i]) for i, j in edges]) / d_nom**2
    g = ca.vertcat(mu2 - ca.exp(-2 * t), ca.exp(2 * t) - mu2)
    mu_fn = ca.Function("mu", [w], [ca.sqrt(mu2) * d_nom])
    return {"x": w, "f": t, "g": g}, mu_fn


def _mp_mu(model: Model, positions: np.ndarray, edges, dps: int):
    gx, gy = model.field.grad
    xs, ys = model.field.symbols
    f = sp.lambdify((xs, ys), (gx, gy), modules="mpmath")
    with mpmath.workdps(dps):
        X = [tuple(mpmath.mpf(v) for v in f(mpmath.mpf(float(px)), mpmath.mpf(float(py)))) for px, py in positions]
        return [mpmath.sqrt((X[j][0] - X[i][0]) ** 2 + (X[j][1] - X[i][1]) ** 2) for i, j in edges]


def min_lambda(field_name: str = "quadratic", n: int = 5, edges=None, *, config: FeasibilityOptions = FeasibilityOptions()
               ) -> FeasibilityResult:
    """Multi-start upper bound on lambda* for ``n`` agents on ``edges`` (default complete) in a field.

    Returns
    -------
    FeasibilityResult
        ``lam_best`` is an upper bound on lambda* (never a lower bound).
    """
    if n < 2:
        raise InvalidArgument("feasibility needs at least two agents")
    edges = complete_edges(n) if edges is None else normalise_edges(n, edges)
    if not edges:
        raise InvalidArgument("graph has no edge")
    model = build_model(field_name, "asp", "quadratic")
    nlp, mu_fn = _nlp(model, n, edges, config.d_nom)
    solver = ca.nlpsol("S", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False,
                                           "ipopt.tol": config.ipopt_tol, "ipopt.max_iter": config.max_iter,
                                           "ipopt.sb": "yes"})
    rng = np.random.default_rng(config.seed)
    lbw = [-np.inf] * (2 * n) + [0.0]
    best = None
    values, n_success = [], 0
    for _ in range(config.n_starts):
        pos0 = rng.uniform(-config.box, config.box, size=(2, n))
        w0 = np.concatenate([pos0[0], pos0[1], [0.0]])
        mu0 = np.asarray(mu_fn(w0)).ravel()
        if np.any(mu0 <= 0):
            continue
        w0[-1] = float(np.max(np.abs(np.log(mu0 / config.d_nom)))) + 1e-3  # a feasible start
        sol = solver(x0=w0, lbx=lbw, ubx=np.inf, lbg=0.0, ubg=np.inf)
        n_success += bool(solver.stats()["success"])
        w = np.asarray(sol["x"]).ravel()
        rec = _recheck(model, w, n, edges, config, mu_fn)
        if rec is None:
            continue
        lam_mp, lam64, mu = rec
        values.append(lam_mp)
        if best is None or lam_mp < best[0]:
            best = (lam_mp, lam64, np.column_stack([w[:n], w[n:2 * n]]), mu)
    if best is None:
        return FeasibilityResult(field_name, n, edges, config.d_nom, config.n_starts, n_success, 0, math.inf,
                                 math.inf, [], [], [], config.seed)
    return FeasibilityResult(field_name, n, edges, config.d_nom, config.n_starts, n_success, len(values),
                             best[0], best[1], best[2].tolist(), best[3].tolist(), sorted(values), config.seed)


def _recheck(model, w, n, edges, config, mu_fn):
    """Witness value (mpmath, float64) and mu, or None when the re-check fails."""
    t = float(w[-1])
    pos = np.column_stack([w[:n], w[n:2 * n]])
    mu64 = np.asarray(mu_fn(w)).ravel()
    lo, hi = config.d_nom * math.exp(-t) * (1 - config.recheck_rtol), config.d_nom * math.exp(t) * (1 + config.recheck_rtol)
    if not (np.all(np.isfinite(mu64)) and np.all(mu64 >= lo) and np.all(mu64 <= hi)):
        return None
    mu_mp = _mp_mu(model, pos, edges, config.mp_dps)
    with mpmath.workdps(config.mp_dps):
        if not all(mpmath.mpf(lo) <= m <= mpmath.mpf(hi) for m in mu_mp):
            return None
        lam_mp = max(abs(mpmath.log(m / config.d_nom)) for m in mu_mp)
    lam64 = float(np.max(np.abs(np.log(mu64 / config.d_nom))))
    return float(lam_mp), lam64, mu64


# ---- verdicts -----------------------------------------------------------------------------------

def threshold_verdict(res: FeasibilityResult, config: FeasibilityOptions) -> Verdict:
    """"feasibility_threshold": the multi-start's best witness and its distance to the reference value."""
    ref = reference_lambda(res.n) if len(res.edges) == res.n * (res.n - 1) // 2 else None
    params = {"field": res.field, "graph": "complete", "n": res.n, "d_nom": res.d_nom}
    details = {"lam_best": res.lam_best, "lam_best_float64": res.lam_best_float64, "reference": ref,
               "n_success": res.n_success, "n_accepted": res.n_accepted, "witness_positions": res.positions,
               "witness_mu": res.mu, "start_values": res.start_values[:10]}
    tol = {"recheck_rtol": config.recheck_rtol, "match_rtol": config.match_rtol, "ipopt_tol": config.ipopt_tol}
    domain = f"start positions uniform in [-{config.box}, {config.box}]^2, seed {config.seed}"
    if res.n_accepted == 0:
        kind, summary, reason = Kind.INCONCLUSIVE, "no start produced a re-checked witness", "IPOPT failed at every start"
    elif ref is not None and res.lam_best < ref - config.match_rtol * max(1.0, ref):
        kind, summary = Kind.INCONCLUSIVE, f"witness {res.lam_best:.9f} below the theorem's bound {ref:.9f}"
        reason = "witness contradicts the reference lower bound: a bug in the model or the re-check"
    elif ref is not None and res.lam_best > ref + config.match_rtol * max(1.0, ref):
        kind, summary = Kind.INCONCLUSIVE, f"best {res.lam_best:.9f} > reference {ref:.9f}: optimum not reached"
        reason = "multi-start did not reach the known optimum (upper bound only)"
    else:
        kind, reason = Kind.SUPPORTED, ""
        summary = (f"lambda* <= {res.lam_best:.9f} (upper bound, best of {res.n_accepted} re-checked witnesses"
                   + (f"; reference ln(rho_{res.n})/2 = {ref:.9f}" if ref is not None else "") + ")")
    ev = Evidence("multi-start CasADi+IPOPT, witnesses re-checked in float64 and mpmath", summary,
                  samples=res.n_starts, domain=domain, tolerances=tol, reason=reason, details=details)
    return Verdict("feasibility_threshold", params, kind, ev, CHECKER)


def feasibility_verdicts(profile: RunProfile) -> list[Verdict]:
    """Verdicts "feasibility_threshold" (per field, N) and "thm1_lambda_any_positive" (per field, N)."""
    prof = profile.feasibility
    config = FeasibilityOptions(n_starts=prof.n_starts)
    out, results = [], {}
    for fld in prof.fields:
        for n in prof.ns:
            res = min_lambda(fld, n, config=config)
            results[(fld, n)] = res
            out.append(threshold_verdict(res, config))
    for fld, n in prof.drift:
        out.append(drift_verdict(fld, n, results.get((fld, n)), config))
    if 3 in prof.ns:
        for fld in prof.fields:
            out.append(_n3_verdict(results[(fld, 3)], config))
    return out


def _n3_verdict(res: FeasibilityResult, config: FeasibilityOptions) -> Verdict:
    """N = 3: lambda* = 0 is attained (equilateral triangle), so every lambda > 0 admits e = 0."""
    ok = res.n_accepted > 0 and res.lam_best <= config.match_rtol
    ev = Evidence("multi-start CasADi+IPOPT witness", f"witness with max|ln(mu/d_nom)| = {res.lam_best:.2e}: "
                  "every lambda > that admits an e = 0 configuration" if ok else "no zero-lambda witness found",
                  samples=res.n_starts, domain="complete graph, N = 3",
                  details={"witness_positions": res.positions, "witness_mu": res.mu},
                  reason="" if ok else "multi-start did not find lambda = 0")
    return Verdict("thm1_lambda_any_positive", {"field": res.field, "graph": "complete", "n": 3},
                   Kind.SUPPORTED if ok else Kind.INCONCLUSIVE, ev, CHECKER)


# ---- below the threshold: the drift mechanism -----------------------------------------------------

@settings_type("feasibility_drift")
@dataclass(frozen=True)
class FeasibilityDriftOptions:
    """Simulation below lambda*: lambda = fraction * ln(rho_N)/2, random start, CVODES.

    Attributes
    ----------
    horizons : tuple of float
        States are compared at these times; the d-rates are taken on the last two windows.
    rate_floor : float
        "Steady drift": on both windows every edge's |d rate| >= rate_floor with the same sign.
    """

    fraction: float = 0.5
    k_f: float = 1.0
    r: float = 10.0
    horizons: tuple = (100.0, 200.0, 300.0, 400.0)
    rtol: float = 1e-10
    rate_floor: float = 0.01
    seed: int = 20240504
    box: float = 1.5


def drift_simulation(field_name: str, n: int, d_nom: float = 2.0, cfg: FeasibilityDriftOptions = FeasibilityDriftOptions()) -> dict:
    """Complete graph, ASP, quadratic potential at lambda = fraction * lambda*: does e stay away from 0?"""
    from analysis.system import build_system
    from proofs_numeric.core.odeint import integrate
    lam = cfg.fraction * reference_lambda(n)
    model = build_model(field_name, "asp", "quadratic")
    sysm = build_system(model, n)
    rng = np.random.default_rng(cfg.seed)
    pos = rng.uniform(-cfg.box, cfg.box, (2, n))
    th = rng.uniform(-np.pi, np.pi, n)
    z0 = np.concatenate([pos[0], pos[1], th, np.full(len(sysm.edges), d_nom)])  # d(t0) = d_nom (eq. d_dot)
    p = (d_nom, lam, cfg.k_f, cfg.r)
    zs = integrate(sysm.rhs, z0, [0.0, *cfg.horizons], rtol=cfg.rtol, atol=cfg.rtol * 1e-2, p=p)
    rows = []
    for t, z in zip(cfg.horizons, zs):
        _mu, s, _D, e, _dd = (np.asarray(a).ravel() for a in sysm.edge_metrics(z, p))
        rows.append({"t": t, "max_abs_e": float(np.max(np.abs(e))), "sum_e": float(np.sum(e)),
                     "d": z[3 * n:].tolist(), "s": s.tolist()})
    d = np.array([r["d"] for r in rows])
    t = np.array(cfg.horizons)
    rates = np.diff(d, axis=0) / np.diff(t)[:, None]
    lb = error_lower_bound(REFERENCES[n].ratio, lam, d_nom)
    w1, w2 = rates[-2], rates[-1]
    steady = bool(np.all(np.abs(w1) >= cfg.rate_floor) and np.all(np.abs(w2) >= cfg.rate_floor)
                  and np.all(np.sign(w1) == np.sign(w2)))
    return {"field": field_name, "n": n, "lambda": lam, "lambda_star_reference": reference_lambda(n),
            "params": list(p), "seed": cfg.seed, "rows": rows, "rates_last_two_windows": [w1.tolist(), w2.tolist()],
            "steady_drift": steady, "error_lower_bound": lb,
            "max_abs_e_min_over_horizons": min(r["max_abs_e"] for r in rows),
            "s_bounds": [math.exp(-lam), math.exp(lam)]}


def drift_verdict(field_name: str, n: int, res: FeasibilityResult | None, config: FeasibilityOptions,
                  cfg: FeasibilityDriftOptions = FeasibilityDriftOptions()) -> Verdict:
    """"thm1_lambda_any_positive" for the complete graph: FALSIFIED needs (i) the lower bound as a theorem
    with an elementary proof (N = 4, 5 only), (ii) the multi-start agreeing with it, (iii) a simulation at
    lambda = fraction * lambda* whose max|e| respects the bound and whose d drift steadily."""
    params = {"field": field_name, "graph": "complete", "n": n, "d_nom": config.d_nom}
    sim = drift_simulation(field_name, n, config.d_nom, cfg)
    params["lambda"] = sim["lambda"]
    ref = reference_lambda(n)
    proof = LOWER_BOUND_PROOFS.get(n)
    upper_ok = res is not None and res.n_accepted > 0 and abs(res.lam_best - ref) <= config.match_rtol * max(1.0, ref)
    sim_ok = sim["steady_drift"] and sim["max_abs_e_min_over_horizons"] >= sim["error_lower_bound"] > 0
    witness = {"simulation": sim, "lower_bound_theorem": proof or REFERENCES[n].status,
               "multistart_upper_bound": None if res is None else res.lam_best,
               "rerun": f"flexflock feasibility --graph complete --n {n} --field {field_name} --simulate --json"}
    parts = ("lower bound lambda* >= ln(rho_N)/2: theorem (proof given, not computed); upper bound: computed "
             "witness; non-convergence below it: rigorous from the bound (every state has max|e| >= "
             f"{sim['error_lower_bound']:.4f}), illustrated by the simulation (computed)")
    if proof is not None and upper_ok and sim_ok:
        kind, reason = Kind.FALSIFIED, ""
        summary = (f"N={n}: no e = 0 configuration for lambda <= {ref:.6f}; at lambda = {sim['lambda']:.6f} "
                   f"max|e| >= {sim['max_abs_e_min_over_horizons']:.4f} (bound {sim['error_lower_bound']:.4f}), "
                   f"sum e = {sim['rows'][-1]['sum_e']:.4f}, d drifting at |rate| >= "
                   f"{min(min(map(abs, w)) for w in sim['rates_last_two_windows']):.3f}")
    else:
        kind = Kind.INCONCLUSIVE
        reason = ("lower bound is a literature result not re-proved here" if proof is None else
                  "multi-start did not reproduce the theorem's value" if not upper_ok else
                  "simulation did not show the steady drift or violated the bound")
        summary = f"N={n}: {reason}"
    ev = Evidence("geometry theorem + multi-start IPOPT + simulation (CVODES)", summary, samples=1,
                  domain=f"random start in [-{cfg.box}, {cfg.box}]^2, seed {cfg.seed}, d(t0) = d_nom",
                  tolerances={"rtol": cfg.rtol, "rate_floor": cfg.rate_floor, "match_rtol": config.match_rtol},
                  witness=witness if kind is Kind.FALSIFIED else {}, reason=reason,
                  details={"what_is_theorem_vs_computed": parts, **({} if kind is Kind.FALSIFIED else witness)})
    return Verdict("thm1_lambda_any_positive", params, kind, ev, CHECKER)
