"""Samples kept during a run, grouped by candidate list, and their assembly into trajectory arrays."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .metrics import sample_metrics


@dataclass(frozen=True)
class Block:
    """Samples of one stretch of a run on one candidate list.

    Attributes
    ----------
    times : array (B,)
    Z : array (nz, B)
        States, ``nz = 3 N + Mc``.
    masks : bool array (B, Mc)
        Active edges at each sample.
    """

    times: np.ndarray
    Z: np.ndarray
    masks: np.ndarray


@dataclass(frozen=True)
class Segment:
    """The samples taken while one candidate list was in use.

    ``loop`` evaluates the list's per-pair values (``pairs`` (Mc, 2), ``n``, ``m``,
    ``pair_values_many``): a :class:`~flexflock_ref.integrate.ClosedLoop` or a
    :class:`~flexflock_ref.native.topology_kernels.PairLoop`. ``blocks`` grows as the run goes on.
    """

    loop: object
    blocks: list = field(default_factory=list)

    def keep(self, times: np.ndarray, Z: np.ndarray, active: np.ndarray, keep: np.ndarray | None = None):
        """Keep the columns ``keep`` (B,) bool (default all) of ``Z`` (nz, B) at ``times`` (B,)."""
        times = np.asarray(times, dtype=float).reshape(-1)
        cols = np.arange(len(times)) if keep is None else np.flatnonzero(keep)
        if not len(cols):
            return
        masks = np.broadcast_to(np.asarray(active, dtype=bool), (len(cols), len(active))).copy()
        self.blocks.append(Block(times[cols].copy(), Z[:, cols].copy(), masks))


#: per-pair trajectory arrays (NaN where the pair is not an edge)
PAIR_ARRAYS = ("d", "mu", "s", "Dstar", "e")
#: per-sample scalar arrays
SAMPLE_ARRAYS = ("V", "E", "E_asp", "lambda2", "min_mu", "max_mu", "min_dist")


def _pair_keys(pairs: np.ndarray, n: int) -> np.ndarray:
    """Pairs (M, 2) as the integers i n + j (M,) int64."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return pairs[:, 0] * n + pairs[:, 1]


def assemble(segments: list, n: int, p: np.ndarray, d_nom: float) -> dict:
    """Join the segments (each with its own candidate list) into arrays over the pairs ever active.

    Returns the array fields of :class:`~flexflock_ref.trajectory.Trajectory`: t (T,), edges (M, 2),
    active (T, M), d, mu, s, Dstar, e (T, M), x, y, theta (T, N), V, ... (T,).
    """
    parts = []
    for seg in segments:
        if not seg.blocks:
            continue
        Z = np.concatenate([b.Z for b in seg.blocks], axis=1)
        m = sample_metrics(seg.loop, Z, np.concatenate([b.masks for b in seg.blocks]), p, d_nom)
        parts.append((seg.loop, np.concatenate([b.times for b in seg.blocks]), m))
    # a pair (i, j) as the integer i n + j (0 <= i, j < n): sorting the keys sorts the pairs as tuples,
    # and a list's columns are found by one searchsorted (no Python tuple per pair and sample block)
    keys = [_pair_keys(loop.pairs, n) for loop, _t, _m in parts]
    ever = np.unique(np.concatenate([k[m["active"].any(axis=0)] for k, (_c, _t, m) in zip(keys, parts)])
                     if parts else np.zeros(0, dtype=np.int64))
    edges = np.stack([ever // n, ever % n], axis=1).astype(np.int64).reshape(-1, 2)
    T = sum(len(t) for _c, t, _m in parts)
    M = len(edges)
    out = {"t": np.concatenate([t for _c, t, _m in parts]) if parts else np.zeros(0),
           "edges": edges, "active": np.zeros((T, M), dtype=bool)}
    for key in PAIR_ARRAYS:
        out[key] = np.full((T, M), np.nan)
    for key in ("x", "y", "theta"):
        out[key] = np.concatenate([m[key] for _c, _t, m in parts]) if parts else np.zeros((0, n))
    for key in SAMPLE_ARRAYS:
        out[key] = np.concatenate([m[key] for _c, _t, m in parts]) if parts else np.zeros(0)
    row = 0
    for kq, (_loop, t, m) in zip(keys, parts):
        idx = np.minimum(np.searchsorted(ever, kq), max(len(ever) - 1, 0))
        sel = ever[idx] == kq if len(ever) else np.zeros(len(kq), dtype=bool)
        rows = slice(row, row + len(t))
        out["active"][rows, idx[sel]] = m["active"][:, sel]
        for key in PAIR_ARRAYS:
            out[key][rows, idx[sel]] = m[key][:, sel]
        row += len(t)
    return out


@dataclass(frozen=True)
class RunOutcome:
    """What an engine hands back to :func:`flexflock_ref.simulate.simulate`.

    Attributes
    ----------
    segments : list of Segment
    events : list of Event
    status, message : str
    edges0 : int array (M0, 2)
        Initial edge set.
    stats : dict
        Engine counters for the metadata (steps, right-hand sides, rebuilds, method).
    """

    segments: list
    events: list
    status: str
    message: str
    edges0: np.ndarray
    stats: dict
