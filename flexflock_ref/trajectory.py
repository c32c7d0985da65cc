"""Result objects of a simulation: :class:`Trajectory` and its :class:`Event` records (frozen)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

EVENT_KINDS = ("join", "leave", "range_reached", "collision")
STATUSES = ("ok", "failed", "stopped")


@dataclass(frozen=True)
class Event:
    """One located switch or threshold crossing.

    Attributes
    ----------
    time : float
        Located to the simulator's ``event_time_tol``.
    kind : str
        "join" | "leave" | "range_reached" | "collision".
    pair : tuple (i, j), i < j
    values : dict
        What was measured at the event: ``mu`` (and ``threshold``, ``d`` for joins).
    V_before, V_after : float
        Lyapunov function just before and just after the switch (equal for non-switching events).
        V jumps at a join by twice the entering edge's potential -- recorded, not hidden.
    """

    time: float
    kind: str
    pair: tuple
    values: dict
    V_before: float
    V_after: float

    def as_dict(self) -> dict:
        return {"time": self.time, "kind": self.kind, "pair": list(self.pair), "values": dict(self.values),
                "V_before": self.V_before, "V_after": self.V_after}


@dataclass(frozen=True)
class Trajectory:
    """A sampled closed-loop run.

    Shapes: T samples, N agents, M pairs that were ever edges (``edges`` (M, 2), sorted, i < j).

    t (T,); x, y, theta (T, N); active (T, M) bool; d, mu, s, Dstar, e (T, M), NaN where the pair is
    not an edge; V, E, E_asp, lambda2, min_mu, max_mu, min_dist (T,).

    ``E = (1/(|E|+1)) sum_edges (mu - d_nom)^2`` and ``E_asp`` the same with D*: sums over undirected
    active edges, |E| their number (the paper's deviation energy). ``V`` is system.V (each undirected
    edge counted twice, plus N/2). ``status`` is "ok", "failed" (integrator failure or non-finite
    state: the samples up to the failure are kept) or "stopped" (an event with on_range_reached =
    "stop"). ``meta`` holds the resolved scenario, hypothesis facts, tolerances, versions, seed,
    model key.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    edges: np.ndarray
    active: np.ndarray
    d: np.ndarray
    mu: np.ndarray
    s: np.ndarray
    Dstar: np.ndarray
    e: np.ndarray
    V: np.ndarray
    E: np.ndarray
    E_asp: np.ndarray
    lambda2: np.ndarray
    min_mu: np.ndarray
    max_mu: np.ndarray
    min_dist: np.ndarray
    status: str
    message: str
    events: list = field(default_factory=list)
    meta: dict = field(default_factory=dict)

    ARRAYS = ("t", "x", "y", "theta", "edges", "active", "d", "mu", "s", "Dstar", "e", "V", "E", "E_asp",
              "lambda2", "min_mu", "max_mu", "min_dist")

    @property
    def n(self) -> int:
        return self.x.shape[1]

    def final_state(self) -> np.ndarray:
        """[x, y, theta] at the last sample, shape (3N,)."""
        return np.concatenate([self.x[-1], self.y[-1], self.theta[-1]])

    def arrays(self) -> dict:
        return {k: getattr(self, k) for k in self.ARRAYS}
