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
    :class:`~flexflock_ref.topology_kernels.PairLoop`. ``blocks`` grows as the run goes on.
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
    ever = set()
    for loop, _t, m in parts:
        ever.update(map(tuple, loop.pairs[m["active"].any(axis=0)].tolist()))
    edges = np.array(sorted(ever), dtype=np.int64).reshape(-1, 2)
    col = {e: k for k, e in enumerate(map(tuple, edges.tolist()))}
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
    for loop, t, m in parts:
        idx = np.array([col.get(tuple(q), -1) for q in loop.pairs.tolist()], dtype=np.int64)
        sel = idx >= 0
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
