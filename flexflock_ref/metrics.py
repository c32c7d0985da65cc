"""Per-sample quantities of a run: Lyapunov function, deviation energies, per-edge values, graph facts.

Conventions (as in the paper and :mod:`analysis.system`):

* ``V = sum_i P_i + (1/2) sum_i (cos^2 theta_i + sin^2 theta_i)`` with every undirected edge counted
  twice (once in P_i, once in P_j).
* ``E = (1/(|E|+1)) sum_{(i,j) in E} (mu_ij - d_nom)^2`` and ``E_asp`` the same with ``D*_ij``: sums
  over *undirected* active edges, ``|E|`` = their number (the paper's deviation energy formula).
* per-pair arrays are NaN where the pair is not an active edge.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from .graph import GRAPH_TOL, lambda2, min_pair_distance
from .integrate import ClosedLoop

PAIR_KEYS = ("mu", "s", "Dstar", "e", "pval")


def pair_values_many(cl, Z: np.ndarray, p: np.ndarray) -> dict:
    """Per-candidate-pair values at each column of ``Z`` (nz, T): dict of (T, Mc) arrays.

    ``cl``: a :class:`~flexflock_ref.integrate.ClosedLoop` or any object with ``m`` and
    ``pair_values_many`` (the compiled kernels' :class:`~flexflock_ref.native.topology_kernels.PairLoop`).
    """
    T = Z.shape[1]
    if cl.m == 0:
        return {k: np.zeros((T, 0)) for k in PAIR_KEYS}
    return cl.pair_values_many(Z, p)


def lyapunov(cl: ClosedLoop, z: np.ndarray, p: np.ndarray, mask: np.ndarray) -> float:
    """V at one state with the edges of ``mask`` (Mc,)."""
    pv = cl.pair_values(z, p)["pval"]
    th = z[2 * cl.n:3 * cl.n]
    on = mask > 0.5
    return float(2.0 * pv[on].sum() + 0.5 * np.sum(np.cos(th) ** 2 + np.sin(th) ** 2))


@lru_cache(maxsize=8)
def _upper_pairs(n: int) -> tuple:
    """``np.triu_indices(n, 1)``, read-only (kept: assemble asks once per candidate list, same n)."""
    i, j = np.triu_indices(n, 1)
    i.flags.writeable = j.flags.writeable = False
    return i, j


def min_distances(x: np.ndarray, y: np.ndarray, dense_max_n: int = GRAPH_TOL.dense_min_dist_max_n) -> np.ndarray:
    """Smallest physical distance over all pairs at each sample, x and y (T, N) -> (T,).

    Dense pairwise differences up to ``dense_max_n`` agents (vectorised over samples), a cKDTree per
    sample above (:class:`~flexflock_ref.graph.GraphTolerances`).
    """
    T, n = x.shape
    if n < 2:
        return np.full(T, np.nan)
    if n <= dense_max_n:
        i, j = _upper_pairs(n)
        return np.hypot(x[:, j] - x[:, i], y[:, j] - y[:, i]).min(axis=1)
    return np.array([min_pair_distance(np.stack([x[k], y[k]], axis=1)) for k in range(T)])


def sample_metrics(cl: ClosedLoop, Z: np.ndarray, masks: np.ndarray, p: np.ndarray, d_nom: float) -> dict:
    """Metrics at each column of ``Z`` (nz, T) with activity ``masks`` (T, Mc) bool.

    Returns a dict with x, y, theta (T, N); active (T, Mc) bool; d, mu, s, Dstar, e (T, Mc), NaN where
    inactive; V, E, E_asp, lambda2, min_mu, max_mu, min_dist (T,).
    """
    n, T = cl.n, Z.shape[1]
    x, y, th = Z[:n].T, Z[n:2 * n].T, Z[2 * n:3 * n].T
    dvals = Z[3 * n:].T
    pv = pair_values_many(cl, Z, p)
    act = np.asarray(masks, dtype=bool).reshape(T, cl.m)
    nan = np.where(act, 1.0, np.nan)
    out = {"x": x, "y": y, "theta": th, "active": act, "d": dvals * nan}
    for k in ("mu", "s", "Dstar", "e"):
        out[k] = pv[k] * nan
    n_edges = act.sum(axis=1)
    pval = np.where(act, pv["pval"], 0.0)
    out["V"] = 2.0 * pval.sum(axis=1) + 0.5 * np.sum(np.cos(th) ** 2 + np.sin(th) ** 2, axis=1)
    dev = np.where(act, (pv["mu"] - d_nom) ** 2, 0.0)
    dev_asp = np.where(act, (pv["mu"] - pv["Dstar"]) ** 2, 0.0)
    out["E"] = dev.sum(axis=1) / (n_edges + 1)
    out["E_asp"] = dev_asp.sum(axis=1) / (n_edges + 1)
    with np.errstate(all="ignore"):
        mu_act = np.where(act, pv["mu"], np.nan)
        has = n_edges > 0
        out["min_mu"] = np.where(has, np.nanmin(np.where(has[:, None], mu_act, 0.0), axis=1), np.nan)
        out["max_mu"] = np.where(has, np.nanmax(np.where(has[:, None], mu_act, 0.0), axis=1), np.nan)
    # lambda_2 changes only when the edge set does: compute once per distinct set
    lam2 = np.empty(T)
    cache: dict = {}
    for k in range(T):
        key = act[k].tobytes()
        if key not in cache:
            cache[key] = lambda2(n, cl.pairs[act[k]])
        lam2[k] = cache[key]
    out["lambda2"] = lam2
    out["min_dist"] = min_distances(x, y)
    return out
