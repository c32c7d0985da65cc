"""A sampled trajectory with its graph over time, in the scenario's pair layout.

The graph at each sample follows the simulator's rules (:func:`flexflock_ref.graph.switch_step`:
join at mu <= r_join, leave at mu >= r); mu comes from the generated edge kernel
(:meth:`ScenarioView.pair_mu`). Used by the diagnosis, the invariants and the fixed-step replay.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..graph import switch_step
from .trace import Trace
from .view import ScenarioView


def edge_masks(view: ScenarioView, mu: np.ndarray, start: np.ndarray | None = None) -> np.ndarray:
    """Which pairs are edges at each sample, (T, len(pairs)) bool.

    Static graphs: all. Radius graphs: the simulator's rule with hysteresis -- from the initial edges
    (or ``start``), a pair joins when mu <= r_join and leaves when mu >= r (eq. neighbor).

    Parameters
    ----------
    mu : ndarray (T, len(pairs))
    start : ndarray (len(pairs),) bool, optional
        The active set before the first sample (default: the scenario's initial edges).
    """
    if view.graph_kind != "radius":
        return np.ones_like(mu, dtype=bool)
    out = np.zeros_like(mu, dtype=bool)
    cur = initial_mask(view) if start is None else np.asarray(start, dtype=bool)
    for k in range(mu.shape[0]):
        cur = switch_step(cur, mu[k], view.r, view.r_join)
        out[k] = cur
    return out


def initial_mask(view: ScenarioView) -> np.ndarray:
    """The scenario's initial edges as a mask over its pairs, (len(pairs),) bool."""
    init = set(view.edges)
    return np.array([p in init for p in view.pairs], dtype=bool)


def graph_at(view: ScenarioView, mask_row: np.ndarray) -> tuple[tuple, np.ndarray]:
    """(edges, their column indices among the scenario's pairs) of one mask row."""
    sel = np.flatnonzero(mask_row)
    return tuple(view.pairs[c] for c in sel), sel


@dataclass(frozen=True)
class Path:
    """A sampled trajectory in the pair layout.

    Attributes
    ----------
    t : ndarray (T,)
    x, y, theta : ndarray (T, N)
    d : ndarray (T, len(pairs))
        NaN where unknown (trace without d columns) or not an edge.
    masks : ndarray (T, len(pairs)) bool
        Pair is an edge at the sample.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    d: np.ndarray
    masks: np.ndarray


def trace_d(view: ScenarioView, tr: Trace) -> np.ndarray:
    """The trace's d in the scenario's pair order, (T, len(pairs)); NaN where the trace has none."""
    out = np.full((tr.n_samples, len(view.pairs)), np.nan)
    if tr.d is not None:
        for c, e in enumerate(tr.d_edges):
            out[:, view.pairs.index(e)] = tr.d[:, c]
    return out


def path_of(view: ScenarioView, t, x, y, theta, d_pairs) -> Path:
    """A :class:`Path` with the graph implied by the sampled positions."""
    return Path(t, x, y, theta, d_pairs, edge_masks(view, view.pair_mu(x, y)))


def trace_path(view: ScenarioView, tr: Trace) -> Path:
    return path_of(view, tr.t, tr.x, tr.y, tr.theta, trace_d(view, tr))


def has_full_d(path: Path) -> bool:
    """d is known wherever a pair is an edge (else the internal states are carried by the checker)."""
    return bool(np.all(np.isfinite(path.d[path.masks])))
