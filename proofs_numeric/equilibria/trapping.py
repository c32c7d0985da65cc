"""Trapping states of the non-convergence witnesses: the asymptotic state, classes by structure, their lambda range.

Per witness trajectory (:func:`asymptotic_state`): the final edges, each edge's mode (+1: e > 0, so d drifts up
and s goes to its upper bound e^lambda; -1: e < 0, s to e^-lambda; 0: |e| below ``rest_tol``, at rest), the
sorted pairwise distance ratios mu_ij / min mu, and the drift rates of d (per edge, on the last third of the
run) and of V. Then (:func:`classify`) each state is polished into the constrained critical point of its modes
(:mod:`proofs_numeric.equilibria.critical`, Newton in X-space at the witness's lambda); states whose critical
points have the same labelled graph (modes as edge labels, up to relabelling the agents) and the same ratios
form one class. Each class gets an arb (Krawczyk) certificate at its representative lambda and the lambda at
which its branch stops existing, compared with the feasibility threshold lambda*_N = ln(rho_N)/2.
"""
from __future__ import annotations

import functools
import hashlib
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from flexflock_base.settings import settings_type
from flexflock_ref.graph import gradient_points
from proofs_numeric.equilibria.critical import (
    HI,
    LO,
    REST,
    TOL,
    CriticalOptions,
    TrapProblem,
    conditions,
    edge_mu,
    family_dimension,
    follow,
    gauge,
    hessian_min_eig,
    krawczyk,
    positions,
    solve,
    vanishing_lambda,
)
from proofs_numeric.equilibria.feasibility import reference_lambda
from proofs_numeric.equilibria.flow import flow_end, linearisation

__all__ = ["AsymptoticState", "TrapClass", "TrappingOptions", "asymptotic_state", "canonical_key", "classify"]


@settings_type("trapping")
@dataclass(frozen=True)
class TrappingOptions:
    """Named thresholds of the extraction and the grouping.

    Attributes
    ----------
    rest_tol : float
        |e_ij| at the end below this (units of mu; the convergence rule's conv_tol) counts as at rest.
    window : float
        Drift rates are fitted on the last ``window`` fraction of the run.
    ratio_decimals : int
        Ratios are compared rounded to this many decimals when grouping.
    match_tol : float
        The polished critical point belongs to the witness when max|mu* - mu(T)| <= match_tol x d_nom.
    mode_rounds : int
        Active-set rounds on the edge modes (an edge with the wrong sign at the critical point goes to rest).
    flow_time, flow_sat : float
        Horizon of the compactified flow that carries a run still on its way to its rest point, and how close
        ln(s)/lambda must be to +-1 there to count as saturated.
    near_vanish : float
        The class is also linearised this far below its lambda_vanish (a bound on lambda_c needs it to attract
        up there).
    """

    rest_tol: float = 1e-3
    window: float = 1.0 / 3.0
    ratio_decimals: int = 4
    match_tol: float = 0.25
    mode_rounds: int = 4
    flow_time: float = 5000.0
    flow_sat: float = 1e-3
    near_vanish: float = 1e-3


TRAP = TrappingOptions()
NAMES = {HI: "upper", LO: "lower", REST: "rest"}


@dataclass(frozen=True)
class AsymptoticState:
    """The end of one witness run.

    Attributes
    ----------
    source : dict
        claim, params, artifact path, checker.
    n, lam, d_nom, r, join_mu : numbers of the scenario
    field, potential, graph : str
    edges : tuple of (i, j)
        Active at the end.
    modes : tuple of int
    X : ndarray, shape (N, 2)
        Gradient points grad J(p_i) at the end.
    mu, e, s_log_frac : ndarray, shape (M,)
        Per final edge: mu, e and ln(s)/lambda (+-1 at the bounds).
    d_rate : ndarray, shape (M,)
        Mean d' on the last window (tanh(e/2) at saturation).
    V_rate, V_end : float
    max_abs_e : float
    """

    source: dict
    n: int
    lam: float
    d_nom: float
    r: float
    join_mu: float | None
    field: str
    potential: str
    graph: str
    edges: tuple
    modes: tuple
    X: np.ndarray
    mu: np.ndarray
    e: np.ndarray
    s_log_frac: np.ndarray
    d_rate: np.ndarray
    V_rate: float
    V_end: float
    max_abs_e: float

    def to_dict(self) -> dict:
        return {**self.source, "n": self.n, "lambda": self.lam, "field": self.field, "potential": self.potential,
                "graph": self.graph, "max_abs_e_end": self.max_abs_e, "V_end": self.V_end,
                "V_rate": self.V_rate, "modes": {NAMES[m]: int(sum(1 for x in self.modes if x == m))
                                                 for m in (HI, LO, REST)},
                "d_rate_saturated": [float(v) for v, m in zip(self.d_rate, self.modes) if m != REST],
                "ln_s_over_lambda_saturated": [float(v) for v, m in zip(self.s_log_frac, self.modes) if m != REST],
                "ratios": _ratios(self.mu)}


def _ratios(mu) -> list:
    mu = np.sort(np.asarray(mu, float))
    return [float(v) for v in mu / mu[0]] if len(mu) else []


def asymptotic_state(traj, params: dict, source: dict, tol: TrappingOptions = TRAP) -> AsymptoticState | None:
    """The asymptotic state of a saved trajectory (``traj``: arrays t, x, y, edges, active, d, mu, s, e, V), or None
    when the run ends converged (max|e| < rest_tol) or has no active edge at the end.

    ``params``: the scenario's scalars (``lambda``/``lam``, ``d_nom``, ``r``, ``join_margin``, ``field``,
    ``potential``, ``graph``) as the artifacts record them.
    """
    t = np.asarray(traj.t, float)
    act = np.asarray(traj.active, bool)[-1]
    if not act.any():
        return None
    e_end = np.asarray(traj.e, float)[-1][act]
    if not np.all(np.isfinite(e_end)) or float(np.max(np.abs(e_end))) < tol.rest_tol:
        return None
    lam = float(params.get("lam", params.get("lambda")))
    d_nom, r = float(params.get("d_nom", 2.0)), float(params.get("r", 10.0))
    graph = str(params.get("graph", "complete"))
    margin = params.get("join_margin")
    join_mu = r * (1 - float(margin)) if (margin is not None and graph == "radius") else None
    edges = tuple(tuple(int(v) for v in p) for p in np.asarray(traj.edges)[act])
    modes = tuple(int(np.sign(v)) if abs(v) >= tol.rest_tol else REST for v in e_end)
    w = t >= t[-1] - tol.window * (t[-1] - t[0])
    d = np.asarray(traj.d, float)[:, act]
    span = t[w][-1] - t[w][0]
    d_rate = (d[w][-1] - d[w][0]) / span if span > 0 else np.zeros(len(edges))
    V = np.asarray(traj.V, float)
    V_rate = float((V[w][-1] - V[w][0]) / span) if span > 0 else 0.0
    # the cached generated field kernel, not a sympy lambdify per call (same values)
    X = gradient_points(str(params.get("field", "quadratic")), np.asarray(traj.x, float)[-1],
                        np.asarray(traj.y, float)[-1])
    s = np.asarray(traj.s, float)[-1][act]
    return AsymptoticState(source, X.shape[0], lam, d_nom, r, join_mu, str(params.get("field", "quadratic")),
                           str(params.get("potential", "quadratic")), graph, edges, modes, X,
                           np.asarray(traj.mu, float)[-1][act], e_end, np.log(s) / lam, d_rate, V_rate,
                           float(V[-1]), float(np.max(np.abs(e_end))))


# ---- structure up to relabelling -------------------------------------------------------------------

def canonical_key(n: int, edges, modes) -> tuple:
    """The labelled graph (label 2: no edge, else the mode) minimised over all relabellings of the agents,
    as the upper triangle read row by row; also returns the permutation that attains it (the first in
    ``itertools.permutations`` order). Remembered per labelled graph: at N = 8 one call is 8! relabellings, and
    the bisection polishes the same few structures again at every lambda."""
    return _canonical_key(int(n), tuple(tuple(int(v) for v in e) for e in edges), tuple(int(m) for m in modes))


@functools.lru_cache(maxsize=4096)
def _canonical_key(n: int, edges: tuple, modes: tuple) -> tuple:
    L = np.full((n, n), 2, dtype=np.int8)
    for (i, j), m in zip(edges, modes):
        L[i, j] = L[j, i] = m
    iu = np.triu_indices(n, 1)
    best, best_p = None, None
    for chunk in _perm_chunks(n):
        tri = L[chunk[:, iu[0]], chunk[:, iu[1]]]      # the relabelled upper triangles, one row per relabelling
        k = np.lexsort(tri.T[::-1])[0]
        cand = tuple(int(v) for v in tri[k])
        if best is None or cand < best:
            best, best_p = cand, tuple(int(v) for v in chunk[k])
    return best, best_p


def _perm_chunks(n: int, size: int = 5040):
    if n <= 8:      # every relabelling at once, built once per n (8!: 40320 x 8)
        yield _all_perms(n)
        return
    it = itertools.permutations(range(n))
    while True:
        block = list(itertools.islice(it, size))
        if not block:
            return
        yield np.array(block, dtype=np.int16)


@functools.lru_cache(maxsize=8)
def _all_perms(n: int) -> np.ndarray:
    out = np.array(list(itertools.permutations(range(n))), dtype=np.int16)
    out.flags.writeable = False
    return out


# ---- classes ----------------------------------------------------------------------------------------

@dataclass
class TrapClass:
    """One class: the problem in the canonical labelling, its critical point, certificate and lambda range."""

    id: str
    problem: TrapProblem
    lam: float
    u: np.ndarray
    states: list = field(default_factory=list)
    match: list = field(default_factory=list)
    certificate: dict = field(default_factory=dict)
    vanish: dict = field(default_factory=dict)
    fields: set = field(default_factory=set)
    family_dim: int = 0
    linear: dict = field(default_factory=dict)

    def mu(self) -> np.ndarray:
        return edge_mu(self.problem, self.u)

    def to_dict(self) -> dict:
        p = self.problem
        mu = self.mu()
        groups = {NAMES[m]: [list(e) for e, mm in zip(p.edges, p.modes) if mm == m] for m in (HI, LO, REST)}
        lam_star = reference_lambda(p.n) if len(p.edges) == p.n * (p.n - 1) // 2 else None
        return {"id": self.id, "description": describe(p, mu, self.vanish, lam_star), "n": p.n,
                "field": sorted(self.fields), "potential": p.potential,
                "graph": "complete" if len(p.edges) == p.n * (p.n - 1) // 2 else "incomplete",
                "active_bounds": groups | {"counts": {k: len(v) for k, v in groups.items()}},
                "ratios": _ratios(mu), "lambda": self.lam, "critical_point_X": _X_of(self.u, p.n),
                "lambda_vanish": self.vanish, "lambda_star": lam_star, "family_dimension": self.family_dim,
                "W_hessian_min_eig": hessian_min_eig(p, self.u, self.lam),
                "linearisation": self.linear,
                "explains": explains(self.vanish, lam_star, isolated=self.family_dim == 0,
                                     strict_min=hessian_min_eig(p, self.u, self.lam) > 0,
                                     attracting=all(x.get("attracting_holonomic") for x in self.linear.values()
                                                    if isinstance(x, dict)),
                                     core=core_closed_form(p, mu),
                                     sigma=float((self.linear.get("at_lambda") or {}).get("max_real_nonzero") or math.inf)),
                "closed_form": core_closed_form(p, mu),
                "witnesses": [dict(s.to_dict(), distance_to_critical_point=m) for s, m in zip(self.states, self.match)],
                "certificate": self.certificate}


def _X_of(u, n) -> list:
    return [[float(a), float(b)] for a, b in positions(u, n)]


def describe(p: TrapProblem, mu: np.ndarray, vanish: dict, lam_star: float | None) -> str:
    """One sentence: which edges sit at which bound, the geometry when recognised, where the class ends."""
    nh, nl = sum(m == HI for m in p.modes), sum(m == LO for m in p.modes)
    nr = len(p.modes) - nh - nl
    shape = _shape(p, mu)
    hi_mu = [v for v, m in zip(mu, p.modes) if m == HI]
    lo_mu = [v for v, m in zip(mu, p.modes) if m == LO]
    order = ("the longest edges at the upper bound, the shortest at the lower"
             if hi_mu and lo_mu and min(hi_mu) > max(lo_mu) else "bounds not ordered by length")
    end = (f"exists for lambda up to {vanish['lambda_vanish_lo']:.6g} ({vanish['reason']})"
           if vanish.get("lambda_vanish_hi") is not None else vanish.get("reason", ""))
    return (f"N = {p.n}, {p.potential} potential: {nh} edge(s) with s at e^lambda (e > 0), {nl} at e^-lambda "
            f"(e < 0), {nr} at rest; {order}; {shape}; critical point of the saturated edges' potential with D* "
            f"frozen at its bounds; {end}")


def _shape(p: TrapProblem, mu: np.ndarray) -> str:
    """Closed-form recognition of the geometries whose classes have one (the square of N = 4, the regular
    pentagon of N = 5); anything else is described by its ratios."""
    r = np.sort(np.asarray(mu) / np.min(mu))
    m = len(p.edges)
    if p.n == 4 and m == 6 and np.allclose(r, [1, 1, 1, 1, math.sqrt(2), math.sqrt(2)], atol=1e-8):
        return ("a square (sides at the lower bound, diagonals at the upper; closed form: side a = (D_hi + sqrt2 "
                "D_lo)/(2 sqrt2), e_diag = (sqrt2 D_lo - D_hi)/2 > 0 iff lambda < ln(sqrt2)/2)")
    if p.n == 4 and m == 6 and np.allclose(r, [1, 1, 1] + [math.sqrt(3)] * 3, atol=1e-8):
        return ("an equilateral triangle with its centre (spokes at the lower bound, sides at the upper; closed form "
                "from the force balance at a vertex e_spoke + sqrt3 e_side = 0: spoke a = (D_lo + sqrt3 D_hi)/4, "
                "e_side = (sqrt3 D_lo - D_hi)/4 > 0 iff lambda < ln(sqrt3)/2 = ln(3)/4)")
    if _collinear_core(p, mu):
        return (COLLINEAR + "; the other agents at rest on every edge (a family: they carry no force)"
                if p.n > 3 else COLLINEAR)
    phi = (1 + math.sqrt(5)) / 2
    if p.n == 5 and m == 10 and np.allclose(r, [1] * 5 + [phi] * 5, atol=1e-8):
        return ("a regular pentagon (sides at the lower bound, diagonals at the upper; closed form from the radial "
                "force balance: e_diag = cos54 (phi D_lo - D_hi)/(cos54 + phi cos18) > 0 iff lambda < ln(phi)/2)")
    return "distance ratios " + ", ".join(f"{v:.4f}" for v in r)


COLLINEAR = ("three collinear agents at spacing a, a (the two short edges at the lower bound, the long one at the "
             "upper); closed form from the force balance at an end agent e_short + e_long = 0: a = (D_lo + D_hi)/3, "
             "e_long = (2 D_lo - D_hi)/3 > 0 iff lambda < ln(2)/2; moved sideways, the middle agent is pushed further "
             "off the line by the compressed short edges (buckling: the linearisation gives its rate)")


def _collinear_core(p: TrapProblem, mu: np.ndarray, atol: float = 1e-6) -> bool:
    """Are the saturated edges exactly a collinear triple (two short at the lower bound, the long one at the upper,
    mu ratios 1 : 1 : 2)?"""
    sat = [k for k, m in enumerate(p.modes) if m != REST]
    if len(sat) != 3 or len({a for k in sat for a in p.edges[k]}) != 3:
        return False
    hi = [k for k in sat if p.modes[k] == HI]
    lo = [k for k in sat if p.modes[k] == LO]
    return (len(hi) == 1 and len(lo) == 2 and abs(mu[lo[0]] - mu[lo[1]]) <= atol * mu[hi[0]]
            and abs(mu[hi[0]] - 2 * mu[lo[0]]) <= atol * mu[hi[0]])


def core_closed_form(p: TrapProblem, mu: np.ndarray) -> dict | None:
    """The closed-form end of the class's saturated core where one is known (the collinear triple), else None.
    The free agents of a family carry no force, so the saturated edges' signs, and the family's end, are the
    core's (as long as the free agents have admissible places: the member followed shows that they do)."""
    if _collinear_core(p, mu):
        return {"core": "collinear triple", "lambda_vanish": 0.5 * math.log(2.0), "expression": "ln(2)/2",
                "derivation": COLLINEAR}
    return None


#: ln(rho)/2 for distance ratios rho of simple planar configurations: a class's lambda_vanish that matches one
#: (within its bracket and a 1e-8 margin for the sign margin) is reported as a numerical match, not a proof
CLOSED_FORM_CANDIDATES = {"ln(sqrt2)/2 (square)": math.sqrt(2), "ln(phi)/2 (regular pentagon)": (1 + math.sqrt(5)) / 2,
                          "ln(sqrt3)/2 (triangle with centre)": math.sqrt(3),
                          "ln(2 cos(pi/9))/2": 2 * math.cos(math.pi / 9), "ln(2)/2": 2.0,
                          "ln(2 sin(72 deg))/2 (pentagon with centre)": 2 * math.sin(math.radians(72))}


def closed_form_match(lo: float, hi: float) -> str | None:
    for name, rho in CLOSED_FORM_CANDIDATES.items():
        v = 0.5 * math.log(rho)
        if lo - 1e-8 <= v <= hi + 1e-8:
            return name
    return None


def explains(vanish: dict, lam_star: float | None, *, isolated: bool = True, strict_min: bool = True,
             attracting: bool = True, core: dict | None = None, sigma: float = math.inf) -> str:
    """What the class's end says about the thresholds (a bound on lambda_c only for an isolated critical point
    that is a strict local minimum of W: a family's continuation follows one member)."""
    lo, hi = vanish.get("lambda_vanish_lo"), vanish.get("lambda_vanish_hi")
    if hi is None:
        return "the class persists over the whole computed lambda range: no threshold in that range removes it"
    if not isolated and core is not None and lo - 1e-8 <= core["lambda_vanish"] <= hi + 1e-8:
        return (f"a family whose saturated core ({core['core']}) ends at {core['expression']} = "
                f"{core['lambda_vanish']:.7g} in closed form, equal to the continuation's [{lo:.6g}, {hi:.6g}]"
                + ("" if attracting else f"; not attracting for the holonomic reduction (unstable rate {sigma:.3g}, "
                   f"e-folding time {1 / sigma:.3g} if positive): runs near it leave, slowly where the rate is small; "
                   "no bound on lambda_c is drawn from the linearisation"))
    if not isolated:
        return (f"a family of critical points (see lambda_vanish.caveat): the member followed ends in [{lo:.6g}, "
                f"{hi:.6g}]; no bound on lambda_c is drawn from it")
    match = closed_form_match(lo, hi)
    tail = f" (numerically equal to {match}; not proved)" if match else ""
    if not (strict_min and attracting):
        return (f"vanishes at lambda in [{lo:.6g}, {hi:.6g}]; not a strict local minimum of W or not attracting for "
                "the holonomic reduction: no bound on lambda_c" + tail)
    return _explains(lo, hi, lam_star) + tail


def _explains(lo: float, hi: float, lam_star: float | None) -> str:
    if lam_star is not None and abs(hi - lam_star) <= 1e-6 * max(1.0, lam_star) + (hi - lo):
        return (f"vanishes at the feasibility threshold lambda*_N = {lam_star:.6g}: this class is the failure mode "
                "that lambda > lambda*_N removes")
    if lam_star is not None and lo > lam_star:
        return (f"survives above lambda*_N = {lam_star:.6g} up to {lo:.6g} and attracts there (linearisation of the "
                f"holonomic reduction at the witness's lambda and {TRAP.near_vanish:g} below the end): an open set of "
                f"starts is trapped, so lambda_c >= {lo - TRAP.near_vanish:.6g} for the holonomic reduction; the "
                "repaired 'lambda > lambda*_N' is too weak")
    return f"vanishes at lambda in [{lo:.6g}, {hi:.6g}]"


def _problem_of(st: AsymptoticState) -> TrapProblem:
    return TrapProblem(st.n, st.edges, st.modes, st.potential, st.d_nom, st.r, st.join_mu)


def _relabel(prob: TrapProblem, perm: tuple, X: np.ndarray):
    """The problem and X in the canonical labelling: new agent k is old agent perm[k]."""
    inv = {old: new for new, old in enumerate(perm)}
    pairs = []
    for (i, j), m in zip(prob.edges, prob.modes):
        a, b = sorted((inv[i], inv[j]))
        pairs.append(((a, b), m))
    pairs.sort()
    return (TrapProblem(prob.n, tuple(e for e, _ in pairs), tuple(m for _, m in pairs), prob.potential, prob.d_nom,
                        prob.r, prob.join_mu), np.asarray(X)[list(perm)])


def _modes_fixed(prob: TrapProblem, u: np.ndarray, lam: float) -> tuple:
    """One active-set step: a saturated edge whose e has the wrong sign goes to rest, a rest edge whose mu left
    (d_nom e^-lambda, d_nom e^lambda) goes to the bound it crossed."""
    lo, hi = prob.d_nom * math.exp(-lam), prob.d_nom * math.exp(lam)
    out = []
    for m, v in zip(prob.modes, edge_mu(prob, u)):
        if (m == HI and v <= hi) or (m == LO and v >= lo):
            out.append(REST)
        elif m == REST and v >= hi:
            out.append(HI)
        elif m == REST and v <= lo:
            out.append(LO)
        else:
            out.append(m)
    return tuple(out)


def _polish(st: AsymptoticState, tol: TrappingOptions, ctol: CriticalOptions):
    """(problem in the canonical labelling, u, key, distance of the run's mu to mu*, rounds) or why not.

    Starts from the run's own modes; when they give no consistent critical point, from the modes and positions
    of the compactified flow's end (:func:`proofs_numeric.equilibria.flow.flow_end`); then active-set steps."""
    got = _polish_from(st, st.modes, st.X, tol, ctol)
    if not isinstance(got, str):
        return got
    modes, X = flow_end(st, tol.flow_time, tol.flow_sat)
    if not any(m != REST for m in modes):
        return got + "; the compactified flow from the run's end converges (every edge at rest)"
    again = _polish_from(st, modes, X, tol, ctol)
    return again if not isinstance(again, str) else f"{got}; from the flow's end: {again}"


def _polish_from(st: AsymptoticState, modes: tuple, X0: np.ndarray, tol: TrappingOptions, ctol: CriticalOptions):
    prob = _problem_of(st)
    for rounds in range(1, tol.mode_rounds + 1):
        if not any(m != REST for m in modes):
            return "every edge goes to rest under the active-set steps: no trapping state with these edges"
        prob = TrapProblem(st.n, st.edges, modes, st.potential, st.d_nom, st.r, st.join_mu)
        key, perm = canonical_key(st.n, st.edges, modes)
        cprob, X = _relabel(prob, perm, X0)
        u = solve(cprob, gauge(X), st.lam, ctol)
        if u is None:
            return "Newton found no critical point with the run's modes"
        ok, why = conditions(cprob, u, st.lam, ctol)
        if ok:
            inv = {old: new for new, old in enumerate(perm)}
            mu_run = {tuple(sorted((inv[i], inv[j]))): v for (i, j), v in zip(st.edges, st.mu)}
            dist = float(np.max(np.abs(edge_mu(cprob, u) - np.array([mu_run[e] for e in cprob.edges]))))
            return cprob, u, key, dist, rounds
        new = _modes_fixed(cprob, u, st.lam)
        if new == cprob.modes:
            return f"the critical point of the run's modes fails: {why}"
        back = {tuple(sorted((perm[a], perm[b]))): m for (a, b), m in zip(cprob.edges, new)}
        modes = tuple(back[e] for e in st.edges)
    return f"no consistent modes after {tol.mode_rounds} active-set rounds"


def _same_branch(peers: list, prob: TrapProblem, u: np.ndarray, lam: float, tol: TrappingOptions,
                 ctol: CriticalOptions):
    """The class among ``peers`` (same labelled graph) whose critical point, carried to ``lam``, has the same
    sorted distances as ``u`` (one branch seen at two lambdas), or None."""
    mine = np.sort(edge_mu(prob, u))
    for c in peers:
        v = follow(c.problem, c.u, c.lam, lam, ctol)
        if v is None:
            continue
        theirs = np.sort(edge_mu(c.problem, v))
        if np.allclose(mine, theirs, atol=10.0 ** -tol.ratio_decimals * prob.d_nom):
            return c
    return None


def classify(states: list, tol: TrappingOptions = TRAP, ctol: CriticalOptions = TOL) -> tuple[list, list]:
    """Group the states into classes; returns (classes, notes on states that did not polish into one)."""
    classes: dict = {}
    notes = []
    for st in states:
        got = _polish(st, tol, ctol)
        if isinstance(got, str):
            notes.append(f"{st.source.get('claim')} ({st.source.get('artifact')}): {got}")
            continue
        prob, u, key, dist, _rounds = got
        if dist > tol.match_tol * st.d_nom:
            notes.append(f"{st.source.get('claim')}: the run ends {dist:.3g} from the critical point of its modes "
                         "(not yet at its trapping state)")
        c = _same_branch(classes.get((st.n, st.potential, key), []), prob, u, st.lam, tol, ctol)
        if c is None:
            peers = classes.setdefault((st.n, st.potential, key), [])
            tag = hashlib.sha256(repr((st.n, st.potential, key, len(peers))).encode()).hexdigest()[:8]
            c = TrapClass(f"trap-N{st.n}-{st.potential}-{tag}", prob, st.lam, u)
            peers.append(c)
        c.states.append(st)
        c.match.append(dist)
        c.fields.add(st.field)
    out = []
    for c in (c for peers in classes.values() for c in peers):
        c.certificate = krawczyk(c.problem, c.u, c.lam, ctol).to_dict()
        c.family_dim = family_dimension(c.problem, c.u, c.lam, ctol)
        c.vanish = vanishing_lambda(c.problem, c.u, c.lam, ctol).to_dict()
        c.linear = {"at_lambda": linearisation(c.problem, c.u, c.lam)}
        lam_near = c.vanish["lambda_vanish_lo"] - tol.near_vanish
        v = follow(c.problem, c.u, c.lam, lam_near, ctol) if lam_near > c.lam else None
        if v is not None:
            c.linear["near_vanish"] = {"lambda": lam_near, **linearisation(c.problem, v, lam_near)}
        if c.family_dim:
            c.vanish["caveat"] = (f"the critical points form a {c.family_dim}-dimensional family here (free agents or "
                                  "rotations on rest or zero-force edges): the continuation follows one member, so "
                                  "this lambda is that member's, not the family's")
        out.append(c)
    return out, notes
