"""Candidate pairs of a run: every pair, the given edges, or a Verlet list on a large radius graph.

A Verlet list holds the pairs within r (1 + skin) in X-space (cKDTree) plus the active edges. It is
valid while no agent's X has moved by skin r / 2 since it was built: no pair can then reach r from
outside the list.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .graph import GRAPH_TOL, GraphTolerances, all_pairs, pairs_within


@dataclass(frozen=True)
class CandidateList:
    """One candidate list.

    Attributes
    ----------
    pairs : int64 array (Mc, 2), i < j, sorted
    X_build : array (N, 2) or None
        Gradient points when a Verlet list was built (None: the list never goes stale).
    built_t : float
    """

    pairs: np.ndarray
    X_build: np.ndarray | None = None
    built_t: float = 0.0

    @property
    def verlet(self) -> bool:
        return self.X_build is not None

    def stale_column(self, X: np.ndarray, r: float, tol: GraphTolerances = GRAPH_TOL) -> int | None:
        """First of the gradient-point sets ``X`` (K, N, 2) where some X_i moved more than skin r / 2."""
        if self.X_build is None:
            return None
        disp = np.linalg.norm(X - self.X_build[None], axis=2).max(axis=1)
        bad = np.flatnonzero(disp > 0.5 * tol.skin * r)
        return int(bad[0]) if bad.size else None


def uses_verlet(sc, tol: GraphTolerances = GRAPH_TOL) -> bool:
    """A radius graph with more pairs than ``all_pairs_max`` gets a Verlet list."""
    return sc.graph == "radius" and sc.n * (sc.n - 1) // 2 > tol.all_pairs_max


def build_candidates(sc, X: np.ndarray, active_pairs: np.ndarray, t: float,
                     tol: GraphTolerances = GRAPH_TOL) -> CandidateList:
    """The candidate list of ``sc`` at gradient points ``X`` (N, 2) with the active edges ``active_pairs``."""
    if sc.graph == "complete":
        return CandidateList(all_pairs(sc.n))
    if sc.graph == "edges":
        return CandidateList(np.asarray(sc.edges, dtype=np.int64).reshape(-1, 2))
    if not uses_verlet(sc, tol):
        return CandidateList(all_pairs(sc.n))
    near = pairs_within(X, sc.r * (1.0 + tol.skin))
    both = np.concatenate([near, np.asarray(active_pairs, dtype=np.int64).reshape(-1, 2)])
    # sorted unique rows through the key i n + j (j < n): the same rows in the same (lexicographic)
    # order as np.unique(axis=0), by one sort and a comparison of neighbours (np.unique(axis=0) sorts
    # structured rows, and numpy's hashing unique of the keys is slower still)
    keys = np.sort(both[:, 0] * sc.n + both[:, 1])
    keys = keys[np.concatenate([[True], keys[1:] != keys[:-1]])] if len(keys) else keys
    allp = np.stack([keys // sc.n, keys % sc.n], axis=1).astype(np.int64)
    return CandidateList(allp, X.copy(), float(t))


def carry_over(old_pairs: np.ndarray, d: np.ndarray, active: np.ndarray, new_pairs: np.ndarray,
               join_d: float) -> tuple[np.ndarray, np.ndarray]:
    """d (Mc',) and active (Mc',) on ``new_pairs``, carried over by pair from ``old_pairs``.

    Pairs new to the list get d = ``join_d`` and are inactive.
    """
    old = np.asarray(old_pairs, dtype=np.int64).reshape(-1, 2)
    new = np.asarray(new_pairs, dtype=np.int64).reshape(-1, 2)
    dv = np.full(len(new), float(join_d))
    act = np.zeros(len(new), dtype=bool)
    if len(old) == 0 or len(new) == 0:
        return dv, act
    # a pair's key i * base + j (unique for i, j < base), matched by binary search (no Python loop per pair)
    base = int(max(old.max(), new.max())) + 1
    ko, kn = old[:, 0] * base + old[:, 1], new[:, 0] * base + new[:, 1]
    order = np.argsort(ko, kind="stable")
    pos = np.minimum(np.searchsorted(ko[order], kn), len(ko) - 1)
    src = order[pos]
    hit = ko[src] == kn
    dv[hit] = np.asarray(d, dtype=float)[src[hit]]
    act[hit] = np.asarray(active, dtype=bool)[src[hit]]
    return dv, act
