"""Engine "cvodes": CVODES between events on a detection grid, switches located by re-integration.

CVODES integrates blocks of detection points (:class:`~flexflock_ref.grid.DetectionGrid`) in one call.
At every detection point the event conditions (:mod:`flexflock_ref.events`) are evaluated on the candidate pairs.
The first detection interval containing a condition is re-integrated densely (``locate_substeps``
points); the first sub-interval with a condition is bracketed and the crossing time is found by
Brent's method on the event function of the re-integrated state (each evaluation a CVODES run from
the bracket's left end at the scenario's tolerances, memoised by time), to ``event_time_tol``.
The state at the located time becomes the new initial state.

A Verlet list (:mod:`flexflock_ref.candidates`) is refreshed at the last detection point before it goes stale;
one that is stale before the first point shortens the step instead.
"""
from __future__ import annotations

import contextlib
import dataclasses
import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..events import first_hit, hits_at
from ..graph import join_condition
from ..grid import DetectionGrid
from ..integrate import ClosedLoop, CvodesOptions, IntegratorOptions, closed_loop
from .base import COSTS, Engine, EngineCosts, EngineFailure, EngineMeta, EngineOutcome, EventRun, system_size


class CvodesRun(EventRun):
    """State of one run of the CVODES engine: the shared run state, the block schedule, the closed loops."""

    failure_keeps_samples = False  # a failed block is re-run point by point instead (_fail_in_block)

    def __init__(self, sc, tout: np.ndarray, opts: IntegratorOptions, tol):
        super().__init__(sc, tout, tol)
        self.opts = opts
        self.cap = None        # max step while the Verlet list is stale
        self.block_len = 1     # detection points of the next block (see _block)
        self.grid = DetectionGrid.of(tout, tol.detect_substeps)
        self.start()

    def threads(self):
        return contextlib.nullcontext()  # CasADi's own loops: no numpy BLAS on the stepping path

    # ---- candidate lists --------------------------------------------------------------------------
    def _new_loop(self, pairs: np.ndarray) -> ClosedLoop:
        if self.segments:
            # a refreshed Verlet list is never seen again: keep it out of the shared cache, and free the
            # integrators of the one it replaces (its metrics functions are still needed by assemble)
            self.segments[-1].loop.release_integrators()
            return ClosedLoop(self.sc.model, self.n, pairs, self.opts)
        return closed_loop(self.sc.model, self.n, pairs, self.opts)

    def _gradient_points(self) -> np.ndarray:
        return self.loop.X_many(self.z.reshape(-1, 1))[0]

    # ---- integration ------------------------------------------------------------------------------
    def _integrate(self, z0, dt, n_out):
        try:
            return self.loop.integrate(z0, self.p, self.active.astype(float), dt, n_out)
        except RuntimeError as exc:
            raise EngineFailure(f"CVODES failed: {str(exc).strip().splitlines()[-1][:300]}") from None

    def _shorten(self, dt: float):
        """Cap the next steps at half of ``dt`` (Verlet list stale within one detection interval)."""
        self.cap = 0.5 * dt
        if self.cap <= 1e-12 * max(1.0, self.grid.t_end):
            raise EngineFailure(f"the candidate list goes stale within {dt:.3g} time units at t = {self.t:.10g} "
                           "(gradient points move too fast)")

    def _block(self, k0: int) -> tuple[np.ndarray, np.ndarray]:
        """Integrate from (self.t, self.z) to detection points k0+1..; returns (times (B,), Z (nz, B)).

        With a step cap (see :meth:`_shorten`) the block may be one point short of ``tf[k0 + 1]``.
        """
        tf = self.grid.tf
        if self.cap is not None:
            if self.t + self.cap < tf[k0 + 1]:
                return np.array([self.t + self.cap]), self._integrate(self.z, self.cap, 1)
            self.cap = None
        if not self.grid.at(self.t, k0):
            times = tf[k0 + 1:k0 + 2]
            return times, self._integrate(self.z, times[0] - self.t, 1)
        n_uni = self.grid.uniform_run(k0, max(1, self.tol.max_block_values // self.loop.nz))
        if k0 == 0 and not self.rules.radius:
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

    def _verlet_stale(self, Z: np.ndarray) -> int | None:
        if not self.cand.verlet:
            return None
        return self.cand.stale_column(self.loop.X_many(Z), self.sc.r, self.tol.graph)

    def _mu_at(self, z: np.ndarray) -> np.ndarray:
        return self.loop.mu_many(z.reshape(-1, 1))[:, 0]

    # ---- event location ---------------------------------------------------------------------------
    def _locate(self, ta: float, za: np.ndarray, tb: float) -> tuple[float, np.ndarray, list]:
        """Earliest event in (ta, tb]: time, state there, list of (kind, pair index)."""
        L = self.tol.locate_substeps
        Z = self._integrate(za, tb - ta, L)
        conds = self.rules.conditions(self.active, self._mu_at(za), self.loop.mu_many(Z))
        k = first_hit(conds)
        if k is None:   # the coarse detection saw it but the fine grid does not (rounding): take tb
            k = L - 1
        hs = (tb - ta) / L
        ta2, tb2 = ta + k * hs, ta + (k + 1) * hs
        za2 = za if k == 0 else Z[:, k - 1]
        hits = hits_at(conds, k)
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
            return self.rules.g(kind, float(self._mu_at(z_at(t))[q]))

        from scipy.optimize import brentq  # SciPy's root finder only when an event is located
        roots = []
        for kind, q in hits:
            if g_at(ta2, kind, q) > 0 and g_at(tb2, kind, q) <= 0:
                roots.append(brentq(lambda t, kind=kind, q=q: g_at(t, kind, q), ta2, tb2,
                                    xtol=self.tol.event_time_tol))
            else:
                roots.append(tb2)
        te = min(roots)
        ze = z_at(te).copy()
        # make sure the located point is on the event side (Brent returns either bracket end)
        for _ in range(4):
            mu_e = self._mu_at(ze)
            fired = [(kind, q) for kind, q in hits if self.rules.g(kind, float(mu_e[q])) <= 0]
            if fired or te >= tb2:
                break
            te = min(tb2, te + self.tol.event_time_tol)
            ze = z_at(te).copy()
        if not fired:
            te, ze = tb2, Z[:, k]
            mu_e = self._mu_at(ze)
            fired = [(kind, q) for kind, q in hits if self.rules.g(kind, float(mu_e[q])) <= 0]
        return te, ze, fired

    def _store(self, times, Z, keep=None):
        self.segments[-1].keep(times, Z, self.active, keep)

    # ---- main loop --------------------------------------------------------------------------------
    def run(self, progress) -> None:
        tf, rec = self.grid.tf, self.grid.record
        if rec[0]:
            self._store([0.0], self.z.reshape(-1, 1))
        k = 0  # index of the last detection point at or before self.t
        while k < len(tf) - 1:
            # level-triggered joins at the current state (simultaneous joins, or right after a switch)
            if self.rules.radius:
                now = np.flatnonzero(join_condition(self.active, self._mu_at(self.z), self.rules.r_join))
                if now.size:
                    self.apply(self.t, self.z.copy(), [("join", int(q)) for q in now])
            try:
                times, Z = self._block(k)
            except EngineFailure as exc:
                self._fail_in_block(k, str(exc))
                return
            bad = np.flatnonzero(~np.all(np.isfinite(Z), axis=0))
            if bad.size:
                self._store(times[:bad[0]], Z[:, :bad[0]], rec[k + 1:k + 1 + bad[0]])
                self.status, self.message = "failed", f"non-finite state at t = {times[bad[0]]:.10g}"
                return
            conds = self.rules.conditions(self.active, self._mu_at(self.z), self.loop.mu_many(Z))
            hit = first_hit(conds)
            stale = self._verlet_stale(Z)
            if stale is not None and (hit is None or stale <= hit):
                if stale == 0 and self.t == self.cand.built_t:
                    # the list built here is stale already at the next point: take a shorter step
                    # (refreshing again at the same state would change nothing and loop forever)
                    self._shorten(times[0] - self.t)
                    continue
                # refresh the candidate list at the last point the old one was still valid
                j = stale - 1
                self._store(times[:j + 1], Z[:, :j + 1], rec[k + 1:k + 2 + j])
                if j >= 0:
                    self.t, self.z, k = float(times[j]), Z[:, j].copy(), k + 1 + j
                self.refresh()
                continue
            if self.cap is not None:
                self.cap *= 2.0  # a step was accepted: let the short steps grow back
            self.block_len = 1 if hit is not None else min(2 * self.block_len, 1 << 30)
            if hit is None:
                if times[-1] < tf[k + 1]:  # a shortened step ends between grid points
                    self.t, self.z = float(times[-1]), Z[:, -1].copy()
                    continue
                self._store(times, Z, rec[k + 1:k + 1 + Z.shape[1]])
                self.t, self.z, k = float(times[-1]), Z[:, -1].copy(), k + len(times)
                progress.update(self.t)
                continue
            self._store(times[:hit], Z[:, :hit], rec[k + 1:k + 1 + hit])
            ta = self.t if hit == 0 else float(times[hit - 1])
            za = self.z if hit == 0 else Z[:, hit - 1].copy()
            k = k + hit
            try:
                te, ze, fired = self._locate(ta, za, float(times[hit]))
            except EngineFailure as exc:
                self.status, self.message = "failed", str(exc)
                return
            if not fired:
                self.t, self.z = te, ze.copy()
            elif not self.apply(te, ze.copy(), fired):
                return
            if self.grid.at(self.t, k + 1) or self.t > tf[k + 1]:
                k += 1
                self.t = float(tf[k])
                if rec[k]:
                    self._store([self.t], self.z.reshape(-1, 1))
            progress.update(self.t)

    def _fail_in_block(self, k: int, msg: str):
        """Re-run the failed block point by point so every sample before the failure is kept."""
        tf, rec = self.grid.tf, self.grid.record
        while k < len(tf) - 1:
            try:
                Z = self._integrate(self.z, tf[k + 1] - self.t, 1)
            except EngineFailure as exc:
                msg = str(exc)
                break
            if not np.all(np.isfinite(Z)):
                msg = "non-finite state"
                break
            k += 1
            self.t, self.z = float(tf[k]), Z[:, 0].copy()
            if rec[k]:
                self._store([self.t], self.z.reshape(-1, 1))
        self.status = "failed"
        self.message = f"{msg} (after t = {self.t:.10g})"

    def meta(self) -> EngineMeta:
        loops = [seg.loop for seg in self.segments]
        return EngineMeta(
            engine="cvodes", method=self.opts.method, method_resolved=tuple(sorted({cl.method for cl in loops})),
            backend=tuple(sorted({cl.backend for cl in loops})), n_candidate_rebuilds=len(self.segments) - 1,
            native_error=next((cl.native_error for cl in loops if cl.native_error), ""),
            linear_algebra=tuple(sorted({LINEAR_ALGEBRA[cl.method] for cl in loops})))


#: what each CVODES method solves linear systems with
LINEAR_ALGEBRA = {"bdf": "dense (CVODES BDF, Newton)", "adams": "none (CVODES Adams, functional iteration)"}


@dataclass(frozen=True)
class CvodesEngine(Engine):
    """CVODES between events on a detection grid (the reference path); ``options``: :class:`CvodesOptions`.

    The method (BDF / Adams / "auto") is the scenario's ``run.method``; rtol and atol are the run's.
    """

    options: CvodesOptions = field(default_factory=CvodesOptions)
    name: ClassVar[str] = "cvodes"
    options_type: ClassVar[type] = CvodesOptions
    single_blas_thread: ClassVar[bool] = False  # CasADi's own loops: no numpy BLAS on the stepping path

    def cost(self, sc, costs: EngineCosts = COSTS) -> float:
        nz, pairs = system_size(sc)
        o = self.options
        if o.native == "on" or (o.native == "auto" and nz <= o.native_max_states):
            per = costs.cvodes_native_per_state
        else:
            per = costs.cvodes_sx_per_state if pairs <= o.sx_max_pairs else costs.cvodes_mx_per_state
        events = costs.cvodes_event_work if sc.graph == "radius" else 1.0
        return events * (costs.cvodes_per_call + per * nz)

    def run(self, sc, tout: np.ndarray, *, rtol: float, atol: float, tolerances, progress) -> EngineOutcome:
        opts = IntegratorOptions(rtol=rtol, atol=atol, method=sc.method, **dataclasses.asdict(self.options))
        return CvodesRun(sc, tout, opts, tolerances).execute(progress)
