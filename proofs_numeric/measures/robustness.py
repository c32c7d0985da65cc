"""Robustness functions of the claims that quantify over initial conditions: negative means violated.

A robustness function maps a simulated run (one or two trajectories of the reference simulator) to a
:class:`Measurement` whose ``robustness`` is a signed margin: ``< 0`` iff the run violates the claim,
its magnitude says by how much (so an optimiser can descend on it). Which claims have one, and their
search spaces, is registered in :mod:`proofs_numeric.model.claims` (``Claim.search``).

Finite horizons. A convergence claim measured at t_end cannot tell slow convergence from none, so a
negative robustness there is only a *candidate*; :func:`confirm_nonconvergence` reruns it on
``confirm_factor`` x the horizon and applies the drift rule of :mod:`proofs_numeric.core.rules` on [T, 3T].
Otherwise the candidate is reported "slow", never a counterexample.

Settling time (``sim_faster_convergence``): the band is absolute, ``SETTLING.band_dnom2`` x d_nom^2, on
the paper's own yardstick for E (it reports E <= eps^2 d_nom^2): a band relative to the total change
|E(0) - E(T)| is dominated by the initial transient (E(0) ~ 30-40 in the Fig. 1 setting). That is one
reading of "converges faster"; :mod:`proofs_numeric.assessment.readings` evaluates both. A witness must keep its sign
on a 2x horizon (the final value is then final).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from analysis.potential import POTENTIALS
from analysis.spacing import POLICIES
from flexflock_ref import Scenario, Trajectory, simulate
from flexflock_ref.graph import all_pairs, gradient_points
from proofs_numeric.core.rules import (
    RULES,
    Rules,
    assess_drift,
    final_max_abs_e,
    max_abs_e_series,
    settling_time,
)
from proofs_numeric.measures.invariants import TRACE_TOL
from proofs_numeric.model.claims import Claim

__all__ = ["MEASURES", "Measurement", "confirm_dichotomy", "confirm_nonconvergence", "join_jump", "run_claim", "settling_time",
           "standard_of", "tightened"]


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

def _measure_convergence(tr: Trajectory, sc: Scenario, rules: Rules) -> Measurement:
    conv_tol = rules.convergence.conv_tol
    series = max_abs_e_series(tr)
    me = final_max_abs_e(tr)
    # search guide (not the verdict): discount the error by how much it still decays over [T/2, T] -- a
    # slowly converging run (rejected later as "slow") then looks less attractive than a flat one --
    half = int(np.argmin(np.abs(tr.t - 0.5 * tr.t[-1])))
    me_half = float(series[half])
    ratio = min(1.0, me / me_half) if me_half > 0 else 1.0
    # ... and by how saturated the worst edge's s is (|tanh((d - d_nom)/2)| -> 1 as d runs away)
    last = np.where(tr.active[-1] & np.isfinite(tr.e[-1]), np.abs(tr.e[-1]), -np.inf)
    sat = 1.0
    if np.isfinite(last).any():
        k = int(np.argmax(last))
        sat = abs(math.tanh((float(tr.d[-1, k]) - sc.d_nom) / 2.0))
    return Measurement(conv_tol - me, {"final_max_abs_e": me, "max_abs_e_at_half": me_half, "saturation": sat,
                                       "t_end": float(tr.t[-1]), "final_edges": int(tr.active[-1].sum())},
                       tr.status, objective=conv_tol - me * ratio * sat)


def _leave_events(tr: Trajectory) -> list:
    return [ev for ev in tr.events if ev.kind in ("range_reached", "leave")]


def _measure_edges_kept(tr: Trajectory, sc: Scenario, rules: Rules) -> Measurement:
    margin = np.where(tr.active, sc.r - tr.mu, np.inf)
    rho = float(np.min(margin)) if margin.size else math.inf
    leaves = _leave_events(tr)
    for ev in leaves:
        rho = min(rho, sc.r - float(ev.values["mu"]), -rules.replay.leave_margin)
    return Measurement(rho, {"min_r_minus_mu": float(np.min(margin)) if margin.size else None,
                             "n_leave_events": len(leaves), "max_mu": float(np.nanmax(tr.max_mu))}, tr.status)


def _measure_connectivity(tr: Trajectory, sc: Scenario, rules: Rules) -> Measurement:
    disconnected = tr.lambda2 <= 0
    margin = np.where(tr.active, sc.r - tr.mu, np.inf)
    if disconnected.any():
        # fraction of samples with a disconnected graph: graded, negative
        rho = -float(disconnected.mean()) - rules.replay.leave_margin
    else:
        # connected throughout: the smallest range margin of an active edge (an edge must reach r first)
        rho = float(np.min(margin))
    return Measurement(rho, {"min_lambda2": float(np.min(tr.lambda2)), "disconnected_samples": int(disconnected.sum()),
                             "min_r_minus_mu": float(np.min(margin)), "n_leave_events": len(_leave_events(tr))},
                       tr.status)


def _measure_collision(tr: Trajectory, sc: Scenario, rules: Rules) -> Measurement:
    mu_min = float(np.nanmin(np.where(tr.active, tr.mu, np.nan)))
    hits = [ev for ev in tr.events if ev.kind == "collision"]
    # log scale: the margin of interest spans orders of magnitude; < 0 iff min mu < collision_mu
    rho = math.log10(max(mu_min, 1e-300) / sc.collision_mu)
    if hits:
        rho = min(rho, -rules.replay.leave_margin)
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


def _measure_v_switch(tr: Trajectory, sc: Scenario, rules: Rules) -> Measurement:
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


def join_jump(sc: Scenario) -> float:
    """V's jump at one join in closed form: the entering edge counts in P_i and P_j, at mu = r_join with
    D* = d_nom s(join_d): 2 p(r_join - D*, r_join; r) (see proofs_numeric.equilibria.root_causes.join_cause)."""
    s = float(POLICIES[sc.policy].s(sp.Float(sc.join_d_value), sp.Float(sc.d_nom), sp.Float(sc.lam)))
    mu = sc.r_join
    return 2.0 * float(POTENTIALS[sc.potential].p(sp.Float(mu - sc.d_nom * s), sp.Float(mu), sp.Float(sc.r)))


def _measure_v_budget(tr: Trajectory, sc: Scenario, rules: Rules) -> Measurement:
    """Repaired Theorem 2: V(t) <= V(t0) + (joins up to t) x join_jump; margin in units of V, with the trace
    checks' rounding allowance v_increase_rtol max(1, |V|)."""
    jump = join_jump(sc)
    joins = np.array(sorted(ev.time for ev in tr.events if ev.kind == "join"))
    n_by_t = np.searchsorted(joins, tr.t, side="right") if joins.size else np.zeros(len(tr.t), int)
    allowance = tr.V[0] + n_by_t * jump
    slack = TRACE_TOL.v_increase_rtol * np.maximum(1.0, np.abs(tr.V))
    margin = allowance + slack - tr.V
    k = int(np.argmin(margin))
    return Measurement(float(margin[k]), {"join_jump": jump, "n_joins": int(joins.size), "worst_t": float(tr.t[k]),
                                          "V_at_worst": float(tr.V[k]), "allowance_at_worst": float(allowance[k]),
                                          "max_V": float(np.max(tr.V))}, tr.status)


def _edge_targets(tr: Trajectory, sc: Scenario, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(|e|, gap) of edge column k over time; gap = lambda - |ln s| (0 when s is at either bound)."""
    return np.abs(tr.e[:, k]), sc.lam - np.abs(np.log(tr.s[:, k]))


def confirm_dichotomy(sc: Scenario, *, tight: bool = False, rules: Rules = RULES) -> dict:
    """A finite-horizon dichotomy violation is confirmed only if, on a ``confirm_factor`` x longer run at
    tight tolerances, some active edge is stuck on [T, 3T]: |e| and the s gap each stay above their tolerance
    and each changes by at most ``decay_tol`` (relative) between T and 3T -- neither converging, nor
    saturating, nor in a transient. Otherwise the candidate is "slow". (d' = tanh(e/2): a stuck |e| >= conv_tol
    makes d drift and the gap close like e^(-|d|), so a confirmed witness would contradict the dynamics; the
    claim is a limit statement that finite horizons can hardly falsify -- the verdict says so.)"""
    T = sc.t_end
    tr = simulate(tightened(sc, tight, rules.replay.confirm_factor, rules))
    if tr.status == "failed":
        return {"status": "slow", "why": f"long run failed: {tr.message}"}
    conv, tol = rules.convergence, rules.drift.decay_tol
    k0 = int(np.flatnonzero(tr.t >= T - 1e-9 * max(1.0, T))[0])
    stuck = []
    for k in np.flatnonzero(tr.active[-1]):
        ae, gap = _edge_targets(tr, sc, int(k))
        away = np.min(ae[k0:]) >= conv.conv_tol and np.min(gap[k0:]) >= conv.sat_tol * sc.lam
        steady = abs(ae[-1] - ae[k0]) <= tol * ae[k0] and abs(gap[-1] - gap[k0]) <= tol * gap[k0]
        if away and steady:
            stuck.append({"edge": tr.edges[k].tolist(), "abs_e_T": float(ae[k0]), "abs_e_end": float(ae[-1]),
                          "gap_over_lambda_T": float(gap[k0] / sc.lam), "gap_over_lambda_end": float(gap[-1] / sc.lam)})
    return {"status": "non_convergent" if stuck else "slow", "stuck_edges": stuck[:4], "horizon": float(tr.t[-1])}


def _measure_dichotomy(tr: Trajectory, sc: Scenario, rules: Rules) -> Measurement:
    """Repaired Theorem 1 (weakened conclusion): at t_end every active edge has |e| < conv_tol or s within
    sat_tol x lambda of a bound. Per edge the better of the two normalised margins; robustness = the worst
    edge's (< 0 iff some edge is neither converged nor saturated)."""
    conv = rules.convergence
    act = np.flatnonzero(tr.active[-1] & np.isfinite(tr.e[-1]))
    if act.size == 0:
        return Measurement(1.0, {}, tr.status)
    e, s = np.abs(tr.e[-1][act]), tr.s[-1][act]
    gap = sc.lam - np.abs(np.log(s))
    per = np.maximum((conv.conv_tol - e) / conv.conv_tol, (conv.sat_tol * sc.lam - gap) / (conv.sat_tol * sc.lam))
    k = int(np.argmin(per))
    return Measurement(float(per[k]), {"worst_edge_abs_e": float(e[k]), "worst_edge_s_gap_over_lambda":
                                       float(gap[k] / sc.lam), "n_saturated": int(np.sum(gap <= conv.sat_tol * sc.lam)),
                                       "n_converged": int(np.sum(e < conv.conv_tol)), "t_end": float(tr.t[-1])},
                       tr.status)


MEASURES = {"convergence": _measure_convergence, "v_budget": _measure_v_budget, "dichotomy": _measure_dichotomy, "edges_kept": _measure_edges_kept,
            "connectivity": _measure_connectivity, "collision": _measure_collision, "v_switch": _measure_v_switch}


# ---- evaluation ----------------------------------------------------------------------------------------------

def standard_of(sc: Scenario) -> Scenario:
    """The standard flocking law (fixed D* = d_nom) from the same initial condition."""
    return sc.with_overrides(policy="fixed", d=sc.d_nom, name=sc.name + "_standard")


def tightened(sc: Scenario, tight: bool, horizon: float, rules: Rules = RULES) -> Scenario:
    """``sc`` at ``tight_factor`` x tighter tolerances (if ``tight``) on ``horizon`` x its horizon."""
    kw = {}
    if tight:
        kw.update(rtol=sc.rtol / rules.replay.tight_factor, atol=sc.atol / rules.replay.tight_factor)
    if horizon != 1.0:
        kw.update(t_end=sc.t_end * horizon, samples=round((sc.samples - 1) * horizon) + 1)
    return sc.with_overrides(**kw) if kw else sc


def _measure_settling(sc: Scenario, rules: Rules) -> Measurement:
    flex, std = simulate(sc), simulate(standard_of(sc))
    status = "failed" if "failed" in (flex.status, std.status) else "ok"
    width = rules.settling.band_dnom2 * sc.d_nom ** 2
    t_flex = settling_time(flex.t, flex.E_asp, width)
    t_std = settling_time(std.t, std.E, width)
    return Measurement(t_std - t_flex, {"T_settle_flexible_E_asp": t_flex, "T_settle_standard_E_s": t_std,
                                        "final_E_asp_flexible": float(flex.E_asp[-1]),
                                        "final_E_flexible": float(flex.E[-1]),
                                        "final_E_standard": float(std.E[-1]), "t_end": sc.t_end,
                                        "settle_width": width}, status)


def run_claim(claim: Claim, sc: Scenario, *, tight: bool = False, horizon: float = 1.0,
              rules: Rules = RULES) -> Measurement:
    """Simulate ``sc`` (and its standard-law twin for a comparison claim) and measure ``claim``."""
    sc = tightened(sc, tight, horizon, rules)
    if claim.kind == "comparison":
        return _measure_settling(sc, rules)
    tr = simulate(sc)
    return MEASURES[claim.measure](tr, sc, rules)


def confirm_nonconvergence(sc: Scenario, *, tight: bool = False, rules: Rules = RULES, engine: str = "auto") -> dict:
    """Rerun on ``confirm_factor`` x the horizon and apply the drift rule on [T, confirm_factor T].

    Returns the :class:`~proofs_numeric.core.rules.DriftAssessment` as a dict; ``status`` is "non_convergent"
    only for a confirmed non-convergence ("converged" and "slow" are not counterexamples). ``engine``: the
    simulator's engine (the claims at scale use the one their runs use).
    """
    T = sc.t_end
    tr = simulate(tightened(sc, tight, rules.replay.confirm_factor, rules), engine=engine)
    if tr.status == "failed":
        return {"status": "slow", "why": f"long run failed: {tr.message}"}
    return assess_drift(tr, T, rules.convergence, rules.drift).to_dict()
