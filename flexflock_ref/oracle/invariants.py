"""Invariants of a trace itself, which hold for any correct implementation whatever its accuracy.

mu bounds, s bounds, d rates, switching against r, unicycle kinematics. They are reported beside the
comparison and do not change the exit code. s and its bounds come from the model (the generated edge
kernel and the limits of the model's s(d)), not from a formula typed here.
"""
from __future__ import annotations

import numpy as np

from analysis.lowered import spacing_facts

from .compare import Reference
from .graphpath import edge_masks
from .report import CheckOptions, Invariant
from .trace import Trace
from .view import ScenarioView, mapped


def _rates(t: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Second-order finite-difference time derivative along axis 0 (non-uniform spacing allowed)."""
    if len(t) < 3:
        return np.gradient(a, t, axis=0)
    return np.gradient(a, t, axis=0, edge_order=2)


def spacing_scale(view: ScenarioView, d: np.ndarray) -> np.ndarray:
    """s(d) of the model at the given d values (any shape), from the generated edge kernel."""
    d = np.asarray(d, dtype=float)
    flat = d.reshape(1, -1)
    if flat.shape[1] == 0:
        return np.zeros_like(d)
    zero = np.zeros((2, flat.shape[1]))  # s depends on d and p only; mu is irrelevant here
    s = mapped(view.model, "edge", flat.shape[1])(zero, zero, flat, view.params)[1]
    return np.asarray(s, dtype=float).reshape(d.shape)


def ddot_bound(model) -> float:
    """sup |d-dot| of the model's policy, as the larger |limit| of ddot(e) for e -> +-oo (d-dot is
    monotone in e for the registered policies: tanh(e/2) and 0); sympy's limits, computed when the model
    was derived (:func:`analysis.lowered.spacing_facts`)."""
    return spacing_facts(model)[1]


def spacing_bounds(view: ScenarioView) -> tuple[float, float]:
    """The open interval s(d) lies in: its limits as d -> -oo, +oo (the paper's (e^-lambda, e^lambda) for ASP),
    sympy's limits lowered to a function of the parameters when the model was derived."""
    lo, hi = (float(v) for v in spacing_facts(view.model)[0](view.params))
    return min(lo, hi), max(lo, hi)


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
    if view.model.needs_r:
        top = float(mu.max()) if mu.size else 0.0
        return Invariant("mu_below_r", "pass" if top < view.r else "fail",
                         f"largest mu_ij {top:.6g} vs barrier r = {view.r:g}")
    return Invariant("mu_below_r", "not_applicable", "static graph with a potential without barrier")


def _inv_s_bounds(view, tr, ref, tol, ctx):
    if tr.d is None:
        return Invariant("s_bounds", "not_applicable", "trace has no d columns")
    if not view.model.adaptive:
        return Invariant("s_bounds", "not_applicable", "fixed spacing policy (s = 1)")
    d = tr.d[~np.isnan(tr.d)]
    s = spacing_scale(view, d)
    lo, hi = spacing_bounds(view)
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
    bound = ddot_bound(view.model)   # ASP: |tanh(e/2)| < 1; the fixed policy keeps d (bound 0)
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
    if len(ref.t) < 3:  # the reference stopped within two samples: no finite-difference floor
        return Invariant("kinematics", "not_applicable", "the reference has fewer than 3 samples (it stopped early)")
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


def invariants(view: ScenarioView, tr: Trace, ref: Reference, tol: CheckOptions) -> tuple:
    mu = view.pair_mu(tr.x, tr.y)
    ctx = {"mu": mu, "masks": edge_masks(view, mu)}
    return tuple(f(view, tr, ref, tol, ctx) for f in INVARIANTS)

