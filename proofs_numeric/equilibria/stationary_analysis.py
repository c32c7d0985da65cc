"""Local character (AD Jacobians, Lyapunov LMI) and attraction (CVODES simulation) of a stationary point."""
from __future__ import annotations

from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from analysis.system import build_system
from flexflock_base.settings import Validated, at_least, checked, greater, increasing, interval, settings_type
from proofs_numeric.core.lmi import LMIOptions, lyapunov_certificate
from proofs_numeric.core.odeint import integrate
from proofs_numeric.equilibria.stationary_model import REST, StationaryProblem, compact_dynamics, s_inverse
from proofs_numeric.equilibria.stationary_search import StationaryPoint

__all__ = ["Attraction", "Character", "EigenCounts", "HorizonSample", "StationaryAnalysisOptions",
           "attraction", "characterise"]

@settings_type("stationary_analysis")
@dataclass(frozen=True)
class StationaryAnalysisOptions(Validated):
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
    attract_dist : float
        Attracting when, at every horizon, max_ij |mu_ij - mu*_ij| <= attract_dist * d_nom, max|e| stays
        >= keep_e_fraction x the point's max|e|, and the distance grows by at most ``growth``.
    growth : float
        The last distance may be at most growth x the first plus one perturbation.
    keep_e_fraction : float
    rtol, tight_rtol : float
        CVODES tolerances of the simulation and of its re-verification; atol = atol_ratio x rtol.
    atol_ratio : float
    s_interior_margin : float
        A rest edge's s is clipped this fraction of the s-range inside its bounds before d = s^-1(s).
    """

    zero_tol: float = checked(1e-5, greater(0))
    perturbation: float = checked(0.01, greater(0))
    d_saturated: float = checked(8.0, greater(0))
    horizons: tuple = checked((100.0, 300.0, 600.0), increasing(greater(0)))
    attract_dist: float = checked(0.05, greater(0))
    growth: float = checked(1.5, at_least(1))
    keep_e_fraction: float = checked(0.5, interval(0, 1, closed="lo hi"))
    rtol: float = checked(1e-8, interval(0, 1))
    tight_rtol: float = checked(1e-11, interval(0, 1))
    atol_ratio: float = checked(1e-2, greater(0))
    s_interior_margin: float = checked(1e-9, interval(0, 0.5))
    seed: int = 20240503


@dataclass(frozen=True)
class EigenCounts:
    """Eigenvalue census of a Jacobian: Re > thr, |Re| <= thr, Re < -thr (thr = zero_tol max(1, ||J||))."""

    n_pos: int
    n_zero: int
    n_neg: int
    max_re: float
    eigenvalues_re_sorted: tuple


@dataclass(frozen=True)
class Character:
    """Local character of a stationary point."""

    full_jacobian: EigenCounts
    reduced_jacobian: EigenCounts
    lmi: dict
    character: str
    theta_used: tuple

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class HorizonSample:
    """The perturbed simulation at one horizon."""

    t: float
    dist: float          #: max_ij |mu_ij - mu*_ij|
    residual: float      #: max_i ||(v_i, omega_i)||
    max_abs_e: float
    sum_e: float
    d: tuple


@dataclass(frozen=True)
class Attraction:
    """Simulation of the original closed loop (finite d) from a small perturbation of a point."""

    attracting: bool
    horizons: tuple = ()
    d_rates_last_window: tuple = ()
    rtol: float = float("nan")
    perturbation: float = float("nan")
    seed: int = 0
    error: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


def _eig_counts(J: np.ndarray, zero_tol: float) -> EigenCounts:
    ev = np.linalg.eigvals(J) if J.size else np.zeros(0)
    thr = zero_tol * max(1.0, float(np.linalg.norm(J, 2)) if J.size else 1.0)
    return EigenCounts(int(np.sum(ev.real > thr)), int(np.sum(np.abs(ev.real) <= thr)), int(np.sum(ev.real < -thr)),
                       float(ev.real.max()) if ev.size else float("nan"), tuple(sorted(float(x) for x in ev.real)))


def characterise(prob: StationaryProblem, pt: StationaryPoint, cfg: StationaryAnalysisOptions = StationaryAnalysisOptions()) -> Character:
    """Jacobian eigenvalues (full unicycle and holonomic reduction, CasADi AD) and an LMI certificate.

    Degenerate directions: every agent with H_i G_i^T = 0 has a free heading (zero column in theta) and,
    for the unicycle, a zero lateral direction; translations/rotations of the formation (quadratic field)
    and x-translations (cubic field) are symmetries. The LMI is therefore solved on the stable invariant
    subspace of the *reduced* Jacobian (:func:`proofs_numeric.core.lmi.lyapunov_certificate`).
    """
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
    cert = lyapunov_certificate(Jr, tol=LMIOptions(zero_tol=cfg.zero_tol))
    red = _eig_counts(Jr, cfg.zero_tol)
    if red.n_pos:
        character = "unstable (reduced Jacobian has an eigenvalue with Re > 0)"
    elif cert.certified:
        character = (f"transversally stable: LMI certificate on the {cert.subspace_dim}-dim stable subspace of "
                     f"the reduced Jacobian, {red.n_zero} degenerate direction(s) not certified")
    else:
        character = "undetermined by linearisation"
    return Character(_eig_counts(Jf, cfg.zero_tol), red, cert.summary(), character, tuple(th.tolist()))


def attraction(prob: StationaryProblem, pt: StationaryPoint, cfg: StationaryAnalysisOptions = StationaryAnalysisOptions(), *,
               rtol: float | None = None, seed_offset: int = 0) -> Attraction:
    """Simulate the *original* closed loop (finite d) from a small perturbation of ``pt`` (criteria in
    :class:`StationaryAnalysisOptions`)."""
    sysm = build_system(prob.model, prob.n, prob.edges)
    n, m = prob.n, len(prob.edges)
    d_nom = prob.params[0]
    rng = np.random.default_rng(cfg.seed + seed_offset)
    pos = np.asarray(pt.positions) + cfg.perturbation * d_nom * rng.standard_normal((n, 2))
    th = rng.uniform(-np.pi, np.pi, n)
    if prob.adaptive:
        lo, hi = prob.bounds
        d_of_s = s_inverse(prob.model.policy)
        margin = cfg.s_interior_margin * (hi - lo)
        d = np.array([d_nom + mode * cfg.d_saturated if mode != REST else
                      float(d_of_s(min(max(sv, lo + margin), hi - margin), prob.params))
                      for sv, mode in zip(pt.s, pt.modes)])
    else:
        d = np.full(m, d_nom)
    z0 = np.concatenate([pos[:, 0], pos[:, 1], th, d])
    times = [0.0, *cfg.horizons]
    rt = cfg.rtol if rtol is None else rtol
    try:
        zs = integrate(sysm.rhs, z0, times, rtol=rt, atol=rt * cfg.atol_ratio, p=prob.params)
    except RuntimeError as exc:
        return Attraction(False, error=str(exc))
    mu_star = np.asarray(pt.mu)
    rows = []
    for t, z in zip(cfg.horizons, zs):
        mu, _s, _D, e, _dd = (np.asarray(a).ravel() for a in sysm.edge_metrics(z, prob.params))
        v, om = (np.asarray(a).ravel() for a in sysm.controls(z, prob.params))
        rows.append(HorizonSample(t, float(np.max(np.abs(mu - mu_star))), float(np.max(np.hypot(v, om))),
                                  float(np.max(np.abs(e))), float(np.sum(e)), tuple(z[3 * n:].tolist())))
    dists = [r.dist for r in rows]
    attracting = bool(all(np.isfinite(dists)) and max(dists) <= cfg.attract_dist * d_nom
                      and min(r.max_abs_e for r in rows) >= cfg.keep_e_fraction * pt.max_abs_e
                      and dists[-1] <= cfg.growth * dists[0] + cfg.perturbation * d_nom)
    rates: tuple = ()
    if len(rows) >= 2:
        dt = rows[-1].t - rows[-2].t
        rates = tuple(((np.asarray(rows[-1].d) - np.asarray(rows[-2].d)) / dt).tolist())
    return Attraction(attracting, tuple(rows), rates, rt, cfg.perturbation, cfg.seed + seed_offset)
