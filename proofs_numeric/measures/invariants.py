"""Trace invariants of simulated trajectories: what the theorems say must hold along every run.

Each check returns an :class:`InvariantResult` with a *robustness margin* (> 0 holds, <= 0 violated) so
the same numbers serve verdicts, campaigns and reports. Tolerances are fields of :class:`TraceOptions`;
convergence is judged by the project's one convergence and drift rule (:mod:`proofs_numeric.core.rules`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flexflock_base.settings import settings_type
from proofs_numeric.core.rules import CONVERGENCE, DRIFT, ConvergenceRule, DriftRule, assess_drift


@settings_type("trace")
@dataclass(frozen=True)
class TraceOptions:
    """Named thresholds of the trace checks.

    v_increase_rtol : a rise of V between two samples (no switch between them) counts as an increase when it
        exceeds v_increase_rtol * max(1, |V|). With rtol = 1e-9 integration, rounding and local error in V are
        far below 1e-7 relative.
    s_bound_rtol : s may reach its bound e^(+-lambda) to within this relative rounding (s = exp(lambda
        tanh(.)) rounds to the endpoint once tanh does, which is not a violation).
    growth_rate_tol : max|d| and the largest position radius count as settled when they change by less than
        this per unit time over the last third of the horizon (evidence of boundedness, never a proof).
    """

    v_increase_rtol: float = 1e-7
    s_bound_rtol: float = 1e-15
    growth_rate_tol: float = 1e-3


TRACE_TOL = TraceOptions()


@dataclass(frozen=True)
class InvariantResult:
    name: str
    holds: bool
    margin: float
    detail: str
    where: dict = field(default_factory=dict)


def _switch_mask(traj) -> np.ndarray:
    """(T-1,) True where the active edge set differs between sample k and k+1."""
    a = traj.active
    return np.any(a[1:] != a[:-1], axis=1) if a.size else np.zeros(len(traj.t) - 1, bool)


def v_between(traj, tol: TraceOptions = TRACE_TOL) -> InvariantResult:
    """V non-increasing between switches (samples with the same edge set)."""
    dV = np.diff(traj.V)
    same = ~_switch_mask(traj)
    ev_times = [ev.time for ev in traj.events if ev.kind in ("join", "leave")]
    if ev_times:  # a switch located between two samples also breaks the interval
        for k in range(len(dV)):
            if any(traj.t[k] < te <= traj.t[k + 1] for te in ev_times):
                same[k] = False
    scale = tol.v_increase_rtol * np.maximum(1.0, np.abs(traj.V[:-1]))
    excess = np.where(same, dV - scale, -np.inf)
    if excess.size == 0 or not np.isfinite(excess).any():
        return InvariantResult("V_nonincreasing_between", True, math.inf, "no interval without a switch")
    k = int(np.nanargmax(excess))
    worst = float(dV[k])
    holds = bool(excess[k] <= 0)
    return InvariantResult("V_nonincreasing_between", holds, float(-excess[k]),
                           f"largest rise between switches {worst:.3e} at t={traj.t[k]:.4g} (allowed {scale[k]:.1e})",
                           {"t": float(traj.t[k]), "rise": worst})


def v_across(traj) -> InvariantResult:
    """V non-increasing across switches: V just after minus just before, for every join/leave event."""
    jumps = [(ev.V_after - ev.V_before, ev) for ev in traj.events if ev.kind in ("join", "leave")]
    if not jumps:
        return InvariantResult("V_nonincreasing_across", True, math.inf, "no switch in this run")
    jmax, ev = max(jumps, key=lambda p: p[0])
    return InvariantResult("V_nonincreasing_across", jmax <= 0, float(-jmax),
                           f"{len(jumps)} switches; largest V jump {jmax:.4g} at t={ev.time:.4g} ({ev.kind} {ev.pair})",
                           {"t": ev.time, "pair": list(ev.pair), "jump": jmax, "V_before": ev.V_before, "V_after": ev.V_after})


def mu_range(traj, r: float | None) -> InvariantResult:
    """0 < mu_ij < r on every active edge at every sample (r = None: only mu > 0)."""
    mu = np.where(traj.active, traj.mu, np.nan)
    if not np.isfinite(mu).any():
        return InvariantResult("mu_in_range", True, math.inf, "no active edge")
    lo = float(np.nanmin(mu))
    hi = float(np.nanmax(mu))
    margin = lo if r is None else min(lo, r - hi)
    bad_events = [ev for ev in traj.events if ev.kind in ("range_reached", "collision")]
    holds = margin > 0 and not bad_events
    return InvariantResult("mu_in_range", holds, margin if not bad_events else -0.0,
                           f"min mu {lo:.4g}, max mu {hi:.4g}" + (f", r = {r}" if r is not None else "")
                           + (f"; events: {[ (e.kind, e.pair, round(e.time, 4)) for e in bad_events][:3]}" if bad_events else ""),
                           {"min_mu": lo, "max_mu": hi})


def no_edge_lost(traj) -> InvariantResult:
    a = traj.active
    lost = np.any(a[:-1] & ~a[1:], axis=0) if a.size else np.zeros(0, bool)
    leaves = [ev for ev in traj.events if ev.kind == "leave"]
    if lost.any() or leaves:
        k = int(np.argmax(lost)) if lost.any() else None
        pair = list(traj.edges[k]) if k is not None else list(leaves[0].pair)
        return InvariantResult("no_edge_lost", False, -1.0, f"edge {pair} was removed", {"pair": pair})
    joins = sum(1 for ev in traj.events if ev.kind == "join")
    return InvariantResult("no_edge_lost", True, 1.0, f"no edge removed ({joins} joins)", {"joins": joins})


def spacing_bounds(traj, d_nom: float, lam: float, tol: TraceOptions = TRACE_TOL) -> InvariantResult:
    """s in (e^-lambda, e^lambda) and D* in (d_nom e^-lambda, d_nom e^lambda) on active edges."""
    s = np.where(traj.active, traj.s, np.nan)
    if not np.isfinite(s).any():
        return InvariantResult("s_in_bounds", True, math.inf, "no active edge")
    lo, hi = float(np.nanmin(s)), float(np.nanmax(s))
    margin = min(lo - math.exp(-lam), math.exp(lam) - hi)
    # Saturation to the float64 endpoint is rounding, not a violation: s = exp(lam tanh(.)) with tanh -> +-1.
    holds = lo >= math.exp(-lam) * (1 - tol.s_bound_rtol) and hi <= math.exp(lam) * (1 + tol.s_bound_rtol)
    return InvariantResult("s_in_bounds", holds, margin, f"s in [{lo:.6g}, {hi:.6g}], bounds ({math.exp(-lam):.6g}, "
                           f"{math.exp(lam):.6g}); D* in [{d_nom * lo:.4g}, {d_nom * hi:.4g}]")


def growth(traj, tol: TraceOptions = TRACE_TOL) -> InvariantResult:
    """Boundedness over the horizon: max |d| and position radius, and their rates over the last third."""
    T = len(traj.t)
    k0 = (2 * T) // 3
    dt = traj.t[-1] - traj.t[k0] if T > 2 else 1.0
    pos = np.hypot(traj.x, traj.y).max(axis=1)
    dmax = np.nanmax(np.abs(traj.d), axis=1) if traj.d.size else np.zeros(T)
    d_rate = float((dmax[-1] - dmax[k0]) / dt) if dt > 0 else 0.0
    p_rate = float((pos[-1] - pos[k0]) / dt) if dt > 0 else 0.0
    settled = abs(d_rate) < tol.growth_rate_tol and abs(p_rate) < tol.growth_rate_tol
    return InvariantResult("bounded_growth", settled, tol.growth_rate_tol - max(abs(d_rate), abs(p_rate)),
                           f"max|d| {dmax[0]:.3g} -> {dmax[-1]:.3g} (rate {d_rate:.3g} over the last third); "
                           f"max radius {pos[0]:.3g} -> {pos[-1]:.3g} (rate {p_rate:.3g})",
                           {"d_rate": d_rate, "pos_rate": p_rate, "d_max": float(dmax[-1]), "pos_max": float(pos[-1])})


def _settled(g: InvariantResult, name: str, key: str, what: str, tol: TraceOptions) -> InvariantResult:
    rate = g.where[key]
    return InvariantResult(name, abs(rate) < tol.growth_rate_tol, tol.growth_rate_tol - abs(rate),
                           f"{what} rate {rate:.3g} over the last third ({g.detail})", dict(g.where))


def convergence(traj, conv: ConvergenceRule = CONVERGENCE, drift: DriftRule = DRIFT,
                t0: float | None = None) -> InvariantResult:
    """Final max|e| over active edges, classified by the drift rule on [t0, t_end] (default: the last third
    of the horizon): converged / drift (d moving steadily, e bounded away from 0) / slow."""
    if t0 is None:
        t0 = traj.t[-1] - drift.classify_window * (traj.t[-1] - traj.t[0])
    a = assess_drift(traj, t0, conv, drift)
    emax = a.max_abs_e_at_end
    if a.status == "converged":
        return InvariantResult("converged", True, conv.conv_tol - emax, f"final max|e| = {emax:.2e}", {"max_e": emax})
    kind = "drift" if a.status == "non_convergent" else "slow"
    return InvariantResult("converged", False, conv.conv_tol - emax,
                           f"final max|e| = {emax:.3g} ({kind}: worst edge {a.worst_edge} d rates "
                           f"{a.d_rate_first_half:.4g}, {a.d_rate_second_half:.4g} vs tanh(min|e|/2) = "
                           f"{a.tanh_e_over_2_min:.4g}; max|e| {a.max_abs_e_at_T:.4g} -> {emax:.4g} over "
                           f"[{a.window_start:.4g}, {a.horizon:.4g}])",
                           {"max_e": emax, "kind": kind, "drift": a.to_dict()})


def check_trace(traj, scenario, tol: TraceOptions = TRACE_TOL) -> dict[str, InvariantResult]:
    """All invariants of one run, by name."""
    r = scenario.r if scenario.graph == "radius" or scenario.potential == "log_barrier" else None
    checks = [v_between(traj, tol), v_across(traj), mu_range(traj, r), no_edge_lost(traj),
              spacing_bounds(traj, scenario.d_nom, scenario.lam, tol), convergence(traj)]
    g = growth(traj, tol)
    checks += [g, _settled(g, "positions_settled", "pos_rate", "position radius", tol),
               _settled(g, "d_settled", "d_rate", "max|d|", tol)]
    return {c.name: c for c in checks}
