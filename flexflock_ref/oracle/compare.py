"""Comparison of a trace with the reference re-simulated at the trace's sample times (CVODES)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..simulate import simulate
from .report import CheckOptions, Divergence
from .trace import Trace
from .view import ScenarioView


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angle differences wrapped to [-pi, pi)."""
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
    message: str = ""      #: the run's own message (why it stopped, when it did)


def reference_at(view: ScenarioView, t: np.ndarray, tol: CheckOptions) -> Reference:
    """Re-simulate at the trace's times (the horizon extended to the trace's last time if needed).

    The result has the trace's first K sample times, K < T when the reference run stopped or failed before
    the trace's end (the checker then reports an incomplete comparison, never a match).
    """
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
    # a run that stops early (an event with on_range_reached = stop, a failure) ends with its stopping
    # state, not at a requested time: keep only the samples at the trace's own times
    rt = np.asarray(traj.t, dtype=float)
    k = min(len(rt), len(t))
    same = rt[:k] == t[:k]
    k = k if same.all() else int(np.argmin(same))
    # a non-finite reference sample is no expectation (the comparison skips NaN): the reference ends before it
    xyz = [np.asarray(a, dtype=float)[:k] for a in (traj.x, traj.y, traj.theta)]
    finite = np.all(np.isfinite(np.concatenate(xyz, axis=1)), axis=1) if k else np.ones(0, bool)
    k = k if finite.all() else int(np.argmin(finite))
    return Reference(rt[:k], np.asarray(traj.x, dtype=float)[:k], np.asarray(traj.y, dtype=float)[:k],
                     np.asarray(traj.theta, dtype=float)[:k], d[:k], str(getattr(traj, "status", "")),
                     str(getattr(traj, "message", "")))


@dataclass(frozen=True)
class Samples:
    """Sampled states to be compared, in the trace's layout (positions (T, N); d (T, len(d_edges)) or None)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    d: np.ndarray | None = None


@dataclass(frozen=True)
class _Worst:
    """The worst failing entry of one quantity at its first failing sample (ordering: earliest, then worst)."""

    index: int
    ratio: float
    quantity: str
    kind: str
    column: int
    expected: float
    found: float
    error: float
    tolerance: float

    def before(self, other: _Worst | None) -> bool:
        return other is None or (self.index, -self.ratio) < (other.index, -other.ratio)


def first_divergence(view: ScenarioView, found: Samples, expected: Samples, d_edges: tuple, band: float,
                     rows=None):
    """First sample where ``found`` leaves ``expected`` by more than ``band`` times each quantity's scale.

    Parameters
    ----------
    found, expected : Samples
        Same shapes (``expected.d`` in the order of ``d_edges``; NaN there: not compared).
    band : float
        Tolerance as a fraction of the scale S_q (L for positions, pi for headings, d_nom for d).
    rows : ndarray of int, optional
        Compare only these samples (default all).

    Returns
    -------
    (Divergence or None, dict quantity -> {"error", "tolerance", "ratio"})
    """
    L, dn = view.length_scale, float(view.params[0])
    blocks = [("x", "agent", L, found.x, expected.x, False), ("y", "agent", L, found.y, expected.y, False),
              ("theta", "agent", math.pi, found.theta, expected.theta, True)]
    if found.d is not None:
        blocks.append(("d", "edge", dn, found.d, expected.d, False))
    T = min(len(expected.t), len(found.t))
    rows = np.arange(T) if rows is None else np.asarray(rows, dtype=int)
    first, maxes = None, {}
    for name, kind, scale, got, want, angular in blocks:
        got, want = got[rows], want[rows]
        err = np.abs(wrap_angle(got - want)) if angular else np.abs(got - want)
        # d where the expectation has no edge is not compared; a nan d where it has one fails
        err = np.where(np.isnan(want), 0.0, np.where(np.isnan(err), np.inf, err))
        tolv = scale * band
        ratio = err / tolv
        k, c = np.unravel_index(int(np.argmax(ratio)), ratio.shape) if ratio.size else (0, 0)
        maxes[name] = {"error": float(err[k, c]) if err.size else 0.0, "tolerance": tolv,
                       "ratio": float(ratio[k, c]) if ratio.size else 0.0}
        bad = np.argwhere(ratio > 1.0)
        if bad.size:
            row = int(bad[:, 0].min())
            cc = int(np.argmax(ratio[row]))
            cand = _Worst(int(rows[row]), float(ratio[row, cc]), name, kind, cc, float(want[row, cc]),
                          float(got[row, cc]), float(err[row, cc]), tolv)
            if cand.before(first):
                first = cand
    if first is None:
        return None, maxes
    if first.kind == "agent":
        where, column = f"agent {first.column}", f"{first.quantity}_{first.column}"
    else:
        i, j = d_edges[first.column]
        where, column = f"edge ({i}, {j})", f"d_{i}_{j}"
    return Divergence(first.index, float(found.t[first.index]), first.kind, where, first.quantity, column,
                      first.expected, first.found, first.error, first.tolerance), maxes


def compare(view: ScenarioView, tr: Trace, ref: Reference, tol: CheckOptions):
    """First divergence from the continuous reference (or None) and the largest error per quantity."""
    d_ref = None
    if tr.d is not None:
        d_ref = ref.d[:, [view.pairs.index(e) for e in tr.d_edges]]
    found = Samples(tr.t, tr.x, tr.y, tr.theta, tr.d)
    expected = Samples(ref.t, ref.x, ref.y, ref.theta, d_ref)
    return first_divergence(view, found, expected, tr.d_edges, tol.atol + tol.rtol)
