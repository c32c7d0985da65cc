"""Stepping the reference's (or a mistake's) discrete map, with the simulator's switching rule.

:func:`advance` takes steps from one state; :func:`reference_rollout` runs the reference's map from the
scenario's initial state (one ``mapaccum`` call on a static graph; a loop that re-evaluates the graph
before every step on a radius graph, as robot code recomputes its neighbours once per period).
All states are in the pair layout: d has one entry per pair that can be an edge (NaN: not an edge).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..graph import switch_step
from .graphpath import graph_at, initial_mask
from .schemes import rollout_function, step_function
from .view import ScenarioView


def advance(view: ScenarioView, mutation: str, scheme: str, dt: float, x, y, th, d, active, steps: int,
            reevaluate_first: bool = False):
    """``steps`` steps of the map from one state.

    Parameters
    ----------
    x, y, th : ndarray (N,)
    d : ndarray (len(pairs),)
    active : ndarray (len(pairs),) bool
        The graph of the first step (re-evaluated before it too when ``reevaluate_first``).

    Returns
    -------
    (x, y, th, d, active) after the steps, or None when the mistake cannot show for this model.
    """
    n = view.n
    for s in range(steps):
        if (s > 0 or reevaluate_first) and view.graph_kind == "radius":
            new = switch_step(active, view.pair_mu(x, y), view.r, view.r_join)
            d = np.where(new & ~active, view.join_d, d)  # a joining pair starts at join_d
            active = new
        edges, sel = graph_at(view, active)
        F = step_function(view.model, n, edges, mutation, scheme)
        if F is None:
            return None
        z = np.asarray(F(np.concatenate([x, y, th, d[sel]]), view.params, dt), dtype=float).reshape(-1)
        x, y, th = z[:n], z[n:2 * n], z[2 * n:3 * n]
        d = d.copy()
        d[sel] = z[3 * n:]
    return x, y, th, d, active


@dataclass(frozen=True)
class Rollout:
    """The reference's fixed-step trajectory at every ``substeps``-th step.

    Attributes
    ----------
    t : ndarray (K+1,)
    x, y, theta : ndarray (K+1, N)
    d : ndarray (K+1, len(pairs))  (NaN where the pair is not an edge)
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    d: np.ndarray


def reference_rollout(view: ScenarioView, scheme: str, dt: float, substeps: int, count: int) -> Rollout:
    """The reference map from the scenario's initial state: ``count`` outputs, ``substeps`` steps apart."""
    n = view.n
    x, y, th = view.x0.copy(), view.y0.copy(), view.theta0.copy()
    active = switch_step(initial_mask(view), view.pair_mu(x, y), view.r, view.r_join) \
        if view.graph_kind == "radius" else initial_mask(view)
    d = np.where(active, view.d0, np.nan)
    rows = [(x, y, th, d)]
    with np.errstate(all="ignore"):  # a coarse step may blow up: the distance is then infinite
        if view.graph_kind != "radius":
            R = rollout_function(view.model, n, view.pairs, scheme, int(substeps), int(count))
            Z = np.asarray(R(np.concatenate([x, y, th, view.d0]), view.params, dt), dtype=float)  # (nz, count)
            for k in range(count):
                z = Z[:, k]
                rows.append((z[:n], z[n:2 * n], z[2 * n:3 * n], z[3 * n:]))
        else:
            for k in range(count):
                x, y, th, d, active = advance(view, "reference", scheme, dt, x, y, th, d, active, substeps,
                                              reevaluate_first=k > 0)
                rows.append((x, y, th, np.where(active, d, np.nan)))
    t = np.arange(count + 1) * (substeps * dt)
    return Rollout(t, *(np.array([r[q] for r in rows]) for q in range(4)))
