"""Robustness functions of the claims that quantify over initial conditions: negative means violated.

A robustness function maps a simulated run (one or two trajectories of the reference simulator) to a
:class:`Measurement` whose ``robustness`` is a signed margin: ``< 0`` iff the run violates the claim,
its magnitude says by how much (so an optimiser can descend on it). Every claim is a :class:`Claim`
in :data:`CLAIMS`, with the statement it encodes, its search space per profile and its measure.

Finite horizons. A convergence claim measured at t_end cannot tell slow convergence from none, so a
negative robustness there is only a *candidate*; :func:`confirm_nonconvergence` reruns it on
``confirm_factor`` x the horizon and accepts it only if max|e| stays above ``conv_tol`` and does not decay
over [T, 3T] while the worst edge's d drifts at a steady rate (the saturation mechanism: s pinned at a
bound, d' = tanh(e/2) constant). Otherwise the candidate is reported "slow", never a counterexample.

Settling time (``sim_faster_convergence``): for a sampled signal E(t_k) on [0, T] with final value E(T),
T_settle is the first sample time after which |E(t) - E(T)| <= ``settle_band`` d_nom^2 for every later
sample. The band is absolute, on the paper's own yardstick for E (it reports E <= eps^2 d_nom^2): a band
relative to the total change |E(0) - E(T)| would be dominated by the initial transient (E(0) ~ 30-40 in
the Fig. 1 setting, so "2 % of the change" is reached by both laws within t < 0.5 and says nothing about the
tail the paper compares). A witness must keep its sign on a 2x horizon (the final value is then final).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flexflock_ref import Scenario, Trajectory, simulate
from flexflock_ref.graph import all_pairs, gradient_points

from .search_space import SearchSpace, Variant


@dataclass(frozen=True)
class ClaimTolerances:
    """Named thresholds of the robustness functions and of the witness checks.

    Attributes
    ----------
    conv_tol : float
        max|e_ij| below this (units of mu) counts as converged.
    decay_tol : float
        Confirmation: max|e| may shrink by at most this fraction from T to 3T.
    drift_agree : float
        Confirmation: the worst edge's mean d-rate on [T, 2T] and [2T, 3T] agree within this fraction,
        and is at least (1 - drift_agree) tanh(|e_min| / 2) (s saturated, d' = tanh(e/2)).
    confirm_factor : float
        Horizon multiplier of the confirmation run (and of the comparison claim's re-check: 2x).
    settle_band : float
        Settling band, as a fraction of d_nom^2 (E has units of mu^2).
    leave_margin : float
        A located leave counts as a violation by this much at least (its margin is <= 0 by construction).
    tight_factor : float
        Re-verification divides rtol and atol by this.
    """

    conv_tol: float = 0.05
    decay_tol: float = 0.1
    drift_agree: float = 0.1
    confirm_factor: float = 3.0
    settle_band: float = 0.005
    leave_margin: float = 1e-12
    tight_factor: float = 100.0


TOL = ClaimTolerances()


@dataclass(frozen=True)
class Measurement:
    """Robustness of one run: ``robustness < 0`` iff violated; ``values`` the reported numbers.

    ``status`` is the simulator status ("ok", "failed", "stopped"); a failed run is never a witness.
    ``objective`` is what a search minimises (None: the robustness itself); it only guides the search,
    violations are decided on ``robustness``.
    """

    robustness: float
    values: dict = field(default_factory=dict)
    status: str = "ok"
    objective: float | None = None

    @property
    def search_value(self) -> float:
        return self.robustness if self.objective is None else self.objective

    @property
    def violated(self) -> bool:
        return self.status != "failed" and math.isfinite(self.robustness) and self.robustness < 0


# ---- measures (trajectory -> Measurement) -----------------------------------------------------------------

def _final_max_e(tr: Trajectory) -> float:
    last = tr.e[-1]
    return float(np.nanmax(np.abs(last))) if np.any(np.isfinite(last)) else 0.0


def _measure_convergence(tr: Trajectory, sc: Scenario, tol: ClaimTolerances) -> Measurement:
    me = _final_max_e(tr)
    # search guide (not the verdict): discount the error by how much it still decays over [T/2, T] -- a
    # slowly converging run (rejected later as "slow") then looks less attractive than a flat one --
    half = int(np.argmin(np.abs(tr.t - 0.5 * tr.t[-1])))
    row = np.abs(tr.e[half])
    me_half = float(np.nanmax(row)) if np.any(np.isfinite(row)) else 0.0
    ratio = min(1.0, me / me_half) if me_half > 0 else 1.0
    # ... and by how saturated the worst edge's s is (|tanh((d - d_nom)/2)| -> 1 as d runs away)
    last = np.abs(tr.e[-1])
    sat = 1.0
    if np.any(np.isfinite(last)):
        k = int(np.nanargmax(last))
        sat = abs(math.tanh((float(tr.d[-1, k]) - sc.d_nom) / 2.0))
    return Measurement(tol.conv_tol - me, {"final_max_abs_e": me, "max_abs_e_at_half": me_half, "saturation": sat,
                                           "t_end": float(tr.t[-1]), "final_edges": int(tr.active[-1].sum())},
                       tr.status, objective=tol.conv_tol - me * ratio * sat)


def _leave_events(tr: Trajectory) -> list:
    return [ev for ev in tr.events if ev.kind in ("range_reached", "leave")]


def _measure_edges_kept(tr: Trajectory, sc: Scenario, tol: ClaimTolerances) -> Measurement:
    margin = np.where(tr.active, sc.r - tr.mu, np.inf)
    rho = float(np.min(margin)) if margin.size else math.inf
    leaves = _leave_events(tr)
    for ev in leaves:
        rho = min(rho, sc.r - float(ev.values["mu"]), -tol.leave_margin)
    return Measurement(rho, {"min_r_minus_mu": float(np.min(margin)) if margin.size else None,
                             "n_leave_events": len(leaves), "max_mu": float(np.nanmax(tr.max_mu))}, tr.status)


def _measure_connectivity(tr: Trajectory, sc: Scenario, tol: ClaimTolerances) -> Measurement:
    disconnected = tr.lambda2 <= 0
    margin = np.where(tr.active, sc.r - tr.mu, np.inf)
    if disconnected.any():
        # fraction of samples with a disconnected graph: graded, negative
        rho = -float(disconnected.mean()) - tol.leave_margin
    else:
        # connected throughout: the smallest range margin of an active edge (an edge must reach r first)
        rho = float(np.min(margin))
    return Measurement(rho, {"min_lambda2": float(np.min(tr.lambda2)), "disconnected_samples": int(disconnected.sum()),
                             "min_r_minus_mu": float(np.min(margin)), "n_leave_events": len(_leave_events(tr))},
                       tr.status)


def _measure_collision(tr: Trajectory, sc: Scenario, tol: ClaimTolerances) -> Measurement:
    mu_min = float(np.nanmin(np.where(tr.active, tr.mu, np.nan)))
    hits = [ev for ev in tr.events if ev.kind == "collision"]
    # log scale: the margin of interest spans orders of magnitude; < 0 iff min mu < collision_mu
    rho = math.log10(max(mu_min, 1e-300) / sc.collision_mu)
    if hits:
        rho = min(rho, -tol.leave_margin)
    return Measurement(rho, {"min_mu_active": mu_min, "min_physical_distance": float(np.min(tr.min_dist)),
                             "collision_mu": sc.collision_mu, "n_collision_events": len(hits)}, tr.status)


def _inactive_join_margin(tr: Trajectory, sc: Scenario) -> float:
    """Smallest mu - r_join over samples and non-edges (> 0 when no pair ever joined)."""
    pairs = all_pairs(tr.n)
    col = {tuple(e): k for k, e in enumerate(tr.edges.tolist())}
    best = math.inf
    for k in range(len(tr.t)):
        X = gradient_points(sc.field, tr.x[k], tr.y[k])
        mu = np.linalg.norm(X[pairs[:, 1]] - X[pairs[:, 0]], axis=1)
        act = np.array([col.get(tuple(p)) is not None and bool(tr.active[k, col[tuple(p)]]) for p in pairs.tolist()])
        if (~act).any():
            best = min(best, float(np.min(mu[~act])) - sc.r_join)
    return best


def _measure_v_switch(tr: Trajectory, sc: Scenario, tol: ClaimTolerances) -> Measurement:
    sw = [ev for ev in tr.events if ev.kind in ("join", "leave")]
    if sw:
        jumps = [ev.V_after - ev.V_before for ev in sw]
        k = int(np.argmax(jumps))
        return Measurement(-float(jumps[k]), {"largest_V_jump": float(jumps[k]), "at_time": sw[k].time,
                                              "event": sw[k].kind, "pair": list(sw[k].pair),
                                              "V_before": sw[k].V_before, "V_after": sw[k].V_after,
                                              "n_switches": len(sw)}, tr.status)
    m = _inactive_join_margin(tr, sc)
    return Measurement(m if math.isfinite(m) else 1.0, {"n_switches": 0, "closest_join_margin": m}, tr.status)


MEASURES = {"convergence": _measure_convergence, "edges_kept": _measure_edges_kept,
            "connectivity": _measure_connectivity, "collision": _measure_collision, "v_switch": _measure_v_switch}


# ---- settling times (comparison claim) ---------------------------------------------------------------------

def settling_time(t: np.ndarray, E: np.ndarray, width: float) -> float:
    """First time after which |E - E(T)| <= width for all later samples (t, E shape (T,))."""
    E = np.asarray(E, dtype=float)
    final = E[-1]
    outside = np.flatnonzero(np.abs(E - final) > width)
    if outside.size == 0:
        return float(t[0])
    return float(t[min(outside[-1] + 1, len(t) - 1)])


def standard_of(sc: Scenario) -> Scenario:
    """The standard flocking law (fixed D* = d_nom) from the same initial condition."""
    return sc.with_overrides(policy="fixed", d=sc.d_nom, name=sc.name + "_standard")


# ---- evaluation ----------------------------------------------------------------------------------------------

def _tightened(sc: Scenario, tight: bool, horizon: float, tol: ClaimTolerances) -> Scenario:
    kw = {}
    if tight:
        kw.update(rtol=sc.rtol / tol.tight_factor, atol=sc.atol / tol.tight_factor)
    if horizon != 1.0:
        kw.update(t_end=sc.t_end * horizon, samples=round((sc.samples - 1) * horizon) + 1)
    return sc.with_overrides(**kw) if kw else sc


def run_claim(claim: Claim, sc: Scenario, *, tight: bool = False, horizon: float = 1.0,
              tol: ClaimTolerances = TOL) -> Measurement:
    """Simulate ``sc`` (and its standard-law twin for a comparison claim) and measure ``claim``."""
    sc = _tightened(sc, tight, horizon, tol)
    if claim.kind == "comparison":
        flex, std = simulate(sc), simulate(standard_of(sc))
        status = "failed" if "failed" in (flex.status, std.status) else "ok"
        width = tol.settle_band * sc.d_nom ** 2
        t_flex = settling_time(flex.t, flex.E_asp, width)
        t_std = settling_time(std.t, std.E, width)
        return Measurement(t_std - t_flex, {"T_settle_flexible_E_asp": t_flex, "T_settle_standard_E_s": t_std,
                                            "final_E_asp_flexible": float(flex.E_asp[-1]),
                                            "final_E_flexible": float(flex.E[-1]),
                                            "final_E_standard": float(std.E[-1]), "t_end": sc.t_end,
                                            "settle_width": width}, status)
    tr = simulate(sc)
    return MEASURES[claim.measure](tr, sc, tol)


def confirm_nonconvergence(sc: Scenario, *, tight: bool = False, tol: ClaimTolerances = TOL) -> dict:
    """Rerun on ``confirm_factor`` x the horizon: is this non-convergence rather than slow convergence?

    Returns a dict with ``status`` "non_convergent" or "slow" and the numbers it was decided on.
    """
    T = sc.t_end
    long = _tightened(sc, tight, tol.confirm_factor, tol)
    tr = simulate(long)
    if tr.status == "failed":
        return {"status": "slow", "why": f"long run failed: {tr.message}"}
    absd = np.abs(tr.e)
    maxe = np.nanmax(np.where(np.isfinite(absd), absd, -np.inf), axis=1)
    win = tr.t >= T - 1e-9
    k_T = int(np.flatnonzero(win)[0])
    mid = int(np.argmin(np.abs(tr.t - 0.5 * (T + tr.t[-1]))))
    e_T, e_end, e_min = float(maxe[k_T]), float(maxe[-1]), float(np.min(maxe[win]))
    worst = int(np.nanargmax(absd[-1]))
    d = tr.d[:, worst]
    r1 = (d[mid] - d[k_T]) / (tr.t[mid] - tr.t[k_T])
    r2 = (d[-1] - d[mid]) / (tr.t[-1] - tr.t[mid])
    ew = np.abs(tr.e[win, worst])
    expect = math.tanh(float(np.nanmin(ew)) / 2.0)
    out = {"horizon": float(tr.t[-1]), "max_abs_e_at_T": e_T, "max_abs_e_at_end": e_end,
           "min_max_abs_e_on_window": e_min, "worst_edge": tr.edges[worst].tolist(),
           "d_rate_first_half": float(r1), "d_rate_second_half": float(r2), "tanh_e_over_2_min": expect,
           "s_worst_end": float(tr.s[-1, worst])}
    bounded_away = e_min >= tol.conv_tol and e_end >= (1 - tol.decay_tol) * e_T
    steady = (min(abs(r1), abs(r2)) >= (1 - tol.drift_agree) * expect > 0
              and abs(r1 - r2) <= tol.drift_agree * max(abs(r1), abs(r2)))
    out.update(bounded_away=bool(bounded_away), steady_drift=bool(steady))
    out["status"] = "non_convergent" if bounded_away and steady else "slow"
    return out


# ---- the claims ------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Horizon:
    t_end: float
    samples: int


#: simulation horizons per (space family, profile)
HORIZONS = {("static", "quick"): Horizon(60.0, 121), ("static", "full"): Horizon(150.0, 301),
            ("radius", "quick"): Horizon(20.0, 41), ("radius", "full"): Horizon(60.0, 121),
            ("compare", "quick"): Horizon(60.0, 601), ("compare", "full"): Horizon(150.0, 1501)}
R_PAPER, DNOM_PAPER = 10.0, 2.0
LAM_MAX_THM2 = math.log(R_PAPER / DNOM_PAPER)


def _static_space(profile: str) -> SearchSpace:
    h = HORIZONS[("static", profile)]
    variants = tuple(Variant(n, f) for f in ("quadratic", "cubic") for n in (4, 5))
    return SearchSpace("paper_static_asp_quadratic", variants, (0.01, 2.0),
                       (("t_end", h.t_end), ("samples", h.samples), ("d", DNOM_PAPER)),
                       description="complete graph, ASP, quadratic potential, d(0) = d_nom")


def _radius_space(profile: str) -> SearchSpace:
    h = HORIZONS[("radius", profile)]
    variants = (Variant(5, "quadratic", ((-3.0, 3.0), (-3.0, 3.0))),
                Variant(5, "cubic", ((-2.5, 2.5), (-2.2, 2.2))),
                Variant(4, "quadratic", ((-3.0, 3.0), (-3.0, 3.0))))
    return SearchSpace("paper_switching_asp_cubic", variants, (0.01, LAM_MAX_THM2),
                       (("t_end", h.t_end), ("samples", h.samples)), require_connected=True,
                       description=f"radius graph r = {R_PAPER}, log barrier, ASP, d(0) = d_nom, "
                                   "0 < lambda <= ln(r/d_nom)")


def _compare_space(profile: str) -> SearchSpace:
    h = HORIZONS[("compare", profile)]
    return SearchSpace("paper_static_asp_cubic", (Variant(5, "cubic", ((-2.0, 2.0), (0.5, 2.0))),), (1.0, 1.0),
                       (("t_end", h.t_end), ("samples", h.samples)), min_n=5,
                       description="Fig. 1 setting: N = 5 complete, cubic field, lambda = 1, flexible d(0) = 0 "
                                   "vs standard (fixed D* = d_nom), same positions and headings")


@dataclass(frozen=True)
class Claim:
    """A claim quantifying over initial conditions / parameters.

    ``kind``: "safety" (one run), "convergence" (needs confirmation on a longer horizon) or "comparison"
    (two laws from the same initial condition). ``measure`` names an entry of :data:`MEASURES`.
    """

    id: str
    statement: str
    kind: str
    measure: str
    space_family: str

    def space(self, profile: str) -> SearchSpace:
        return SPACES[self.space_family](profile)


SPACES = {"static": _static_space, "radius": _radius_space, "compare": _compare_space}

CLAIMS: dict[str, Claim] = {c.id: c for c in (
    Claim("thm1_convergence", "Theorem 1: static connected graph, ASP, any lambda > 0: every e_ij -> 0",
          "convergence", "convergence", "static"),
    Claim("thm2_connectivity", "Theorem 2: initially connected radius graph, 0 < lambda <= ln(r/d_nom): "
          "the graph stays connected", "safety", "connectivity", "radius"),
    Claim("thm2_edges_never_removed", "Theorem 2 (proof): an edge, once present, is never removed "
          "(r - mu_ij > 0 on every active edge)", "safety", "edges_kept", "radius"),
    Claim("lemma1_collision", "Lemma 1: mu_ij != 0 for connected agents (collision avoidance)",
          "safety", "collision", "radius"),
    Claim("thm2_V_nonincreasing_across", "Theorem 2 (proof): V does not increase across switches",
          "safety", "v_switch", "radius"),
    Claim("thm2_convergence", "Theorem 2: flexible flocking cohesion, e_ij -> 0 on the final graph",
          "convergence", "convergence", "radius"),
    Claim("sim_faster_convergence", "Section 5: the flexible law converges faster than the standard one "
          "(2% settling time of E_asp vs E_s)", "comparison", "settling", "compare"),
)}
