"""Diagnosis of a mismatching trace: which candidate equations explain the trace's own steps.

From the trace's own state at sample k the closed loop is integrated over one sample interval (CVODES)
under the reference equations and under each candidate mistake of :data:`.mutations.MUTATIONS`, and
the landing point is compared with the trace's sample k+1 (relative to the step length). Without d
columns each candidate carries its own d from one interval to the next (from the scenario's d0).
"""
from __future__ import annotations

import math

import numpy as np

from ..callbacks import call  # a callback's error (Ctrl-C) is raised, not "CVODES gave up"
from .compare import Reference, wrap_angle
from .graphpath import Path, edge_masks, graph_at, has_full_d, path_of, trace_d, trace_path
from .mutations import MUTATIONS
from .pointoracle import PointOracle, random_states
from .report import Candidate, CheckOptions, Diagnosis
from .trace import Trace
from .view import ScenarioView, per_view


def one_step(orc: PointOracle, z0: np.ndarray, edges: tuple, mutation: str, t0: float, t1: float):
    """Integrate the (mutated) closed loop on a fixed graph from z0 over [t0, t1] (CVODES); None on failure."""
    F = orc.step_function(edges, mutation)
    if F is None:
        return None
    try:
        out = np.asarray(call(F, x0=z0, p=np.concatenate([orc.scenario.params, [t1 - t0]]))["xf"], dtype=float)
    except RuntimeError:  # CVODES gave up (a mutated field may blow up)
        return None
    out = out.reshape(-1)
    return out if np.all(np.isfinite(out)) else None


def _step_errors(orc: PointOracle, path: Path, intervals, mutation: str, L: float, atol: float,
                 carry_d: bool = False):
    """Relative one-step errors |predicted z_{k+1} - z_{k+1}| / |z_{k+1} - z_k| (positions / L, angles / pi).

    With ``carry_d`` the trace has no d: d starts at the scenario's d0 and is carried from each
    step's prediction to the next (``intervals`` must then be 0, 1, 2, ... in order). Returns None when
    the mutation cannot show for this model.
    """
    view, n = orc.scenario, orc.scenario.n
    out = []
    d_all = view.d0.copy() if carry_d else None
    for k in intervals:
        edges, sel = graph_at(view, path.masks[k])
        if orc.step_function(edges, mutation) is None:
            return None
        d_k = d_all[sel] if carry_d else path.d[k, sel]
        z0 = np.concatenate([path.x[k], path.y[k], path.theta[k], d_k])
        zp = one_step(orc, z0, edges, mutation, float(path.t[k]), float(path.t[k + 1]))
        if carry_d:
            if zp is None:
                out.append(math.inf)
                break  # d can no longer be carried
            d_all = d_all.copy()
            d_all[sel] = zp[3 * n:]
            d_all[path.masks[k + 1] & ~path.masks[k]] = view.join_d  # a joining pair starts at join_d
        if not np.array_equal(path.masks[k], path.masks[k + 1]):
            continue  # a graph switch inside the interval: not a one-graph step
        step = np.concatenate([(path.x[k + 1] - path.x[k]) / L, (path.y[k + 1] - path.y[k]) / L,
                               wrap_angle(path.theta[k + 1] - path.theta[k]) / np.pi])
        den = float(np.linalg.norm(step)) + atol
        if zp is None:
            out.append(math.inf)
            continue
        miss = np.concatenate([(zp[:n] - path.x[k + 1]) / L, (zp[n:2 * n] - path.y[k + 1]) / L,
                               wrap_angle(zp[2 * n:3 * n] - path.theta[k + 1]) / np.pi])
        out.append(float(np.linalg.norm(miss)) / den)
    return out


def distinguishable(orc: PointOracle, cands_from) -> dict:
    """Candidates whose vector field differs from the reference's at the trace's first state (with
    lambda = 1, say, a missing lambda changes nothing and the candidate is dropped)."""
    view = orc.scenario
    states = random_states(view, 3, seed=0)
    out = {"reference": None}
    for name in cands_from:
        if name == "reference":
            continue
        diff = 0.0
        for st in states:
            a, b = orc.evaluate_rates(st, "reference"), orc.evaluate_rates(st, name)
            if b is None:
                diff = 0.0
                break
            diff = max(diff, float(np.max(np.abs(a - b)) / (1.0 + np.max(np.abs(a)))))
        if diff > 1e-12:
            out[name] = None
    return out


def _intervals(T: int, count: int) -> np.ndarray:
    return np.unique(np.round(np.linspace(0, T - 2, min(count, T - 1))).astype(int))


def diagnose(view: ScenarioView, tr: Trace, ref: Reference, tol: CheckOptions) -> Diagnosis:
    """Which candidate equations explain the trace's own steps best (see the module docstring)."""
    orc = PointOracle(view)
    L = view.length_scale
    iv = _intervals(tr.n_samples, tol.diagnosis_intervals)
    # the reference may be shorter than the trace (it stopped early): its own intervals give the floor
    iv_ref = _intervals(len(ref.t), tol.diagnosis_intervals) if len(ref.t) >= 2 else np.arange(0)
    floor_errs = _step_errors(orc, path_of(view, ref.t, ref.x, ref.y, ref.theta, ref.d), iv_ref, "reference", L,
                              tol.atol)
    floor = float(np.median(floor_errs)) if floor_errs else float("nan")
    path = trace_path(view, tr)
    full_d = has_full_d(path)
    if not full_d:  # d is carried along by each candidate's own dynamics, over the first intervals
        iv = np.arange(min(tr.n_samples - 1, tol.carry_intervals))
    cands = dict(per_view(view, "distinguishable", lambda: distinguishable(orc, MUTATIONS)))
    for name in list(cands):
        errs = _step_errors(orc, path, iv, name, L, tol.atol, carry_d=not full_d)
        cands[name] = Candidate(name, MUTATIONS[name].description, float(np.median(errs))) if errs else None
    cands = [c for c in cands.values() if c is not None]
    if not cands:
        return Diagnosis("none", "no sample interval without a graph switch to diagnose on", (), floor)
    cands.sort(key=lambda c: c.residual)
    res = {c.name: c.residual for c in cands}
    r_ref, best = res.get("reference", math.inf), cands[0]
    stats = f"one-step residual {{:.3g}} vs {r_ref:.3g} for the reference equations; reference floor {floor:.3g}"
    if r_ref <= tol.step_rtol:
        msg = (f"the trace's own steps follow the reference equations (median one-step residual {r_ref:.3g}, "
               f"floor {floor:.3g}): the equations look right; look at the initial state, the parameters, "
               f"the graph, the sample times or the integrator's accuracy")
        return Diagnosis("reference", msg, tuple(cands), floor)
    if best.name != "reference" and best.residual <= tol.explain_ratio * r_ref:
        fits = "fits the trace" if best.residual <= tol.step_rtol else "fits best, though not fully"
        msg = f"{best.name}: {best.description} -- {fits} ({stats.format(best.residual)})"
        details = tuple(DETAILS.get(best.name, lambda *a: [])(view, tr, orc, full_d))
        return Diagnosis(best.name, msg, tuple(cands), floor, details)
    msg = f"no candidate mistake explains the trace (best: {best.name}, {stats.format(best.residual)})"
    return Diagnosis("none", msg, tuple(cands), floor)


def _first_step(view, tr, orc, full_d):
    """(trace step, reference-predicted step) over the first interval, from the trace's first state."""
    edges, sel = graph_at(view, edge_masks(view, view.pair_mu(tr.x[:1], tr.y[:1]))[0])
    d0 = trace_d(view, tr)[0] if full_d else view.d0
    z0 = np.concatenate([tr.x[0], tr.y[0], tr.theta[0], d0[sel]])
    zp = one_step(orc, z0, edges, "reference", float(tr.t[0]), float(tr.t[1]))
    n = view.n
    zt = np.concatenate([tr.x[1], tr.y[1], tr.theta[1]])
    return zt - z0[:3 * n], (zp[:3 * n] - z0[:3 * n]) if zp is not None else None, edges


def _detail_omega(view, tr, orc, full_d):
    n = view.n
    st, sp_, _ = _first_step(view, tr, orc, full_d)
    if sp_ is None:
        return []
    i = int(np.argmax(np.abs(sp_[2 * n:])))
    return [(f"over t = {tr.t[0]:g} .. {tr.t[1]:g} agent {i}'s heading changes by {st[2 * n + i]:+.6g} rad in the "
            f"trace and by {sp_[2 * n + i]:+.6g} rad in the reference: it turns the wrong way")]


def _detail_inv_n(view, tr, orc, full_d):
    # the evidence is the one-step fit; a finite-difference speed ratio is too noisy to quote at
    # coarse sampling, so report what the fitted candidate means for each agent
    n = view.n
    edges, _ = graph_at(view, edge_masks(view, view.pair_mu(tr.x[:1], tr.y[:1]))[0])
    ni = np.zeros(n, dtype=int)
    for i, j in edges:
        ni[i] += 1
        ni[j] += 1
    groups: dict = {}
    for i in range(n):
        groups.setdefault(int(ni[i]), []).append(i)
    text = "; ".join(f"N_i = {k} for agent(s) {', '.join(map(str, v))}" for k, v in sorted(groups.items()))
    return [(f"the trace's steps are those of v_i, omega_i multiplied by N_i, i.e. speeds ~ N_i times the "
             f"reference's ({text})")]


def _detail_s(view, tr, orc, full_d):
    lam = float(view.params[1])
    return [(f"the spacing scale looks mis-written: the paper's s_ij = exp(lambda tanh((d_ij - d_nom)/2)) "
            f"(lambda = {lam:g}); the error shows only once d_ij has moved away from d_nom, so early samples "
            f"can agree")]


DETAILS = {"omega_sign": _detail_omega, "no_1_over_N": _detail_inv_n, "s_exponent_no_half": _detail_s,
           "s_exponent_sign": _detail_s, "s_exponent_no_lambda": _detail_s}

