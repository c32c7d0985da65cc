"""Graph bookkeeping: gradient points, edge sets, neighbour search, Laplacian lambda_2.

mu_ij is a Euclidean distance between the gradient points X_i = grad J(x_i, y_i), so every
"which pairs are within r" question is a fixed-radius search in X-space: a ``cKDTree`` on the
(N, 2) array of X_i answers it in O(N log N) instead of O(N^2).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # SciPy's parts are imported where they are used: a small scenario needs none of them
    import scipy.sparse as sps

    from analysis.model import Model


@dataclass(frozen=True)
class GraphTolerances:
    """Named choices of the graph computations.

    ``dense_lambda2_max_n``: up to this N, lambda_2 comes from a dense ``numpy.linalg.eigvalsh``; above, from
    sparse shift-invert ``eigsh`` near ``lambda2_shift`` (just below 0, so the factorisation of the
    singular Laplacian exists). ``all_pairs_max``: up to this many pairs, every pair is a candidate
    (no neighbour list to refresh). ``skin``: candidate radius is r (1 + skin) in X-space.
    ``union_find_max_edges``: up to this many edges connectivity is a union-find in Python (cheaper
    than building a sparse matrix), above it scipy's ``connected_components``.
    ``dense_min_dist_max_n``: up to this N the smallest pair distance of every sample comes from
    dense pairwise differences (vectorised over samples), above from a cKDTree per sample.
    """

    dense_lambda2_max_n: int = 300
    all_pairs_max: int = 2000
    skin: float = 0.3
    lambda2_shift: float = -1e-3
    union_find_max_edges: int = 200
    dense_min_dist_max_n: int = 200


GRAPH_TOL = GraphTolerances()


@lru_cache(maxsize=64)
def _field_map(model: Model, n: int):
    from analysis.lowered import kernels_of  # CasADi: not needed to refuse a malformed scenario
    return kernels_of(model).field.map(n)


def gradient_points(field: Model | str, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """X_i = grad J(x_i, y_i) from the generated field kernel, shape (N, 2).

    ``field``: the scenario's model (``sc.model``), or a field specification string (kept for old
    callers: resolved through the per-process model cache
    :func:`flexflock_ref.models.model_of`, so the field is not rebuilt per call).
    """
    if isinstance(field, str):
        from .models import model_of
        field = model_of(field, "asp", "quadratic")
    n = len(x)
    X, _H = _field_map(field, n)(np.asarray(x, float).reshape(1, -1), np.asarray(y, float).reshape(1, -1))
    return np.asarray(X, dtype=float).reshape(2, n).T


def all_pairs(n: int) -> np.ndarray:
    """Every pair (i, j), i < j, in lexicographic order, shape (n (n-1) / 2, 2)."""
    i, j = np.triu_indices(n, 1)
    return np.stack([i, j], axis=1).astype(np.int64)


def pairs_within(X: np.ndarray, radius: float) -> np.ndarray:
    """Pairs (i < j) with ||X_j - X_i|| < radius, sorted, shape (M, 2) (cKDTree, O(N log N))."""
    from scipy.spatial import cKDTree
    pr = cKDTree(X).query_pairs(radius, output_type="ndarray")
    if len(pr) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    i = np.minimum(pr[:, 0], pr[:, 1]).astype(np.int64)
    j = np.maximum(pr[:, 0], pr[:, 1]).astype(np.int64)
    dx, dy = X[j, 0] - X[i, 0], X[j, 1] - X[i, 1]
    keep = np.sqrt(dx * dx + dy * dy) < radius  # (norm's arithmetic) query_pairs uses <=; the neighbour set is strict
    # sorted as (i, j) tuples through the key i n + j (unique): one integer argsort, not a lexsort
    i, j = i[keep], j[keep]
    order = np.argsort(i * len(X) + j)
    return np.stack([i[order], j[order]], axis=1)


# ---- the switching rule of a radius graph (eq. neighbor, with the join margin) ---------------------
# One definition for the simulator and the oracle: a pair joins when mu <= r_join = r (1 - join_margin)
# (level-triggered) and an edge leaves when mu >= r (c_ij = r - mu_ij <= 0). Arrays broadcast.

def join_condition(active: np.ndarray, mu: np.ndarray, r_join: float) -> np.ndarray:
    """Inactive pairs that join at gradient difference ``mu``."""
    return ~active & (mu <= r_join)


def leave_condition(active: np.ndarray, mu: np.ndarray, r: float) -> np.ndarray:
    """Active edges that leave at gradient difference ``mu`` (out of range: c_ij <= 0)."""
    return active & (mu >= r)


def switch_step(active: np.ndarray, mu: np.ndarray, r: float, r_join: float) -> np.ndarray:
    """The active set after one application of the rule (hysteresis: r_join < r)."""
    return (active & ~leave_condition(active, mu, r)) | join_condition(active, mu, r_join)


def initial_edges(sc, X: np.ndarray) -> list:
    """Edge set at t0 as sorted (i, j): complete, the given list, or mu_ij < r (1 - join_margin)."""
    n = len(X)
    if sc.graph == "complete":
        return [tuple(map(int, p)) for p in all_pairs(n)]
    if sc.graph == "edges":
        return list(sc.edges)
    return [tuple(map(int, p)) for p in pairs_within(X, sc.r_join)]


def _connected_small(n: int, edges: np.ndarray) -> bool:
    """Union-find over the edge list (exact; cheaper than building a sparse matrix for small graphs)."""
    parent = list(range(n))

    def root(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    comps = n
    for i, j in edges.tolist():
        ri, rj = root(i), root(j)
        if ri != rj:
            parent[ri] = rj
            comps -= 1
    return comps == 1


def is_connected(n: int, edges: np.ndarray, tol: GraphTolerances = GRAPH_TOL) -> bool:
    """True when the undirected graph on n vertices with ``edges`` (M, 2) is connected."""
    if n <= 1:
        return True
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if len(edges) <= tol.union_find_max_edges:
        return _connected_small(n, edges)
    import scipy.sparse as sps
    import scipy.sparse.csgraph as csg
    A = sps.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    ncomp, _ = csg.connected_components(A, directed=False)
    return ncomp == 1


def laplacian(n: int, edges: np.ndarray) -> sps.csr_matrix:
    import scipy.sparse as sps
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    A = sps.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    A = (A + A.T).tocsr()
    return (sps.diags(np.asarray(A.sum(axis=1)).ravel()) - A).tocsr()


def lambda2(n: int, edges: np.ndarray, tol: GraphTolerances = GRAPH_TOL) -> float:
    """Second-smallest Laplacian eigenvalue (algebraic connectivity); 0 iff disconnected.

    Dense (n <= ``dense_lambda2_max_n``): the eigenvalue itself decides connectivity. A connected graph
    has lambda_2 >= 4 / (n diam) >= 4 / (n (n - 1)) (Mohar 1991), a disconnected one lambda_2 = 0, and
    LAPACK's symmetric eigensolver is backward stable (error about n eps ||L||, below 1e-10 here): a
    computed value above half the bound is a connected graph's, one below a thousandth of that a
    disconnected graph's (0 returned, exactly); between the two (never for a backward-stable result)
    the edges are searched (:func:`is_connected`). Sparse (above): connectivity first, then shift-invert
    ``eigsh`` with a symmetric fill-reducing ordering of the factorisation.
    """
    if n < 2:
        return 0.0
    if n <= tol.dense_lambda2_max_n:
        e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        L = np.zeros((n, n))
        np.add.at(L, (e[:, 0], e[:, 1]), -1.0)
        np.add.at(L, (e[:, 1], e[:, 0]), -1.0)
        L[np.diag_indices(n)] = -L.sum(axis=1)
        lam = float(np.linalg.eigvalsh(L)[1])  # numpy's LAPACK: no SciPy import for a small graph
        bound = 4.0 / (n * (n - 1))
        if lam >= 0.5 * bound:
            return lam
        if lam <= 5e-4 * bound or not is_connected(n, e, tol):
            return 0.0  # exact: a disconnected graph has a repeated zero eigenvalue
        return lam
    if not is_connected(n, edges, tol):
        return 0.0  # exact: a disconnected graph has a repeated zero eigenvalue
    import scipy.sparse as sps
    from scipy.sparse.linalg import LinearOperator, eigsh, splu
    L = laplacian(n, edges).tocsc()
    # the factorisation eigsh would make itself, with the ordering for symmetric matrices (MMD on
    # A^T + A, diagonal pivots): faster on these Laplacians than its default COLAMD
    shifted = (L - tol.lambda2_shift * sps.identity(n, format="csc")).tocsc()
    lu = splu(shifted, permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
    op = LinearOperator((n, n), matvec=lu.solve, dtype=float)
    vals = eigsh(L, k=2, sigma=tol.lambda2_shift, which="LM", OPinv=op, return_eigenvectors=False)
    return float(np.sort(vals)[1])


def min_pair_distance(P: np.ndarray) -> float:
    """Smallest physical distance over all pairs of the (N, 2) points (cKDTree nearest neighbour)."""
    if len(P) < 2:
        return float("nan")
    from scipy.spatial import cKDTree
    dist, _ = cKDTree(P).query(P, k=2)
    return float(dist[:, 1].min())
