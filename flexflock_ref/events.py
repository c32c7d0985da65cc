"""Event rules of a run: which conditions are watched, their signed functions, and how a located
event changes the active set (shared by both simulation engines).

Kinds (``mu`` of a candidate pair; thresholds from the scenario):

* ``join``           inactive pair of a radius graph with mu <= r (1 - join_margin) (level-triggered,
                     :func:`flexflock_ref.graph.join_condition`);
* ``range_reached``  active pair whose mu crosses up to r (r - mu goes from > 0 to <= 0);
* ``collision``      active pair whose mu crosses down to ``collision_mu``.

``range_reached`` on a radius graph with ``on_range_reached = "continue"`` is followed by a ``leave``
of that edge (c_ij <= 0: eq. neighbor); ``collision`` with "continue" only records; "stop" ends the
run. A join sets the entering edge's d to ``join_d``. V is evaluated just before and after a switch.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .graph import join_condition
from .metrics import lyapunov
from .trajectory import Event

#: order in which simultaneous events at one time are applied
APPLY_ORDER = {"collision": 0, "range_reached": 1, "join": 2}


@dataclass(frozen=True)
class EventRules:
    """The thresholds and actions of one scenario.

    Attributes
    ----------
    radius : bool
        A radius graph (joins and leaves switch the edge set).
    r, r_join : float
        Range and join threshold (``nan`` where the scenario has no range).
    collision_mu : float
    join_d : float
        d of an entering edge.
    stop_on_range : bool
        ``on_range_reached = "stop"``.
    """

    radius: bool
    r: float
    r_join: float
    collision_mu: float
    join_d: float
    stop_on_range: bool

    @classmethod
    def of(cls, sc) -> EventRules:
        has_r = sc.r is not None
        return cls(radius=sc.graph == "radius", r=float(sc.r) if has_r else math.nan,
                   r_join=float(sc.r_join) if has_r else math.nan, collision_mu=float(sc.collision_mu),
                   join_d=float(sc.join_d_value), stop_on_range=sc.on_range_reached == "stop")

    @property
    def has_range(self) -> bool:
        return not math.isnan(self.r)

    def conditions(self, active: np.ndarray, mu_prev: np.ndarray, mu: np.ndarray) -> dict:
        """Pairs whose condition holds at the columns of ``mu`` (Mc, K) after the column ``mu_prev`` (Mc,).

        Returns {kind: bool (Mc, K)}.
        """
        act = np.asarray(active, dtype=bool)[:, None]
        full = np.concatenate([mu_prev[:, None], mu], axis=1)
        out = {}
        if self.radius:
            out["join"] = join_condition(act, mu, self.r_join)
        if self.has_range:
            g = self.r - full
            out["range_reached"] = act & (g[:, :-1] > 0) & (g[:, 1:] <= 0)
        g = full - self.collision_mu
        out["collision"] = act & (g[:, :-1] > 0) & (g[:, 1:] <= 0)
        return out

    def g(self, kind: str, mu):
        """Signed event function: > 0 before the event, <= 0 at/after it (broadcasts over mu)."""
        return _EVENT_G[kind](self, mu)


_EVENT_G = {"join": lambda rules, m: m - rules.r_join, "range_reached": lambda rules, m: rules.r - m,
            "collision": lambda rules, m: m - rules.collision_mu}


def first_hit(conds: dict) -> int | None:
    """First column where any condition of ``conds`` ({kind: bool (Mc, K)}) holds, or None."""
    hit = None
    for c in conds.values():
        cols = np.flatnonzero(c.any(axis=0)) if c.size else []
        if len(cols):
            hit = cols[0] if hit is None else min(hit, cols[0])
    return None if hit is None else int(hit)


def hits_at(conds: dict, col: int) -> list[tuple[str, int]]:
    """(kind, pair index) of every condition holding in column ``col``."""
    return [(kind, int(q)) for kind, c in conds.items() for q in np.flatnonzero(c[:, col])]


@dataclass(frozen=True)
class Applied:
    """What applying the events located at one time produced.

    Attributes
    ----------
    events : tuple of Event
    z : array (nz,)
        The state after the switch (entering edges' d set to ``join_d``).
    active : bool array (Mc,)
    stop_message : str
        Non-empty when the run must stop here.
    """

    events: tuple
    z: np.ndarray
    active: np.ndarray
    stop_message: str = ""


def _lyapunov(loop, z, p, active) -> float:
    """V at z; the loop's own (active pairs only) evaluation where it has one."""
    own = getattr(loop, "lyapunov", None)
    return own(z, p, active) if own is not None else lyapunov(loop, z, p, active)


def _pval(loop, z, p, q: int) -> float:
    """The potential of candidate pair q at z (the loop's single-pair evaluation where it has one)."""
    own = getattr(loop, "pval_of", None)
    return own(z, p, q) if own is not None else float(loop.pair_values(z, p)["pval"][q])


def apply_events(rules: EventRules, loop, p: np.ndarray, te: float, ze: np.ndarray, active: np.ndarray,
                 fired: list) -> Applied:
    """Apply the events ``fired`` [(kind, pair index)] located at ``te`` with state ``ze`` (nz,).

    ``loop`` gives ``pairs`` (Mc, 2), ``n``, ``mu_many`` and ``pair_values`` (for V). V is evaluated
    in full once, before the first switch; a switch changes it by twice the potential of the entering
    (at its new d) or leaving edge (each undirected edge counts twice in V), so V after each switch is
    that difference added -- equal to a full evaluation up to the order of the sum.
    """
    n = loop.n
    ze, active = ze.copy(), np.asarray(active, dtype=bool).copy()
    mu_e = loop.mu_many(ze.reshape(-1, 1))[:, 0]
    events, stop = [], ""
    V = None
    for kind, q in sorted(fired, key=lambda kq: APPLY_ORDER[kq[0]]):
        pair = tuple(int(v) for v in loop.pairs[q])
        V0 = _lyapunov(loop, ze, p, active) if V is None else V
        V = V0
        if kind == "join":
            active[q] = True
            ze[3 * n + q] = rules.join_d
            V1 = V = V0 + 2.0 * _pval(loop, ze, p, q)
            events.append(Event(te, "join", pair, {"mu": float(mu_e[q]), "threshold": rules.r_join,
                                                   "d": rules.join_d}, V0, V1))
            continue
        events.append(Event(te, kind, pair, {"mu": float(mu_e[q])}, V0, V0))
        if rules.stop_on_range:
            stop = f"{kind} on edge {pair} at t = {te:.10g} (mu = {mu_e[q]:.6g}); on_range_reached = stop"
        elif kind == "range_reached" and rules.radius:
            active[q] = False
            V1 = V = V0 - 2.0 * _pval(loop, ze, p, q)
            events.append(Event(te, "leave", pair, {"mu": float(mu_e[q])}, V0, V1))
    return Applied(tuple(events), ze, active, stop)
