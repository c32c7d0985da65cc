"""Many initial states of one switching (radius-graph) setting on one compiled closed loop.

Theorem 2's runs switch: a pair joins when mu <= r (1 - join_margin) (level-triggered, its d set to
``join_d``; :mod:`flexflock_ref.events`), so a run is a sequence of integrations between located events. A
switch does not need a rebuild: the closed loop of :class:`flexflock_ref.integrate.ClosedLoop` on *all* pairs
of K_N takes the active set as a 0/1 mask parameter, one column per run. :class:`SwitchingBatch` therefore
keeps K runs, each with its own time, state and mask, on one detection grid of spacing ``detect_dt``:

* one mapped CVODES call advances every live run by up to ``segment_points`` detection points (a run whose
  graph is already complete cannot switch any more -- no edge leaves under a barrier potential,
  ``proposal_thm2_finite_join`` -- and goes straight to the horizon);
* the event conditions are evaluated at the detection points of each column; a run with a join inside the
  segment keeps its points before the event, and only that run is re-integrated alone: the detection interval
  densely, twice nested, the crossing by linear interpolation (:meth:`SwitchingBatch._first_join`; the reference
  engine :mod:`flexflock_ref.engines.cvodes` uses Brent's method), the join applied by
  :func:`flexflock_ref.events.apply_events`, every further join in the same interval located the same way (a join
  sets off fast motion), ending on the interval's end;
* a pair that reaches r or ``collision_mu`` (impossible under the barrier, but checked) or a CVODES failure marks
  the column "failed" (neither a witness nor evidence of convergence), as in :mod:`.batch`.

The batch's *state* of a run is the column ``[z (3N + M); active (M)]`` (the mask as 0/1), so a continuation
from :attr:`BatchResult.final_states` carries the graph with it. What a run of this batch does not reproduce
exactly: joins are detected at the grid points only (an inactive pair that dips below the join threshold and
leaves it again between two points is missed, as in the reference engine with its own grid), and event times are
interpolated, not root-found (max|e| at T agrees with the reference to about 1e-8 on the runs compared in
tests/proofs_numeric/searches/test_switching_thresholds.py).
A witness is never decided here: it is replayed by the reference simulator (:func:`.trapped_runs.confirm_trapped`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexflock_ref.callbacks import call  # a callback's error (Ctrl-C) is raised, not a failed run
from flexflock_ref.events import EventRules, apply_events
from flexflock_ref.graph import is_connected
from proofs_numeric.searches.batch import BatchResult, StaticBatch

__all__ = ["SwitchingBatch"]


@dataclass(frozen=True)
class SwitchingBatch(StaticBatch):
    """Batched runs of a radius-graph ``space`` (one variant: N, field; the space's potential and join rule).

    Attributes
    ----------
    detect_dt : float
        Largest spacing of the detection grid (the reference engine's default is 0.125 at the paper's
        output spacing 0.5 with 4 detection points per output interval).
    segment_points : int
        Detection points per mapped call while a run can still switch.
    locate_substeps, locate_levels : int
        An event is located by ``locate_levels`` nested dense re-integrations of ``locate_substeps`` points each,
        then linear interpolation (a time resolution of detect_dt / locate_substeps^locate_levels before the
        interpolation; Brent's method to 1e-10, as in the reference engine, cost four times as much here, where
        a join sets off fast, stiff motion).
    """

    detect_dt: float = 0.125
    segment_points: int = 32
    locate_substeps: int = 16
    locate_levels: int = 6

    @property
    def rules(self) -> EventRules:
        return EventRules.of(self.base)

    def initial_states(self, U: np.ndarray) -> np.ndarray:
        """(nz + M, K): the states of the points U (K, 3N) and their initial graphs (mu < r_join, 0/1 rows)."""
        Z = super().initial_states(U)
        mu = self.loop.mu_many(Z)
        return np.vstack([Z, (mu < self.rules.r_join).astype(float)])

    def connected(self, S: np.ndarray) -> np.ndarray:
        """(K,) bool: the graph of each batch state column is connected (the hypothesis G(t0) connected)."""
        act = S[self.loop.nz:] > 0.5
        pairs = self.loop.pairs
        return np.array([is_connected(self.n, pairs[act[:, k]]) if act[:, k].any() else False
                         for k in range(S.shape[1])])

    def run(self, U: np.ndarray, lam, t_end: float, n_out: int, Z0: np.ndarray | None = None) -> BatchResult:
        """Integrate the points U (K, 3N) (or the batch states Z0 (nz + M, K)) at ``lam`` (a number or one per run)
        to ``t_end`` with ``n_out`` equally spaced outputs; max|e| is over the active pairs. A start whose initial
        graph is not connected is "failed" (outside the claim's hypotheses)."""
        S0 = self.initial_states(U) if Z0 is None else np.asarray(Z0, float)
        nz = self.loop.nz
        K = S0.shape[1]
        sub = max(1, math.ceil(t_end / n_out / self.detect_dt))       # detection points per output interval
        n_g, h = sub * n_out, t_end / (sub * n_out)
        lams = np.broadcast_to(np.asarray(lam, float), (K,))
        p = np.tile(self.base.params[:, None], (1, K))
        p[1] = lams
        z, act = S0[:nz].copy(), S0[nz:] > 0.5
        g = np.zeros(K, dtype=int)                                     # grid index of each run's state
        failed = ~np.all(np.isfinite(z), axis=0)
        if Z0 is None:
            failed |= ~self.connected(S0)
        maxe = np.full((K, n_out), np.nan)
        rules = self.rules
        while True:
            live = np.flatnonzero(~failed & (g < n_g))
            if not live.size:
                break
            self._join_now(z, act, p, live)
            complete = act[:, live].all(axis=0)
            rem, off = n_g - g[live], g[live] % sub
            # a complete graph cannot switch: it goes to the next output point in one step, then from output point
            # to output point (stride sub)
            aligned = complete & (off == 0)
            stride = np.where(aligned, sub, np.where(complete, sub - off, 1))
            todo = np.where(aligned, rem // sub, np.where(complete, 1, np.minimum(self.segment_points, rem)))
            for L, st in sorted(set(zip(todo.tolist(), stride.tolist()))):
                cols = live[(todo == L) & (stride == st)]
                self._segment(cols, int(L), int(st), h, sub, z, act, p, g, failed, maxe, rules)
        e_ok = np.all(np.isfinite(maxe), axis=1)
        failed |= ~e_ok
        times = t_end * np.arange(1, n_out + 1) / n_out
        return BatchResult(times, maxe, failed, np.vstack([z, act.astype(float)]))

    # ---- one mapped call ------------------------------------------------------------------------------
    def _segment(self, cols, L, stride, h, sub, z, act, p, g, failed, maxe, rules):
        """Advance the runs ``cols`` by L points ``stride`` grid points apart (their graphs fixed), cut at each
        run's first event."""
        loop, nz = self.loop, self.loop.nz
        k = len(cols)
        P = np.vstack([p[:, cols], act[:, cols].astype(float), np.full((1, k), L * stride * h)])
        F = loop.integrator(L)
        try:
            xf = np.asarray(call(F.map(k), x0=z[:, cols], p=P)["xf"])
        except RuntimeError:                       # one column failed: redo them one by one to keep the others
            xf = np.hstack([self._one(F, z[:, c], P[:, j], L) for j, c in enumerate(cols)])
        Z = xf.reshape(nz, k * L)
        mu = loop.mu_many(np.nan_to_num(Z, nan=1.0)).reshape(loop.m, k, L)
        vals = loop.pair_values_many(np.nan_to_num(Z, nan=1.0), np.repeat(p[:, cols], L, axis=1))
        e = np.abs(vals["e"]).reshape(k, L, loop.m)
        finite = np.all(np.isfinite(Z), axis=0).reshape(k, L)
        for j, c in enumerate(cols):
            a = act[:, c][:, None]
            bad = (a & ((mu[:, j] >= rules.r) | (mu[:, j] <= rules.collision_mu))).any(axis=0) | ~finite[j]
            join = (~a & (mu[:, j] <= rules.r_join)).any(axis=0)
            first_bad = int(np.argmax(bad)) if bad.any() else L
            first_join = int(np.argmax(join)) if join.any() else L
            stop = min(first_bad, first_join)
            self._record(maxe, c, g[c], stop, stride, sub, e[j], act[:, c])
            if first_bad <= first_join and first_bad < L:
                failed[c] = True
                continue
            if stop == L:
                z[:, c], g[c] = Z[:, j * L + L - 1], g[c] + L * stride
                continue
            za = z[:, c] if stop == 0 else Z[:, j * L + stop - 1]
            self._locate_and_join(c, za, h, z, act, p, failed)
            g[c] += stop + 1
            if not failed[c]:
                self._record_point(maxe, c, g[c], sub, z[:, c], p[:, c], act[:, c])

    def _record(self, maxe, c, g0, stop, stride, sub, e_run, active):
        """max|e| over active pairs at the output points among the first ``stop`` points of a segment from grid
        point g0 (point s at grid point g0 + (s + 1) stride)."""
        for s in range(stop):
            gi = g0 + (s + 1) * stride
            if gi % sub == 0:
                maxe[c, gi // sub - 1] = float(e_run[s][active].max()) if active.any() else 0.0

    def _record_point(self, maxe, c, gi, sub, zc, pc, active):
        if gi % sub == 0:
            e = np.abs(self.loop.pair_values(zc, pc)["e"])
            maxe[c, gi // sub - 1] = float(e[active].max()) if active.any() else 0.0

    def _join_now(self, z, act, p, cols):
        """Level-triggered joins at the current states of ``cols`` (simultaneous or right after a switch)."""
        rules = self.rules
        mu = self.loop.mu_many(z[:, cols])
        cond = ~act[:, cols] & (mu <= rules.r_join)
        for j in np.flatnonzero(cond.any(axis=0)):
            c = cols[j]
            out = apply_events(rules, self.loop, p[:, c], 0.0, z[:, c], act[:, c],
                               [("join", int(q)) for q in np.flatnonzero(cond[:, j])])
            z[:, c], act[:, c] = out.z, out.active

    def _locate_and_join(self, c, za, h, z, act, p, failed):
        """From state za, locate and apply every join of run c in one detection interval of length h (a join sets
        off fast motion -- the joining edge's potential is large -- so a second join may follow within the same
        interval: each is located in turn), ending on the interval's end (state written into z[:, c])."""
        rest, zc = h, za
        try:
            for _ in range(self.loop.m + 1):
                te, ze, fired = self._first_join(c, zc, rest, p, act)
                if not fired:
                    zc = ze
                    break
                out = apply_events(self.rules, self.loop, p[:, c], 0.0, ze.copy(), act[:, c],
                                   [("join", q) for q in fired])
                act[:, c], zc, rest = out.active, out.z, rest - te
                if rest <= 0:
                    break
            z[:, c] = zc
            failed[c] |= not np.all(np.isfinite(zc))
        except RuntimeError:
            failed[c] = True

    def _first_join(self, c, za, span, p, act):
        """(time from za, state there, fired pair indices) of the first join of run c within ``span`` (none:
        (span, state at span, [])): ``locate_levels`` nested dense re-integrations on ``locate_substeps`` points
        each (the first sub-interval with a crossing is refined), then linear interpolation of mu - r_join in the
        last one; the state at that time is integrated, and if no pair is on the join side there the end of the
        last sub-interval is taken (where one is)."""
        loop, rules = self.loop, self.rules
        pc, active = p[:, c], act[:, c]
        mask = active.astype(float)
        Ls = self.locate_substeps
        t0, z0, width = 0.0, za, span
        g0 = loop.mu_many(za[:, None])[:, 0] - rules.r_join
        for level in range(self.locate_levels):
            Zd = loop.integrate(z0, pc, mask, width, Ls)
            g = loop.mu_many(Zd) - rules.r_join
            hit = (~active[:, None] & (g <= 0)).any(axis=0)
            if not hit.any():
                if level == 0:
                    return span, Zd[:, -1], []
                s = Ls - 1        # rounding: the coarser level saw it, this one does not: take its last point
            else:
                s = int(np.argmax(hit))
            hs = width / Ls
            if s > 0:
                t0, z0, g0 = t0 + s * hs, Zd[:, s - 1], g[:, s - 1]
            g1, z1, width = g[:, s], Zd[:, s], hs
        qs = np.flatnonzero(~active & (g1 <= 0))
        # linear interpolation of each crossing pair's g on [t0, t0 + width]; the earliest crossing
        frac = min((float(g0[q] / (g0[q] - g1[q])) if g0[q] > 0 else 0.0) for q in qs)
        te = t0 + min(max(frac, 0.0), 1.0) * width
        ze = z0 if te <= t0 else loop.integrate(z0, pc, mask, te - t0, 1)[:, 0]
        ge = loop.mu_many(ze[:, None])[:, 0] - rules.r_join
        fired = [int(q) for q in qs if ge[q] <= 0]
        if not fired:
            te, ze, fired = t0 + width, z1, [int(q) for q in qs]
        return te, ze.copy(), fired
