"""The event-driven simulation loop: CVODES between events, located switches, failures kept.

Outline. The output times are refined into a *detection grid* (``detect_substeps`` points per
output interval). CVODES integrates blocks of detection points in one call (whole interval in C++).
At every detection point the event conditions are evaluated on the candidate pairs:

* ``join``           inactive pair of a radius graph with mu <= r (1 - join_margin) (level-triggered);
* ``range_reached``  active pair whose mu crosses up to r (r - mu goes from > 0 to <= 0);
* ``collision``      active pair whose mu crosses down to ``collision_mu``.

The first detection interval containing a condition is re-integrated densely (``locate_substeps``
points), the first sub-interval with a condition is bracketed and the crossing time is found by
Brent's method on the event function of the re-integrated state (each evaluation a fresh CVODES run
from the bracket's left end at the scenario's tolerances), to ``event_time_tol``. The state at the
located time becomes the new initial state; a join sets the entering edge's d to ``join_d``.
V is evaluated just before and just after every switch. ``range_reached`` on a radius graph with
``on_range_reached = "continue"`` is followed by a ``leave`` of that edge (c_ij <= 0: eq. neighbor);
``collision`` with "continue" only records. "stop" ends the run with status "stopped".

Large radius graphs use a Verlet-style candidate list: the pairs within r (1 + skin) in X-space
(cKDTree) plus the active edges, refreshed at a detection point before any agent's X has moved by
skin r / 2 since the list was built (so no pair can reach r from outside the list in between).
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import brentq

from flexflock_base import provenance

from .graph import GRAPH_TOL, all_pairs, initial_edges, is_connected, join_condition, pairs_within
from .integrate import ClosedLoop, IntegratorOptions, closed_loop
from .metrics import lyapunov, sample_metrics
from .progress import make_progress
from .scenario import Scenario
from .trajectory import Event, Trajectory


@dataclass(frozen=True)
class SimTolerances:
    """Named numerical choices of the event loop.

    Attributes
    ----------
    detect_substeps : int
        Event conditions are checked this many times per output interval (a pair that enters and
        leaves a threshold between two checks is missed: refine if that matters).
    locate_substeps : int
        Points of the dense re-integration of a bracketing detection interval.
    event_time_tol : float
        Absolute tolerance of located event times (Brent's ``xtol``).
    max_block_values : int
        At most this many floats (state size x points) are produced by one CVODES call (memory bound).
    max_events : int
        A run with more located events than this fails (guard against chattering).
    """

    detect_substeps: int = 4
    locate_substeps: int = 16
    event_time_tol: float = 1e-10
    max_block_values: int = 4_000_000
    max_events: int = 100_000


SIM_TOL = SimTolerances()


class _Failure(Exception):
    pass


class _Run:
    """Mutable state of one simulation (internal)."""

    def __init__(self, sc: Scenario, tout: np.ndarray, opts: IntegratorOptions, tol: SimTolerances):
        self.sc, self.tol, self.opts = sc, tol, opts
        self.model = sc.model
        self.p = sc.params
        self.n = sc.n
        self.radius = sc.graph == "radius"
        self.verlet = self.radius and self.n * (self.n - 1) // 2 > GRAPH_TOL.all_pairs_max
        self.events: list[Event] = []
        self.segments: list = []   # [ClosedLoop, state blocks (nz, B), mask blocks (B, Mc), time blocks (B,)]
        self.status, self.message = "ok", ""
        self.t, self.built_t, self.cap = 0.0, None, None   # cap: max step while the Verlet list is stale
        self.block_len = 1                                 # detection points of the next block (see _block)
        # detection grid: every output interval split into detect_substeps pieces (t = 0 first)
        starts = np.concatenate([[0.0], tout])
        starts = starts[np.concatenate([[True], np.diff(starts) > 0])]
        S = tol.detect_substeps
        frac = np.arange(1, S + 1) / S
        fine = starts[:-1, None] + (starts[1:] - starts[:-1])[:, None] * frac[None, :]
        fine[:, -1] = starts[1:]  # output times exactly, not rounded sums
        self.tf = np.concatenate([[0.0], fine.reshape(-1)])
        self.record = np.isin(self.tf, tout)
        # initial state
        x, y, th = (np.asarray(v, float) for v in (sc.x, sc.y, sc.theta))
        from .graph import gradient_points
        X0 = gradient_points(sc.field, x, y)
        e0 = np.asarray(initial_edges(sc, X0), dtype=np.int64).reshape(-1, 2)
        self.edges0 = e0
        d0 = np.full(len(e0), sc.d_nom) if sc.d0 is None else np.broadcast_to(np.asarray(sc.d0, float), (len(e0),))
        dmap = {tuple(e): float(v) for e, v in zip(e0.tolist(), d0)}
        cand = self._candidates(X0, e0)
        self._new_loop(cand)
        act = np.array([tuple(q) in dmap for q in cand.tolist()], dtype=bool)
        dv = np.array([dmap.get(tuple(q), sc.join_d_value) for q in cand.tolist()])
        self.z = np.concatenate([x, y, th, dv])
        self.active = act
        self.t = 0.0

    # ---- candidate pairs --------------------------------------------------------------------------
    def _candidates(self, X: np.ndarray, active_pairs: np.ndarray) -> np.ndarray:
        sc = self.sc
        if sc.graph == "complete":
            return all_pairs(self.n)
        if sc.graph == "edges":
            return np.asarray(sc.edges, dtype=np.int64)
        if not self.verlet:
            return all_pairs(self.n)
        near = pairs_within(X, sc.r * (1.0 + GRAPH_TOL.skin))
        allp = np.unique(np.concatenate([near, active_pairs.reshape(-1, 2)]), axis=0)
        self.X_build, self.built_t = X.copy(), self.t
        return allp

    def _new_loop(self, cand: np.ndarray):
        if self.segments:
            # a refreshed Verlet list is never seen again: keep it out of the shared cache, and free the
            # integrators of the one it replaces (its metrics functions are still needed by _assemble)
            self.segments[-1][0].release_integrators()
            self.cl = ClosedLoop(self.model, self.n, cand, self.opts)
        else:
            self.cl = closed_loop(self.model, self.n, cand, self.opts)
        self.segments.append([self.cl, [], [], []])

    def _rebuild(self, z: np.ndarray):
        """Refresh the candidate list at state z, carrying d and the active set over by pair."""
        old = self.cl
        keep = {tuple(q): (float(z[3 * self.n + k]), bool(self.active[k])) for k, q in enumerate(old.pairs.tolist())}
        X = old.X_many(z.reshape(-1, 1))[0]
        act_pairs = old.pairs[self.active]
        cand = self._candidates(X, act_pairs)
        self._new_loop(cand)
        dv = np.array([keep.get(tuple(q), (self.sc.join_d_value, False))[0] for q in cand.tolist()])
        self.active = np.array([keep.get(tuple(q), (0.0, False))[1] for q in cand.tolist()], dtype=bool)
        self.z = np.concatenate([z[:3 * self.n], dv])

    # ---- integration ------------------------------------------------------------------------------
    def _integrate(self, z0, dt, n_out):
        try:
            Z = self.cl.integrate(z0, self.p, self.active.astype(float), dt, n_out)
        except RuntimeError as exc:
            raise _Failure(f"CVODES failed: {str(exc).strip().splitlines()[-1][:300]}") from None
        return Z

    def _shorten(self, dt: float):
        """Cap the next steps at half of ``dt`` (Verlet list stale within one detection interval)."""
        self.cap = 0.5 * dt
        if self.cap <= 1e-12 * max(1.0, self.tf[-1]):
            raise _Failure(f"the candidate list goes stale within {dt:.3g} time units at t = {self.t:.10g} "
                           "(gradient points move too fast)")

    def _block(self, k0: int) -> tuple[np.ndarray, np.ndarray]:
        """Integrate from (self.t, self.z) to detection points k0+1..; returns (times, Z (nz, B)).

        With a step cap (see :meth:`_shorten`) the block may be one point short of ``tf[k0 + 1]``.
        """
        tf = self.tf
        if self.cap is not None:
            if self.t + self.cap < tf[k0 + 1]:
                return np.array([self.t + self.cap]), self._integrate(self.z, self.cap, 1)
            self.cap = None
        if not math.isclose(self.t, tf[k0], rel_tol=0, abs_tol=1e-14 * max(1.0, tf[-1])):
            times = tf[k0 + 1:k0 + 2]
            return times, self._integrate(self.z, times[0] - self.t, 1)
        h = tf[k0 + 1] - tf[k0]
        bmax = max(1, self.tol.max_block_values // self.cl.nz)
        # the uniform stretch of the grid from k0 (vectorised: the grid can have 10^5 points)
        steps = np.diff(tf[k0:k0 + bmax + 1])
        off = np.flatnonzero(np.abs(steps - h) > 1e-9 * h)
        n_uni = int(off[0]) if off.size else len(steps)
        n_uni = max(1, n_uni)
        if k0 == 0 and not self.radius:
            # the first block of a static graph is the whole stretch: a run without events is one
            # CVODES call, and the integrator for this length is cached with the closed loop
            k1 = k0 + n_uni
        else:
            # block lengths are powers of two (each length is its own CVODES integrator, built once and
            # cached) and grow by doubling while no event interrupts them: everything integrated past an
            # event is discarded, so a run with frequent switches must not integrate far ahead
            k1 = k0 + min(self.block_len, 1 << math.floor(math.log2(n_uni)))
        times = tf[k0 + 1:k1 + 1]
        return times, self._integrate(self.z, times[-1] - self.t, len(times))

    # ---- event conditions -------------------------------------------------------------------------
    def _conditions(self, mu_prev: np.ndarray, mu: np.ndarray) -> dict:
        """Pairs whose condition holds at mu (Mc, K) given the previous column mu_prev (Mc,).

        Returns {kind: bool (Mc, K)}.
        """
        sc, act = self.sc, self.active[:, None]
        full = np.concatenate([mu_prev[:, None], mu], axis=1)
        out = {}
        if self.radius:
            out["join"] = join_condition(act, mu, sc.r_join)
        if sc.r is not None:
            g = sc.r - full
            out["range_reached"] = act & (g[:, :-1] > 0) & (g[:, 1:] <= 0)
        g = full - sc.collision_mu
        out["collision"] = act & (g[:, :-1] > 0) & (g[:, 1:] <= 0)
        return out

    def _first_hit(self, conds: dict, K: int) -> int | None:
        hit = None
        for c in conds.values():
            cols = np.flatnonzero(c.any(axis=0)) if c.size else []
            if len(cols):
                hit = cols[0] if hit is None else min(hit, cols[0])
        return None if hit is None else int(hit)

    def _verlet_stale(self, Z: np.ndarray) -> int | None:
        """First column where some X moved more than skin r / 2 since the candidate list was built."""
        if not self.verlet:
            return None
        X = self.cl.X_many(Z)
        disp = np.linalg.norm(X - self.X_build[None], axis=2).max(axis=1)
        bad = np.flatnonzero(disp > 0.5 * GRAPH_TOL.skin * self.sc.r)
        return int(bad[0]) if bad.size else None

    def _event_g(self, kind: str, mu: float) -> float:
        """Signed event function: > 0 before the event, <= 0 at/after it."""
        sc = self.sc
        return {"join": lambda m: m - sc.r_join, "range_reached": lambda m: sc.r - m,
                "collision": lambda m: m - sc.collision_mu}[kind](mu)

    def _locate(self, ta: float, za: np.ndarray, tb: float) -> tuple[float, np.ndarray, list]:
        """Earliest event in (ta, tb]: time, state there, list of (kind, pair index)."""
        L = self.tol.locate_substeps
        Z = self._integrate(za, tb - ta, L)
        mu_a = self.cl.mu_many(za.reshape(-1, 1))[:, 0]
        conds = self._conditions(mu_a, self.cl.mu_many(Z))
        k = self._first_hit(conds, L)
        if k is None:   # the coarse detection saw it but the fine grid does not (rounding): take tb
            k = L - 1
        hs = (tb - ta) / L
        ta2 = ta + k * hs
        za2 = za if k == 0 else Z[:, k - 1]
        tb2 = ta + (k + 1) * hs
        hits = [(kind, int(q)) for kind, c in conds.items() for q in np.flatnonzero(c[:, k])]
        if not hits:
            return tb, Z[:, -1], []

        states = {}  # t -> state integrated from (ta2, za2): Brent re-evaluates the bracket ends

        def z_at(t):
            if t <= ta2:
                return za2
            hit = states.get(t)
            if hit is None:
                hit = states[t] = self._integrate(za2, t - ta2, 1)[:, 0]
            return hit

        def g_at(t, kind, q):
            return self._event_g(kind, float(self.cl.mu_many(z_at(t).reshape(-1, 1))[q, 0]))

        best = None
        for kind, q in hits:
            ga, gb = g_at(ta2, kind, q), g_at(tb2, kind, q)
            if ga > 0 and gb <= 0:
                root = brentq(lambda t, kind=kind, q=q: g_at(t, kind, q), ta2, tb2, xtol=self.tol.event_time_tol)
            else:
                root = tb2
            best = root if best is None else min(best, root)
        te = best
        ze = z_at(te).copy()
        # make sure the located point is on the event side (Brent returns either bracket end)
        for _ in range(4):
            mu_e = self.cl.mu_many(ze.reshape(-1, 1))[:, 0]
            fired = [(kind, q) for kind, q in hits if self._event_g(kind, float(mu_e[q])) <= 0]
            if fired or te >= tb2:
                break
            te = min(tb2, te + self.tol.event_time_tol)
            ze = z_at(te).copy()
        if not fired:
            te, ze = tb2, (Z[:, k])
            mu_e = self.cl.mu_many(ze.reshape(-1, 1))[:, 0]
            fired = [(kind, q) for kind, q in hits if self._event_g(kind, float(mu_e[q])) <= 0]
        return te, ze, fired

    def _apply(self, te: float, ze: np.ndarray, fired: list) -> bool:
        """Apply located events at te; returns False if the run must stop."""
        sc, cl = self.sc, self.cl
        mu_e = cl.mu_many(ze.reshape(-1, 1))[:, 0]
        go_on = True
        order = {"collision": 0, "range_reached": 1, "join": 2}
        for kind, q in sorted(fired, key=lambda kq: order[kq[0]]):
            pair = tuple(int(v) for v in cl.pairs[q])
            V0 = lyapunov(cl, ze, self.p, self.active)
            if kind == "join":
                self.active[q] = True
                ze[3 * self.n + q] = sc.join_d_value
                V1 = lyapunov(cl, ze, self.p, self.active)
                self.events.append(Event(te, "join", pair, {"mu": float(mu_e[q]), "threshold": sc.r_join,
                                                            "d": sc.join_d_value}, V0, V1))
                continue
            self.events.append(Event(te, kind, pair, {"mu": float(mu_e[q])}, V0, V0))
            if sc.on_range_reached == "stop":
                go_on = False
                self.status = "stopped"
                self.message = f"{kind} on edge {pair} at t = {te:.10g} (mu = {mu_e[q]:.6g}); on_range_reached = stop"
            elif kind == "range_reached" and self.radius:
                self.active[q] = False
                V1 = lyapunov(cl, ze, self.p, self.active)
                self.events.append(Event(te, "leave", pair, {"mu": float(mu_e[q])}, V0, V1))
        if len(self.events) > self.tol.max_events:
            raise _Failure(f"more than {self.tol.max_events} events (chattering?)")
        self.z, self.t = ze, te
        return go_on

    def _store(self, t: float, z: np.ndarray):
        self._store_block(np.array([t]), z.reshape(-1, 1), np.array([True]))

    def _store_block(self, times: np.ndarray, Z: np.ndarray, keep: np.ndarray):
        """Keep the columns ``keep`` (B,) bool of a block ``Z`` (nz, B) at ``times`` (B,)."""
        if not keep.any():
            return
        seg = self.segments[-1]
        cols = np.flatnonzero(keep)
        seg[1].append(Z[:, cols].copy())
        seg[2].append(np.broadcast_to(self.active, (len(cols), len(self.active))).copy())
        seg[3].append(np.asarray(times)[cols])

    # ---- main loop --------------------------------------------------------------------------------
    def run(self, progress) -> None:
        tf, rec = self.tf, self.record
        if rec[0]:
            self._store(0.0, self.z)
        k = 0  # index of the last detection point at or before self.t
        while k < len(tf) - 1:
            # level-triggered joins at the current state (simultaneous joins, or right after a switch)
            if self.radius:
                mu_now = self.cl.mu_many(self.z.reshape(-1, 1))[:, 0]
                now = np.flatnonzero(join_condition(self.active, mu_now, self.sc.r_join))
                if now.size:
                    self._apply(self.t, self.z.copy(), [("join", int(q)) for q in now])
            try:
                times, Z = self._block(k)
            except _Failure as exc:
                self._fail_in_block(k, str(exc))
                return
            bad = np.flatnonzero(~np.all(np.isfinite(Z), axis=0))
            if bad.size:
                self._store_block(times[:bad[0]], Z[:, :bad[0]], rec[k + 1:k + 1 + bad[0]])
                self.status, self.message = "failed", f"non-finite state at t = {times[bad[0]]:.10g}"
                return
            mu_prev = self.cl.mu_many(self.z.reshape(-1, 1))[:, 0]
            conds = self._conditions(mu_prev, self.cl.mu_many(Z))
            hit = self._first_hit(conds, Z.shape[1])
            stale = self._verlet_stale(Z)
            if stale is not None and (hit is None or stale <= hit):
                if stale == 0 and self.t == self.built_t:
                    # the list built here is stale already at the next point: take a shorter step
                    # (refreshing again at the same state would change nothing and loop forever)
                    self._shorten(times[0] - self.t)
                    continue
                # refresh the candidate list at the last point the old one was still valid
                j = stale - 1
                self._store_block(times[:j + 1], Z[:, :j + 1], rec[k + 1:k + 2 + j])
                if j >= 0:
                    self.t, self.z, k = float(times[j]), Z[:, j].copy(), k + 1 + j
                self._rebuild(self.z)
                continue
            if self.cap is not None:
                self.cap *= 2.0  # a step was accepted: let the short steps grow back
            self.block_len = 1 if hit is not None else min(2 * self.block_len, 1 << 30)
            if hit is None:
                if times[-1] < tf[k + 1]:  # a shortened step ends between grid points
                    self.t, self.z = float(times[-1]), Z[:, -1].copy()
                    continue
                self._store_block(times, Z, rec[k + 1:k + 1 + Z.shape[1]])
                self.t, self.z, k = float(times[-1]), Z[:, -1].copy(), k + len(times)
                progress.update(self.t)
                continue
            self._store_block(times[:hit], Z[:, :hit], rec[k + 1:k + 1 + hit])
            ta = self.t if hit == 0 else float(times[hit - 1])
            za = self.z if hit == 0 else Z[:, hit - 1].copy()
            k = k + hit
            try:
                te, ze, fired = self._locate(ta, za, float(times[hit]))
            except _Failure as exc:
                self.status, self.message = "failed", str(exc)
                return
            if not fired:
                self.t, self.z = te, ze.copy()
            elif not self._apply(te, ze.copy(), fired):
                self._store(self.t, self.z)  # the state at the stopping event is the last sample
                return
            if math.isclose(self.t, tf[k + 1], rel_tol=0, abs_tol=1e-14 * max(1.0, tf[-1])) or self.t > tf[k + 1]:
                k += 1
                self.t = float(tf[k])
                if rec[k]:
                    self._store(self.t, self.z)
            progress.update(self.t)

    def _fail_in_block(self, k: int, msg: str):
        """Re-run the failed block point by point so every sample before the failure is kept."""
        tf, rec = self.tf, self.record
        while k < len(tf) - 1:
            try:
                Z = self._integrate(self.z, tf[k + 1] - self.t, 1)
            except _Failure as exc:
                msg = str(exc)
                break
            if not np.all(np.isfinite(Z)):
                msg = "non-finite state"
                break
            k += 1
            self.t, self.z = float(tf[k]), Z[:, 0].copy()
            if rec[k]:
                self._store(self.t, self.z)
        self.status = "failed"
        self.message = f"{msg} (after t = {self.t:.10g})"


def _assemble(run: _Run) -> dict:
    """Join the segments (each with its own candidate list) into arrays over pairs ever active."""
    sc = run.sc
    parts = []
    for cl, zs, masks, times in run.segments:
        if not zs:
            continue
        Z = np.concatenate(zs, axis=1)
        m = sample_metrics(cl, Z, np.concatenate(masks), run.p, sc.d_nom)
        parts.append((cl, np.concatenate(times), m))
    ever = set()
    for cl, _t, m in parts:
        ever.update(map(tuple, cl.pairs[m["active"].any(axis=0)].tolist()))
    edges = np.array(sorted(ever), dtype=np.int64).reshape(-1, 2)
    col = {e: k for k, e in enumerate(map(tuple, edges.tolist()))}
    T = sum(len(t) for _c, t, _m in parts)
    M = len(edges)
    out = {"t": np.concatenate([t for _c, t, _m in parts]) if parts else np.zeros(0),
           "edges": edges, "active": np.zeros((T, M), dtype=bool)}
    for key in ("d", "mu", "s", "Dstar", "e"):
        out[key] = np.full((T, M), np.nan)
    for key in ("x", "y", "theta"):
        out[key] = np.concatenate([m[key] for _c, _t, m in parts]) if parts else np.zeros((0, sc.n))
    for key in ("V", "E", "E_asp", "lambda2", "min_mu", "max_mu", "min_dist"):
        out[key] = np.concatenate([m[key] for _c, _t, m in parts]) if parts else np.zeros(0)
    row = 0
    for cl, t, m in parts:
        idx = np.array([col.get(tuple(q), -1) for q in cl.pairs.tolist()], dtype=np.int64)
        sel = idx >= 0
        rows = slice(row, row + len(t))
        out["active"][rows, idx[sel]] = m["active"][:, sel]
        for key in ("d", "mu", "s", "Dstar", "e"):
            out[key][rows, idx[sel]] = m[key][:, sel]
        row += len(t)
    return out


def _versions() -> dict:
    """Package versions for the run's metadata (looked up once per process)."""
    return provenance.versions(("flexflock", "numpy", "scipy", "casadi"))


def hypothesis_facts(sc: Scenario, edges0: np.ndarray) -> dict:
    """Legal facts that decide whether a theorem's hypotheses hold (recorded, never refused)."""
    facts = {"initial_graph_connected": bool(is_connected(sc.n, edges0)), "initial_edge_count": len(edges0)}
    if sc.graph == "radius":
        facts["lambda_le_ln_r_over_dnom"] = bool(sc.lam <= math.log(sc.r / sc.d_nom))
    else:
        facts["lambda_le_ln_r_over_dnom"] = None if sc.r is None else bool(sc.lam <= math.log(sc.r / sc.d_nom))
    return facts


def simulate(sc: Scenario, *, t_eval=None, rtol: float | None = None, atol: float | None = None,
             progress=None, tolerances: SimTolerances = SIM_TOL, integrator: dict | None = None) -> Trajectory:
    """Simulate ``sc`` and return a :class:`Trajectory`.

    Parameters
    ----------
    t_eval : array (T,), optional
        Output times, increasing, in [0, t_end]; default ``linspace(0, t_end, samples)``.
    rtol, atol : float, optional
        Override the scenario's CVODES tolerances.
    progress : None | bool | callable(t, t_end)
        True: a tqdm bar on a TTY for runs longer than about a second; a callable is called with
        the current time; None/False: silent.
    tolerances : SimTolerances
        Event-loop choices (detection and location of events).
    integrator : dict, optional
        Further :class:`~flexflock_ref.integrate.IntegratorOptions` fields (``max_num_steps``, ``jit``, ...).
    """
    from flexflock_base.errors import InvalidArgument
    if t_eval is None:
        tout = np.linspace(0.0, sc.t_end, sc.samples)
    else:
        tout = np.asarray(t_eval, dtype=float).reshape(-1)
        if tout.size < 1 or np.any(np.diff(tout) <= 0) or tout[0] < 0 or tout[-1] > sc.t_end * (1 + 1e-12):
            raise InvalidArgument("t_eval must be increasing within [0, t_end]")
    opts = IntegratorOptions(rtol=sc.rtol if rtol is None else float(rtol),
                             atol=sc.atol if atol is None else float(atol), method=sc.method,
                             **(integrator or {}))
    wall = _time.perf_counter()
    run = _Run(sc, tout, opts, tolerances)
    bar = make_progress(progress, sc.t_end)
    try:
        run.run(bar)
    except _Failure as exc:
        run.status, run.message = "failed", str(exc)
    finally:
        bar.close()
    arrays = _assemble(run)
    meta = {"scenario": sc.to_dict(), "source": sc.source, "model_key": run.model.key, "model": run.model.name,
            "hypotheses": hypothesis_facts(sc, run.edges0), "seed": None if sc.random is None else sc.random["seed"],
            "tolerances": {"rtol": opts.rtol, "atol": opts.atol, "method": opts.method,
                           "join_margin": sc.join_margin, "collision_mu": sc.collision_mu, **asdict(tolerances)},
            "versions": _versions(), "wall_time_s": _time.perf_counter() - wall,
            "n_candidate_rebuilds": len(run.segments) - 1,
            "method_resolved": sorted({seg[0].method for seg in run.segments}),
            "backend": sorted({seg[0].backend for seg in run.segments}),
            "native_error": next((seg[0].native_error for seg in run.segments if seg[0].native_error), "")}
    meta.update(meta["hypotheses"])
    return Trajectory(**arrays, status=run.status, message=run.message or "completed", events=run.events, meta=meta)
