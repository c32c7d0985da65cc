"""Root causes in closed form, next to the numbers: why a step breaks, not only how much.

* :func:`feasibility_cause` -- the feasibility threshold of the complete graph: e = 0 needs every
  mu_ij = d_nom s_ij with s_ij in (e^-lambda, e^lambda), so max mu / min mu < e^(2 lambda); the smallest
  ratio over N planar points is rho_N (square, regular pentagon), hence lambda* = ln(rho_N)/2, and below it
  every state has max|e| >= d_nom (rho e^-lambda - e^lambda)/(1 + rho) > 0.
* :func:`join_cause` -- the potential of a joining edge: in the exact model an edge joins at mu = r where
  c = r - mu = 0 and the log barrier is infinite; with the simulator's join margin it is a closed-form
  finite number, compared with the V jumps the witnesses show.
* :func:`critical_points` -- the critical points in mu of the per-edge log-barrier potential
  p(mu; D*) = (mu - D*)^2/2 (ln^2((r - mu) mu) + 1) on (0, r) for a given D*, enumerated on a grid and each
  certified with arb: opposite signs of dp/dmu at the ends of a small interval and an enclosure of
  d^2p/dmu^2 that excludes 0 on it (a unique simple root). A root with mu != D* lets an edge rest with
  e != 0 while its s sits at a bound, the mechanism of the non-convergent witnesses of Theorem 2.
"""
from __future__ import annotations

import math
import re
import tomllib
from dataclasses import asdict, dataclass

import numpy as np
import sympy as sp

from analysis.potential import POTENTIALS
from proofs_numeric.core.interval import enclose
from proofs_numeric.equilibria.feasibility import REFERENCES, error_lower_bound, reference_lambda

__all__ = ["MECHANISMS", "CriticalPoint", "CriticalPoints", "Mechanism", "MechanismRule", "critical_points",
           "feasibility_cause", "join_cause", "witness_mechanism"]

_MU, _D, _R = sp.symbols("mu D r", positive=True)


@dataclass(frozen=True)
class CriticalPoint:
    """A certified simple root of dp/dmu in [lo, hi]."""

    lo: float
    hi: float
    e: float              #: mu - D* at the midpoint
    certified: bool
    how: str


@dataclass(frozen=True)
class CriticalPoints:
    potential: str
    D: float
    r: float
    points: tuple
    grid: int

    @property
    def spurious(self) -> tuple:
        """The critical points with e != 0 (mu != D*)."""
        return tuple(p for p in self.points if not (p.lo <= self.D <= p.hi))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["n_spurious"] = len(self.spurious)
        return d


def _dp_dmu(potential: str) -> tuple[sp.Expr, sp.Expr]:
    p = POTENTIALS[potential].p(_MU - _D, _MU, _R)
    f = sp.diff(p, _MU)
    return f, sp.diff(f, _MU)


def critical_points(D: float, r: float, potential: str = "log_barrier", grid: int = 4000,
                    width: float = 1e-9) -> CriticalPoints:
    """All simple roots of dp(mu; D)/dmu on (0, r) seen on ``grid`` points, each certified with arb."""
    f, f1 = _dp_dmu(potential)
    fs, f1s = f.subs({_D: D, _R: r}), f1.subs({_D: D, _R: r})
    fn = sp.lambdify(_MU, fs, "numpy")
    eps = r * 1e-9
    mu = np.linspace(eps, r - eps, grid)
    with np.errstate(all="ignore"):
        v = fn(mu)
    pts = []
    for k in np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0):
        a, b = float(mu[k]), float(mu[k + 1])
        fa = float(fn(a))
        while b - a > width:          # float bisection to a small bracket, then the arb certificate
            m = 0.5 * (a + b)
            fm = float(fn(m))
            if np.sign(fm) == np.sign(fa):
                a, fa = m, fm
            else:
                b = m
        lo_v, hi_v = enclose(fs, {_MU: (a, a)}), enclose(fs, {_MU: (b, b)})
        slope = enclose(f1s, {_MU: (a, b)})
        sign_change = (lo_v < 0 and hi_v > 0) or (lo_v > 0 and hi_v < 0)
        simple = bool(slope > 0 or slope < 0)
        pts.append(CriticalPoint(a, b, 0.5 * (a + b) - D, bool(sign_change and simple),
                                 "arb: dp/dmu changes sign on [lo, hi] and d2p/dmu2 excludes 0 there"
                                 if sign_change and simple else "not certified"))
    return CriticalPoints(potential, float(D), float(r), tuple(pts), grid)


def feasibility_cause(n: int, lam: float, d_nom: float) -> dict:
    """lambda* = ln(rho_N)/2 and the rigorous lower bound on max|e| at ``lam``."""
    ref = REFERENCES[n]
    return {"n": n, "rho_N": ref.ratio, "optimum": ref.optimum, "lambda_star": 0.5 * math.log(ref.ratio),
            "lambda": lam, "max_abs_e_lower_bound": error_lower_bound(ref.ratio, lam, d_nom),
            "argument": "e = 0 needs mu_ij = d_nom s_ij, s in (e^-lambda, e^lambda): max mu / min mu < e^(2 lambda); "
                        "min over N planar points of max/min distance is rho_N, so lambda > ln(rho_N)/2; below it "
                        "max|e| >= d_nom (rho e^-lambda - e^lambda)/(1 + rho) > 0 on every state, and d' = tanh(e/2) "
                        "keeps some d_ij drifting: d is unbounded",
            "source": ref.status}


def join_cause(r: float, join_margin: float, d_nom: float, join_d_s: float = 1.0,
               potential: str = "log_barrier") -> dict:
    """Potential of an edge at its join: exact model (mu -> r) and with the join margin (mu = r (1 - margin))."""
    pot = POTENTIALS[potential]
    exact = edge_potential_limit(potential, "r")
    mu_j = r * (1 - join_margin)
    D = d_nom * join_d_s
    e = mu_j - D
    val = float(pot.p(sp.Float(e), sp.Float(mu_j), sp.Float(r)))
    return {"potential": potential, "exact_model_join_value": str(exact),
            "join_mu": mu_j, "D_star_at_join": D, "e_at_join": e, "p_at_join": val,
            "V_jump_predicted": 2 * val,
            "argument": "an edge enters when c = r - mu reaches 0; p = e^2/2 (ln^2(c mu) + 1) with e -> r - D* > 0 "
                        "is infinite there; the simulator joins at mu = r (1 - join_margin), where V (which counts "
                        "the edge in P_i and P_j) jumps by 2 p(join)"}


def edge_potential_limit(potential: str, at: str) -> sp.Expr:
    """lim p(mu - D*, mu) as mu -> r- (``at`` = "r") or mu -> 0+ ("0"), for 0 < D* < r: D* = q r with r = 1
    (scale-free), refined on 0 < q < 1 (sympy alone leaves e.g. oo*sign((1 - q)**2), which is oo there)."""
    q = sp.Symbol("q", positive=True)
    p = POTENTIALS[potential].p(_MU - q, _MU, 1)
    point, side = {"r": (1, "-"), "0": (0, "+")}[at]
    return sp.refine(sp.limit(p, _MU, point, side), sp.Q.lt(q, 1))


def barrier_limits(potential: str = "log_barrier") -> dict:
    """Limits of p(mu - D*, mu) at mu -> r- and mu -> 0+ for 0 < D* < r (D* = q r, r = 1: scale-free)."""
    at_r, at_0 = edge_potential_limit(potential, "r"), edge_potential_limit(potential, "0")
    return {"potential": potential, "limit_mu_to_r": str(at_r), "limit_mu_to_0": str(at_0),
            "at_r": bool(at_r.is_infinite or at_r.has(sp.oo)), "at_0": bool(at_0.is_infinite or at_0.has(sp.oo))}


# ---- which mechanism a witness exhibits (the root cause of the step it is charged to) ---------------------

#: the mechanisms a witness charged to a step can exhibit, in the order they are tested, and what each means
MECHANISMS = {
    "infeasible_lambda": "lambda below the feasibility threshold lambda*_N = ln(rho_N)/2 of the complete graph: "
                         "no state has e = 0, so some d_ij drifts for ever",
    "spurious_critical_point": "the log barrier's spurious critical points: an edge rests with e != 0 at a "
                               "certified root of dp/dmu while s_ij sits at its bound and d_ij drifts",
    "saturation_drift": "s_ij saturated at a bound (D* cannot reach mu) with d_ij drifting at a steady rate",
    "finite_state": "a finite state that violates the step's conclusion",
}


@dataclass(frozen=True)
class Mechanism:
    """The mechanism one witness exhibits, with the numbers that show it."""

    name: str                 #: a key of MECHANISMS
    detail: str

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class MechanismRule:
    """Named tolerances of :func:`witness_mechanism` and the set-up values a witness may not record."""

    e_match_rtol: float = 0.02     #: |e| of the witness within this of a certified spurious root's |e|
    d_nom: float = 2.0             #: the paper's d_nom (Sec. V), when the witness has no scenario
    r: float = 10.0                #: the paper's range r (Sec. V), when neither the witness nor its params say


MECHANISM_RULE = MechanismRule()


def _model(params: dict, witness: dict, rule: MechanismRule) -> dict:
    """lambda, d_nom, r, potential, n and graph of the witness: its scenario TOML when it has one, else params."""
    out = {"lambda": params.get("lambda"), "d_nom": rule.d_nom, "r": None, "potential": params.get("potential"),
           "n": params.get("n"), "graph": str(params.get("graph", ""))}
    m = re.search(r"r=([0-9.]+)", out["graph"])
    if m:
        out["r"] = float(m.group(1))
    toml = witness.get("scenario_toml")
    if isinstance(toml, str) and toml.strip():
        try:
            sc = tomllib.loads(toml)
        except tomllib.TOMLDecodeError:
            sc = {}
        mod, ini = sc.get("model", {}), sc.get("initial", {})
        out.update({k: mod[k] for k in ("lambda", "d_nom", "r", "potential") if k in mod})
        if isinstance(ini.get("x"), list):
            out["n"] = len(ini["x"])
        out["graph"] = str(sc.get("graph", {}).get("kind", out["graph"]))
    if out["r"] is None:
        out["r"] = rule.r
    return out


def _abs_e(witness: dict) -> float | None:
    """The witness's final max|e| (the quantity that stays away from 0), wherever its checker put it."""
    for path in (("values", "final_max_abs_e"), ("confirmation", "max_abs_e_at_end")):
        v = witness.get(path[0])
        if isinstance(v, dict) and isinstance(v.get(path[1]), (int, float)):
            return abs(float(v[path[1]]))
    hz = (witness.get("attraction") or {}).get("horizons") if isinstance(witness.get("attraction"), dict) else None
    if hz and isinstance(hz[-1], dict) and isinstance(hz[-1].get("max_abs_e"), (int, float)):
        return abs(float(hz[-1]["max_abs_e"]))
    for key in ("result", "check"):
        m = re.search(r"final max\|e(?:_ij)?\| = ([0-9.eE+-]+)", str(witness.get(key, "")))
        if m:
            return abs(float(m.group(1)))
    return None


def _saturated(witness: dict, escapes: bool) -> bool:
    conf = witness.get("confirmation") if isinstance(witness.get("confirmation"), dict) else {}
    return escapes or bool(conf.get("steady_drift")) or "drift" in str(witness.get("check", ""))


_ROOTS: dict = {}


def _spurious_roots(D: float, r: float, potential: str) -> tuple:
    key = (round(D, 12), round(r, 12), potential)
    if key not in _ROOTS:
        _ROOTS[key] = tuple(p for p in critical_points(D, r, potential).spurious if p.certified)
    return _ROOTS[key]


def witness_mechanism(params: dict, witness: dict, *, escapes: bool = False,
                      rule: MechanismRule = MECHANISM_RULE) -> Mechanism:
    """Which mechanism of :data:`MECHANISMS` the witness exhibits, checked on the witness's own numbers.

    ``escapes``: the attribution found that the witness runs off to infinity (s_ij at a bound, d_ij drifting).
    """
    m = _model(params, witness, rule)
    lam, n = m["lambda"], m["n"]
    lam_star = reference_lambda(int(n)) if isinstance(n, int) else None
    if lam_star is not None and isinstance(lam, (int, float)) and m["graph"].startswith("complete") \
            and lam < lam_star:
        return Mechanism("infeasible_lambda", f"lambda = {lam:.4g} < lambda*_{n} = {lam_star:.4g} (complete graph)")
    e = _abs_e(witness)
    if m["potential"] == "log_barrier" and isinstance(lam, (int, float)) and e is not None:
        for sign in (1, -1):
            D = float(m["d_nom"]) * math.exp(sign * float(lam))
            for p in _spurious_roots(D, float(m["r"]), "log_barrier"):
                if abs(abs(p.e) - e) <= rule.e_match_rtol * max(e, 1e-12):
                    return Mechanism("spurious_critical_point",
                                     f"max|e| = {e:.4g} at the certified spurious root e = {p.e:.4g}, "
                                     f"mu in [{p.lo:.6g}, {p.hi:.6g}], of dp/dmu with s at its "
                                     f"{'upper' if sign > 0 else 'lower'} bound (D* = {D:.4g}, r = {m['r']:g})")
    if _saturated(witness, escapes):
        return Mechanism("saturation_drift", f"s_ij at a bound with d_ij drifting (max|e| = "
                                             f"{'?' if e is None else f'{e:.4g}'}, lambda = {lam}, potential "
                                             f"{m['potential']})")
    return Mechanism("finite_state", "a finite state violating the step's conclusion")
