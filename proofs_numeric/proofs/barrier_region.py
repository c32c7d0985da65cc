"""Where the log barrier has spurious critical points: the region of (lambda, r, d_nom), in closed form.

Per edge, p(mu; D*) = (mu - D*)^2 (ln^2((r - mu) mu) + 1)/2 (eq. potential_constr). With mu = r t, D* = r q
(t, q in (0, 1)):

    dp/dmu = e R,   R(t, q) = A(t) + (t - q) B(t),   A = L^2 + 1 > 0,   B = L (1 - 2t) / (t (1 - t)),
    L = ln(r^2 t (1 - t)).

R is affine in q, so its zero set with mu != D* is the curve q(t) = t + A(t)/B(t) (B != 0): **every** spurious
critical point is (t, q(t)) for one t, and e = r (t - q) = -r A/B has the sign of -B. An edge resting at a
spurious critical point has s pinned at a bound with e of the matching sign (e > 0 at the upper bound
D* = d_nom e^lambda, e < 0 at the lower D* = d_nom e^-lambda), so

    (lambda, r, d_nom) admits a spurious resting edge  iff  d_nom e^lambda / r  in  Q+(r)  or  d_nom e^-lambda / r in Q-(r),
    Q+(r) = { q(t) : B(t) < 0 } cap (0, 1),   Q-(r) = { q(t) : B(t) > 0 } cap (0, 1).

B changes sign only at t = 1/2 and at the roots t1 < t2 of r^2 t (1 - t) = 1 (r > 2), so each Q is the image
of q on at most two open t-intervals: each image is an interval (continuity), computed here from q on a fine
grid of each piece (the sampled hull is inside the true image; an extremum between grid points can widen it by
O(h^2)). Each point of the curve is a spurious critical point by construction; the ones the region reports as
representatives are certified with arb by :func:`proofs_numeric.equilibria.root_causes.critical_points`.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from flexflock_base.settings import settings_type
from proofs_numeric.equilibria.root_causes import critical_points

__all__ = ["BarrierRegion", "RegionOptions", "barrier_region", "safe_lambdas", "spurious_sets"]


@settings_type("barrier_region")
@dataclass(frozen=True)
class RegionOptions:
    """Grid of each t-piece (points), the distance kept from the piece's ends (relative), the lambda grid."""

    grid: int = 20001
    end_gap: float = 1e-9
    lam_grid: int = 2001


REGION = RegionOptions()


def _q_of_t(t: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    L = np.log(r * r * t * (1 - t))
    A = L * L + 1
    B = L * (1 - 2 * t) / (t * (1 - t))
    with np.errstate(divide="ignore", invalid="ignore"):
        return t + A / B, B


def _pieces(r: float) -> list[tuple[float, float]]:
    """The t-intervals on which B keeps its sign: split at 1/2 and at the roots of r^2 t (1 - t) = 1."""
    cuts = [0.0, 0.5, 1.0]
    if r > 2.0:
        d = math.sqrt(1 - 4 / r ** 2)
        cuts += [(1 - d) / 2, (1 + d) / 2]
    cuts = sorted(set(cuts))
    return list(itertools.pairwise(cuts))


def spurious_sets(r: float, tol: RegionOptions = REGION) -> dict:
    """Q+(r) and Q-(r) as lists of (q_lo, q_hi) intervals (images of q(t) on the pieces, cut to (0, 1))."""
    out = {"upper": [], "lower": []}
    for a, b in _pieces(r):
        gap = tol.end_gap * (b - a)
        t = np.linspace(a + gap, b - gap, tol.grid)
        q, B = _q_of_t(t, r)
        ok = np.isfinite(q) & (q > 0) & (q < 1)
        if not ok.any():
            continue
        side = "upper" if np.median(B[np.isfinite(B)]) < 0 else "lower"
        # the image of a continuous q on the piece, cut to (0, 1): runs of consecutive admissible samples
        idx = np.flatnonzero(ok)
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        for run in runs:
            out[side].append((float(q[run].min()), float(q[run].max()), float(t[run[0]]), float(t[run[-1]])))
    return out


def _hits(q: float, sets: list) -> bool:
    return any(lo <= q <= hi for lo, hi, *_ in sets)


def safe_lambdas(r: float, d_nom: float, tol: RegionOptions = REGION) -> dict:
    """The admissible lambdas (0, ln(r/d_nom)] split into safe (no spurious resting edge at either bound) and
    unsafe, as intervals on a grid of ``lam_grid`` points."""
    sets = spurious_sets(r, tol)
    lam_max = math.log(r / d_nom)
    lams = np.linspace(lam_max / tol.lam_grid, lam_max, tol.lam_grid)
    unsafe = np.array([_hits(d_nom * math.exp(l) / r, sets["upper"]) or _hits(d_nom * math.exp(-l) / r, sets["lower"])
                       for l in lams])
    return {"r": r, "d_nom": d_nom, "lambda_max": lam_max, "sets": sets,
            "safe_intervals": _intervals(lams, ~unsafe), "unsafe_intervals": _intervals(lams, unsafe),
            "any_safe": bool((~unsafe).any()), "grid": tol.lam_grid}


def _intervals(x: np.ndarray, mask: np.ndarray) -> list:
    out, start = [], None
    for k, m in enumerate(mask):
        if m and start is None:
            start = k
        if (not m or k == len(mask) - 1) and start is not None:
            end = k if m else k - 1
            out.append([float(x[start]), float(x[end])])
            start = None
    return out


@dataclass(frozen=True)
class BarrierRegion:
    """The region on a grid of r, with the paper's (r, d_nom) answered and certified representatives."""

    rows: tuple
    paper: dict
    certified: tuple

    def to_dict(self) -> dict:
        return {"method": "closed-form parametrisation q(t) = t + A/B of every spurious critical point of the "
                          "per-edge log barrier (R affine in q), images on a t-grid per sign piece of B",
                "rows": list(self.rows), "paper": self.paper, "certified_representatives": list(self.certified)}


def barrier_region(r_values=(3.0, 5.0, 10.0, 20.0, 50.0), d_nom: float = 2.0, paper=(10.0, 2.0),
                   tol: RegionOptions = REGION) -> BarrierRegion:
    """Q+-(r) for each r (the region is {(lambda, r, d_nom): d_nom e^lambda / r in Q+(r) or d_nom e^-lambda / r
    in Q-(r)}); the paper's (r, d_nom) split into safe and unsafe lambdas; arb-certified spurious points at the
    paper's unsafe bounds."""
    rows = []
    for r in r_values:
        s = spurious_sets(r, tol)
        rows.append({"r": r, "Q_upper": [[a, b] for a, b, *_ in s["upper"]], "Q_lower": [[a, b] for a, b, *_ in s["lower"]],
                     "safe_for_d_nom": safe_lambdas(r, d_nom, tol)["safe_intervals"]})
    pr, pd = paper
    ans = safe_lambdas(pr, pd, tol)
    cert = []
    for lam in (0.5 * ans["lambda_max"], ans["lambda_max"] * (1 - 1e-9), 1.0):
        for bound, D in (("upper", pd * math.exp(lam)), ("lower", pd * math.exp(-lam))):
            cps = critical_points(D, pr)
            sp_ = [c for c in cps.spurious if (c.e > 0) == (bound == "upper")]
            cert.append({"lambda": lam, "bound": bound, "D_star": D, "n_spurious_sign_matched": len(sp_),
                         "certified": all(c.certified for c in sp_) if sp_ else None,
                         "mu": [[c.lo, c.hi] for c in sp_]})
    return BarrierRegion(tuple(rows), {k: ans[k] for k in ("r", "d_nom", "lambda_max", "safe_intervals",
                                                            "unsafe_intervals", "any_safe", "grid")}, tuple(cert))
