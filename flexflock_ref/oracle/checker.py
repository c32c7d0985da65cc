"""Compare another implementation's trace with the reference, find the first divergence, diagnose it.

Three independent parts, reported separately:

1. **Comparison.** The scenario is re-simulated by the reference at the trace's sample times (tight
   integrator tolerances) and every sample is compared: quantity q of the trace passes when

       |found - expected| <= S_q (atol + rtol)                     (positions, headings, d)

   with the scale S_q = L (positions; L = max(d_nom, largest initial pairwise distance)), pi (headings,
   compared modulo 2 pi) and d_nom (d). The first sample with a failing quantity is the first
   divergence; the worst quantity there (largest error / tolerance) is reported.
2. **Diagnosis** (local, so it does not suffer from accumulated divergence): from the trace's own
   state at sample k the closed loop is integrated over one sample interval, under the reference
   equations and under each candidate mistake of :data:`flexflock_ref.oracle.pointoracle.MUTATIONS`, and
   the landing point is compared with the trace's sample k+1 (relative to the step length). The
   candidate with the smallest median residual is named when it fits far better than the reference
   equations do. Without d columns, each candidate carries its own d from one interval to the next
   (starting from the scenario's d0).
3. **Invariants** of the trace itself (mu bounds, s bounds, d rates, switching vs r, unicycle
   kinematics), which hold for any correct implementation whatever its accuracy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..graph import switch_step
from .pointoracle import MUTATIONS, PointOracle, ScenarioView
from .trace import Trace

REPORT_FORMAT = "flexflock-check"
REPORT_VERSION = 1


@dataclass(frozen=True)
class CheckTolerances:
    """Tolerances of ``flexflock check`` (all dimensionless; see the module docstring).

    Attributes
    ----------
    rtol, atol : float
        Comparison: |found - expected| <= S_q (atol + rtol).
    ref_rtol, ref_atol : float
        Integrator tolerances of the reference re-simulation (far below the comparison's).
    explain_ratio : float
        A candidate mistake is named when its median one-step residual is below ``explain_ratio``
        times the reference equations' residual.
    step_rtol : float
        A median one-step residual below this counts as "the equations explain the trace": integrating
        the equations over one sample interval from the trace's state lands within this fraction of
        the interval's step length of the trace's next sample.
    diagnosis_intervals : int
        Sample intervals used by the diagnosis (evenly spread over the trace).
    carry_intervals : int
        Without d columns the diagnosis carries d from interval to interval, over at most this many
        first intervals.
    invariant_factor : float
        Kinematic / rate invariants fail when their violation exceeds this multiple of the same
        quantity on the reference trajectory (plus ``atol`` in the scenario's units).
    """

    rtol: float = 1e-4
    atol: float = 1e-5
    ref_rtol: float = 1e-10
    ref_atol: float = 1e-12
    explain_ratio: float = 0.2
    step_rtol: float = 1e-3
    diagnosis_intervals: int = 20
    carry_intervals: int = 200
    invariant_factor: float = 10.0


@dataclass(frozen=True)
class Divergence:
    """The first sample where the trace leaves the tolerance band."""

    index: int
    t: float
    kind: str        #: "agent" or "edge"
    where: str       #: "agent 2" / "edge (0, 3)"
    quantity: str    #: "x", "y", "theta", "d"
    column: str      #: CSV column name
    expected: float
    found: float
    error: float
    tolerance: float


@dataclass(frozen=True)
class Candidate:
    name: str
    description: str
    residual: float


@dataclass(frozen=True)
class Diagnosis:
    best: str
    message: str
    candidates: tuple
    noise_floor: float
    details: tuple = ()


@dataclass(frozen=True)
class Invariant:
    name: str
    status: str      #: "pass", "fail" or "not_applicable"
    detail: str


@dataclass(frozen=True)
class CheckReport:
    trace: str
    scenario: str
    n: int
    n_samples: int
    t_range: tuple
    matches: bool
    tolerances: CheckTolerances
    first_divergence: Divergence | None
    max_errors: dict
    diagnosis: Diagnosis | None
    invariants: tuple
    reference_status: str
    notes: tuple = field(default=())

    def to_json(self) -> dict:
        def dc(o):
            return None if o is None else {k: getattr(o, k) for k in o.__dataclass_fields__}
        diag = dc(self.diagnosis)
        if diag is not None:
            diag["candidates"] = [dc(c) for c in self.diagnosis.candidates]
            diag["details"] = list(self.diagnosis.details)
        return {"format": REPORT_FORMAT, "version": REPORT_VERSION, "trace": self.trace,
                "scenario": self.scenario, "n": self.n, "n_samples": self.n_samples,
                "t_range": list(self.t_range), "verdict": "match" if self.matches else "mismatch",
                "tolerances": dc(self.tolerances), "first_divergence": dc(self.first_divergence),
                "max_errors": self.max_errors, "diagnosis": diag,
                "invariants": [dc(i) for i in self.invariants], "reference_status": self.reference_status,
                "notes": list(self.notes)}

    def lines(self) -> list[str]:
        out = [(f"trace {self.trace} vs scenario {self.scenario!r}: N = {self.n}, {self.n_samples} samples, "
               f"t in [{self.t_range[0]:g}, {self.t_range[1]:g}]")]
        tol = self.tolerances
        if self.matches:
            out.append(f"comparison: MATCH (rtol {tol.rtol:g}, atol {tol.atol:g}; largest error/tolerance "
                       f"{max(v['ratio'] for v in self.max_errors.values()):.3g})")
        else:
            d = self.first_divergence
            out.append(f"comparison: MISMATCH, first divergence at t = {d.t:.6g} (sample {d.index}): "
                       f"{d.where} {d.quantity} (column {d.column}): expected {d.expected:.10g}, found "
                       f"{d.found:.10g} (error {d.error:.3g} > tolerance {d.tolerance:.3g})")
        if self.diagnosis is not None:
            out.append(f"diagnosis: {self.diagnosis.message}")
            out.extend(f"  {line}" for line in self.diagnosis.details)
        out.append("invariants of the trace itself:")
        out.extend(f"  {i.name}: {i.status.upper()} ({i.detail})" for i in self.invariants)
        out.extend(f"note: {n}" for n in self.notes)
        return out


# ---- 1. comparison --------------------------------------------------------------------------------
def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class Reference:
    """The reference trajectory at the trace's sample times (arrays as in :class:`Trace`)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    d: np.ndarray          #: (T, len(pairs)), in the scenario's pair order
    status: str


def reference_at(view: ScenarioView, t: np.ndarray, tol: CheckTolerances) -> Reference:
    """Re-simulate at the trace's times (the horizon extended to the trace's last time if needed)."""
    from .. import simulate
    t = np.asarray(t, dtype=float)
    sc = view.source
    if t[-1] > sc.t_end:
        sc = sc.with_overrides(t_end=float(t[-1]))
    traj = simulate(sc, t_eval=t, rtol=tol.ref_rtol, atol=tol.ref_atol)
    pairs = [tuple(map(int, e)) for e in np.asarray(traj.edges).reshape(-1, 2)]
    col = {e: k for k, e in enumerate(pairs)}
    dt = np.asarray(traj.d, dtype=float)
    # NaN where the pair is not an edge (never joined, or absent at that sample)
    d = np.full((len(traj.t), len(view.pairs)), np.nan)
    for c, e in enumerate(view.pairs):
        if e in col:
            d[:, c] = dt[:, col[e]]
    return Reference(np.asarray(traj.t, dtype=float), np.asarray(traj.x, dtype=float),
                     np.asarray(traj.y, dtype=float), np.asarray(traj.theta, dtype=float), d,
                     str(getattr(traj, "status", "")))


def compare(view: ScenarioView, tr: Trace, ref: Reference, tol: CheckTolerances):
    """First divergence (or None) and the largest error per quantity."""
    L, dn = view.length_scale, float(view.params[0])
    blocks = [("x", "agent", L, tr.x, ref.x, False), ("y", "agent", L, tr.y, ref.y, False),
              ("theta", "agent", math.pi, tr.theta, ref.theta, True)]
    if tr.d is not None:
        idx = [view.pairs.index(e) for e in tr.d_edges]
        blocks.append(("d", "edge", dn, tr.d, ref.d[:, idx], False))
    T = min(len(ref.t), tr.n_samples)
    first, maxes = None, {}
    for name, kind, scale, found, exp, angular in blocks:
        found, exp = found[:T], exp[:T]
        err = np.abs(_wrap(found - exp)) if angular else np.abs(found - exp)
        # d where the reference has no edge is not compared; a nan d where the reference has one fails
        err = np.where(np.isnan(exp), 0.0, np.where(np.isnan(err), np.inf, err))
        tolv = scale * (tol.atol + tol.rtol)
        ratio = err / tolv
        k, c = np.unravel_index(int(np.argmax(ratio)), ratio.shape) if ratio.size else (0, 0)
        maxes[name] = {"error": float(err[k, c]) if err.size else 0.0, "tolerance": tolv,
                       "ratio": float(ratio[k, c]) if ratio.size else 0.0}
        bad = np.argwhere(ratio > 1.0)
        if bad.size:
            row = int(bad[:, 0].min())
            cc = int(np.argmax(ratio[row]))
            cand = (row, float(ratio[row, cc]), name, kind, cc, float(exp[row, cc]), float(found[row, cc]),
                    float(err[row, cc]), tolv)
            if first is None or (cand[0], -cand[1]) < (first[0], -first[1]):
                first = cand
    if first is None:
        return None, maxes
    row, _, name, kind, cc, e, f, err, tolv = first
    if kind == "agent":
        where, column = f"agent {cc}", f"{name}_{cc}"
    else:
        i, j = tr.d_edges[cc]
        where, column = f"edge ({i}, {j})", f"d_{i}_{j}"
    return Divergence(row, float(tr.t[row]), kind, where, name, column, e, f, err, tolv), maxes


# ---- 2. diagnosis -----------------------------------------------------------------------------------
def _rates(t: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Second-order finite-difference time derivative along axis 0 (non-uniform spacing allowed)."""
    if len(t) < 3:
        return np.gradient(a, t, axis=0)
    return np.gradient(a, t, axis=0, edge_order=2)


def _pair_mu(orc: PointOracle, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """mu of every scenario pair at every sample, (T, len(pairs))."""
    pairs = orc.scenario.pairs
    X = orc.gradients_many(x, y)
    if not pairs:
        return np.zeros((x.shape[0], 0))
    I, J = np.array([i for i, _ in pairs]), np.array([j for _, j in pairs])
    return np.linalg.norm(X[:, J] - X[:, I], axis=2)


def _masks(view: ScenarioView, mu: np.ndarray) -> np.ndarray:
    """Which pairs are edges at each sample, (T, len(pairs)) bool.

    Static graphs: all. Radius graphs: the simulator's rule with hysteresis -- the initial edges, a
    pair joins when mu <= r_join and leaves when mu >= r (eq. neighbor; r_join = r (1 - join_margin)).
    """
    if view.graph_kind != "radius":
        return np.ones_like(mu, dtype=bool)
    init = set(view.edges)
    out = np.zeros_like(mu, dtype=bool)
    cur = np.array([p in init for p in view.pairs], dtype=bool)
    for k in range(mu.shape[0]):
        cur = switch_step(cur, mu[k], view.r, view.r_join)
        out[k] = cur
    return out


def _graph_at(view: ScenarioView, mask_row: np.ndarray) -> tuple[tuple, np.ndarray]:
    sel = np.flatnonzero(mask_row)
    return tuple(view.pairs[c] for c in sel), sel


def one_step(orc: PointOracle, z0: np.ndarray, edges: tuple, mutation: str, t0: float, t1: float):
    """Integrate the (mutated) closed loop on a fixed graph from z0 over [t0, t1] (CVODES); None on failure."""
    F = orc.step_function(edges, mutation)
    if F is None:
        return None
    try:
        out = np.asarray(F(x0=z0, p=np.concatenate([orc.scenario.params, [t1 - t0]]))["xf"], dtype=float)
    except RuntimeError:  # CVODES gave up (a mutated field may blow up)
        return None
    out = out.reshape(-1)
    return out if np.all(np.isfinite(out)) else None


@dataclass(frozen=True)
class _Path:
    """A sampled trajectory in the pair layout the diagnosis needs."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    d: np.ndarray       #: (T, len(pairs))
    masks: np.ndarray   #: (T, len(pairs)) bool: pair is an edge at the sample


def _step_errors(orc: PointOracle, path: _Path, intervals, mutation: str, L: float, atol: float,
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
        edges, sel = _graph_at(view, path.masks[k])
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
                               _wrap(path.theta[k + 1] - path.theta[k]) / np.pi])
        den = float(np.linalg.norm(step)) + atol
        if zp is None:
            out.append(math.inf)
            continue
        miss = np.concatenate([(zp[:n] - path.x[k + 1]) / L, (zp[n:2 * n] - path.y[k + 1]) / L,
                               _wrap(zp[2 * n:3 * n] - path.theta[k + 1]) / np.pi])
        out.append(float(np.linalg.norm(miss)) / den)
    return out


def _trace_d(view: ScenarioView, tr: Trace) -> np.ndarray:
    """The trace's d in the scenario's pair order, (T, len(pairs)); NaN where the trace has none."""
    out = np.full((tr.n_samples, len(view.pairs)), np.nan)
    if tr.d is not None:
        for c, e in enumerate(tr.d_edges):
            out[:, view.pairs.index(e)] = tr.d[:, c]
    return out


def _distinguishable(orc: PointOracle, tr: Trace, cands_from) -> dict:
    """Candidates whose vector field differs from the reference's at the trace's first state (with
    lambda = 1, say, a missing lambda changes nothing and the candidate is dropped)."""
    from .pointoracle import random_states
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


def _path(view, orc, t, x, y, th, dpairs) -> _Path:
    mu = _pair_mu(orc, x, y)
    return _Path(t, x, y, th, dpairs, _masks(view, mu))


def diagnose(view: ScenarioView, tr: Trace, ref: Reference, tol: CheckTolerances) -> Diagnosis:
    """Which candidate equations explain the trace's own steps best (see the module docstring)."""
    orc = PointOracle(view)
    L = view.length_scale
    iv = _intervals(tr.n_samples, tol.diagnosis_intervals)
    floor_errs = _step_errors(orc, _path(view, orc, ref.t, ref.x, ref.y, ref.theta, ref.d), iv, "reference", L,
                              tol.atol)
    floor = float(np.median(floor_errs)) if floor_errs else float("nan")
    dp = _trace_d(view, tr)
    path = _path(view, orc, tr.t, tr.x, tr.y, tr.theta, dp)
    full_d = bool(np.all(np.isfinite(dp[path.masks])))  # d known wherever a pair is an edge
    if not full_d:  # d is carried along by each candidate's own dynamics, over the first intervals
        iv = np.arange(min(tr.n_samples - 1, tol.carry_intervals))
    cands = _distinguishable(orc, tr, cands_from=MUTATIONS)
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
    mu = _pair_mu(orc, tr.x[:1], tr.y[:1])
    edges, sel = _graph_at(view, (_masks(view, mu))[0])
    d0 = _trace_d(view, tr)[0] if full_d else view.d0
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
    mu = _pair_mu(orc, tr.x[:1], tr.y[:1])
    edges, _ = _graph_at(view, _masks(view, mu)[0])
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


# ---- 3. invariants of the trace itself ----------------------------------------------------------------
def _edge_name(e):
    return f"({e[0]}, {e[1]})"


def _inv_mu_positive(view, tr, ref, tol, ctx):
    mu, masks = ctx["mu"], ctx["masks"]
    if not view.pairs:
        return Invariant("mu_positive", "not_applicable", "no edges")
    vals = np.where(masks, mu, np.inf)
    k, c = np.unravel_index(int(np.argmin(vals)), vals.shape)
    low = float(vals[k, c])
    status = "pass" if low > 0 else "fail"
    return Invariant("mu_positive", status, f"smallest mu_ij on a graph edge: {low:.6g} at t = {tr.t[k]:g}, "
                                            f"edge {_edge_name(view.pairs[c])} (collision avoidance, gradient space)")


def _inv_mu_below_r(view, tr, ref, tol, ctx):
    mu, masks = ctx["mu"], ctx["masks"]
    if view.graph_kind == "radius":
        left = masks[:-1] & ~masks[1:]
        if np.any(left):
            k, c = map(int, np.argwhere(left)[0])
            return Invariant("mu_below_r", "fail", f"edge {_edge_name(view.pairs[c])} left the range r = "
                                                   f"{view.r:g} at t = {tr.t[k + 1]:g} (mu = {mu[k + 1, c]:.6g}): "
                                                   "connectivity of that edge not preserved")
        return Invariant("mu_below_r", "pass", f"no edge left the range r = {view.r:g}")
    if view.model.potential.needs_r:
        top = float(mu.max()) if mu.size else 0.0
        return Invariant("mu_below_r", "pass" if top < view.r else "fail",
                         f"largest mu_ij {top:.6g} vs barrier r = {view.r:g}")
    return Invariant("mu_below_r", "not_applicable", "static graph with a potential without barrier")


def _inv_s_bounds(view, tr, ref, tol, ctx):
    if tr.d is None:
        return Invariant("s_bounds", "not_applicable", "trace has no d columns")
    if not view.model.policy.adaptive:
        return Invariant("s_bounds", "not_applicable", "fixed spacing policy (s = 1)")
    lam, dn = float(view.params[1]), float(view.params[0])
    d = tr.d[~np.isnan(tr.d)]
    s = np.exp(lam * np.tanh((d - dn) / 2))
    lo, hi = math.exp(-lam), math.exp(lam)
    ok = bool(np.all((s > lo) & (s < hi))) if s.size else True
    return Invariant("s_bounds", "pass" if ok else "fail",
                     f"s_ij from the trace's d in [{s.min():.6g}, {s.max():.6g}], bounds ({lo:.6g}, {hi:.6g})"
                     if s.size else "no finite d")


def _inv_d_rate(view, tr, ref, tol, ctx):
    if tr.d is None:
        return Invariant("d_rate", "not_applicable", "trace has no d columns")
    dn = float(view.params[0])
    cols = [view.pairs.index(e) for e in tr.d_edges]
    masks = ctx["masks"][:, cols]
    steady = masks[:-1] & masks[1:]          # a join resets d to join_d: no rate across it
    rate = np.abs(np.diff(tr.d, axis=0)) / np.diff(tr.t)[:, None]
    rate = np.where(steady & np.isfinite(rate), rate, 0.0)
    top = float(rate.max()) if rate.size else 0.0
    bound = 1.0 if view.model.policy.adaptive else 0.0   # |tanh(e/2)| < 1; the fixed policy keeps d
    slack = tol.atol * dn / max(float(np.min(np.diff(tr.t))), 1e-300)
    init = np.array([view.pairs[c] in set(view.edges) for c in cols], dtype=bool)
    d0_err = float(np.nanmax(np.abs(tr.d[0, init] - view.d0[np.array(cols)[init]]))) if init.any() else 0.0
    ok = top <= bound + slack and not d0_err > tol.atol * dn
    return Invariant("d_rate", "pass" if ok else "fail",
                     f"largest |delta d / delta t| between samples = {top:.6g} (bound {bound:g}); "
                     f"|d(t0) - d0| = {d0_err:.3g}")


def _inv_switching(view, tr, ref, tol, ctx):
    if view.graph_kind != "radius":
        return Invariant("switching", "not_applicable", "static graph")
    mu, masks = ctx["mu"], ctx["masks"]
    n_sw = int(np.sum(masks[1:] != masks[:-1]))
    if tr.active is None:
        return Invariant("switching", "pass", f"{n_sw} edge changes implied by mu (join at mu <= "
                                              f"{view.r_join:g}, leave at mu >= {view.r:g}); the trace "
                                              "records no 'active' array to check")
    cols = [view.pairs.index(e) for e in tr.d_edges]
    want = masks[:, cols]
    # a sample next to a crossing may legitimately be on either side: allow one sample of lag
    near = np.zeros_like(want)
    change = want[1:] != want[:-1]
    near[1:] |= change
    near[:-1] |= change
    bad = (tr.active != want) & ~near
    if np.any(bad):
        k, c = map(int, np.argwhere(bad)[0])
        e = tr.d_edges[c]
        return Invariant("switching", "fail", f"edge {_edge_name(e)} at t = {tr.t[k]:g}: active = "
                                              f"{bool(tr.active[k, c])} but mu = {mu[k, cols[c]]:.6g} "
                                              f"(join at <= {view.r_join:g}, leave at >= {view.r:g})")
    return Invariant("switching", "pass", f"'active' agrees with the join/leave thresholds ({n_sw} edge changes)")


def _lateral(t, x, y, th):
    """|x' sin th - y' cos th|: the unicycle moves only along its heading."""
    return np.abs(_rates(t, x) * np.sin(th) - _rates(t, y) * np.cos(th))


def _inv_kinematics(view, tr, ref, tol, ctx):
    if tr.n_samples < 3:
        return Invariant("kinematics", "not_applicable", "too few samples")
    lat = _lateral(tr.t, tr.x, tr.y, tr.theta)
    floor = float(_lateral(ref.t, ref.x, ref.y, ref.theta).max())
    span = max(float(tr.t[-1] - tr.t[0]), 1e-300)
    limit = tol.invariant_factor * floor + tol.atol * view.length_scale / span
    k, i = np.unravel_index(int(np.argmax(lat)), lat.shape)
    top = float(lat[k, i])
    return Invariant("kinematics", "pass" if top <= limit else "fail",
                     f"largest sideways speed |x' sin theta - y' cos theta| = {top:.3g} (agent {i}, t = "
                     f"{tr.t[k]:g}); limit {limit:.3g} from the reference's finite-difference floor")


INVARIANTS = (_inv_mu_positive, _inv_mu_below_r, _inv_s_bounds, _inv_d_rate, _inv_switching, _inv_kinematics)


def invariants(view: ScenarioView, tr: Trace, ref: Reference, tol: CheckTolerances) -> tuple:
    orc = PointOracle(view)
    mu = _pair_mu(orc, tr.x, tr.y)
    ctx = {"mu": mu, "masks": _masks(view, mu)}
    return tuple(f(view, tr, ref, tol, ctx) for f in INVARIANTS)


# ---- all together ------------------------------------------------------------------------------------
def check(view: ScenarioView, tr: Trace, tol: CheckTolerances = CheckTolerances()) -> CheckReport:
    """Compare, diagnose (only when the comparison fails) and check the invariants."""
    notes = []
    ref = reference_at(view, tr.t, tol)
    if len(ref.t) < tr.n_samples:
        notes.append(f"the reference stopped at t = {ref.t[-1]:g} ({ref.status}); later samples not compared")
    first, maxes = compare(view, tr, ref, tol)
    diag = diagnose(view, tr, ref, tol) if first is not None else None
    return CheckReport(tr.source, view.name, view.n, tr.n_samples, (float(tr.t[0]), float(tr.t[-1])),
                       first is None, tol, first, maxes, diag, invariants(view, tr, ref, tol),
                       ref.status, tuple(notes))
