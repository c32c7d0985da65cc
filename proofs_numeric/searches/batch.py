"""Many initial states of one static complete-graph setting on one compiled closed loop.

A threshold search runs hundreds of short simulations that differ only in the initial state and lambda.
:class:`StaticBatch` builds the closed loop of (N, field) once (:class:`flexflock_ref.integrate.ClosedLoop`,
its right-hand side and Jacobian compiled to a shared library) and integrates K initial states with one
mapped CVODES call (``Function.map``: a C loop over the columns, each column its own CVODES solve with its
own steps, so a batch gives the same numbers as K separate runs). The complete graph with the quadratic
potential has no events (no joins, leaves or ranges), so a run is a single integration; a collision-level
approach (mu below the scenario's collision_mu) or a CVODES failure marks that column "failed" (it is then
neither a witness nor evidence of convergence). A batch costs less per state than one
:func:`flexflock_ref.simulate` call each and gives the same max|e|(T)
(``tests/proofs_numeric/searches/test_thresholds.py``).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from analysis.system import complete_edges
from flexflock_ref.callbacks import call  # a callback's error (Ctrl-C) is raised, not a NaN column
from flexflock_ref.integrate import ClosedLoop, IntegratorOptions
from proofs_numeric.core.search_space import SearchSpace

__all__ = ["BatchResult", "StaticBatch"]


@dataclass(frozen=True)
class BatchResult:
    """Sampled max|e| of K runs.

    Attributes
    ----------
    times : (S,) output times (the last is the horizon)
    max_abs_e : (K, S) max_ij |e_ij| at each output time
    failed : (K,) bool, integration failed or mu reached collision_mu
    final_states : (nz, K) states at the horizon
    """

    times: np.ndarray
    max_abs_e: np.ndarray
    failed: np.ndarray
    final_states: np.ndarray


@dataclass(frozen=True)
class StaticBatch:
    """Batched runs of ``space`` (one variant: N, field; complete graph, ASP, quadratic potential).

    ``space`` decodes points u of [0, 1]^(3N) (x, y, theta as in the campaigns' static space); lambda is an
    argument of :meth:`run`, so a bisection reuses one compiled loop for every lambda.
    """

    space: SearchSpace
    chunk: int = 64

    @cached_property
    def base(self):
        return self.space.base_scenario().with_overrides(field=self.space.variants[0].field,
                                                         **self._positions(np.linspace(0.1, 0.9, self.dim)))

    @property
    def n(self) -> int:
        return self.space.variants[0].n

    @property
    def dim(self) -> int:
        return 3 * self.n

    @cached_property
    def loop(self) -> ClosedLoop:
        sc = self.space.base_scenario()
        loop = ClosedLoop(self.base.model, self.n, np.asarray(complete_edges(self.n)),
                          IntegratorOptions(rtol=sc.rtol, atol=sc.atol, native="on"))
        loop.use_native()  # falls back to CasADi's SX machine (same numbers) when no compiler is there
        return loop

    def _positions(self, u) -> dict:
        var, n = self.space.variants[0], self.n
        (xlo, xhi), (ylo, yhi) = var.box
        tlo, thi = self.space.theta_range
        return {"x": list(map(float, xlo + (xhi - xlo) * u[:n])), "y": list(map(float, ylo + (yhi - ylo) * u[n:2 * n])),
                "theta": list(map(float, tlo + (thi - tlo) * u[2 * n:3 * n]))}

    def scenario(self, u, lam: float):
        """The reference scenario of point u (3N,) at ``lam`` (for :func:`flexflock_ref.simulate`)."""
        return self.base.with_overrides(lam=float(lam), **self._positions(np.clip(np.asarray(u, float), 0, 1)))

    def initial_states(self, U: np.ndarray) -> np.ndarray:
        """(nz, K) initial states of the points U (K, 3N): x, y, theta, then d = d(0) on every edge."""
        sc = self.base
        var, n, m = self.space.variants[0], self.n, self.loop.m
        (xlo, xhi), (ylo, yhi) = var.box
        tlo, thi = self.space.theta_range
        U = np.clip(np.asarray(U, float).reshape(-1, self.dim), 0.0, 1.0)
        d0 = sc.d_nom if sc.d0 is None else float(sc.d0)
        return np.vstack([(xlo + (xhi - xlo) * U[:, :n]).T, (ylo + (yhi - ylo) * U[:, n:2 * n]).T,
                          (tlo + (thi - tlo) * U[:, 2 * n:]).T, np.full((m, len(U)), d0)])

    def run(self, U: np.ndarray, lam, t_end: float, n_out: int, Z0: np.ndarray | None = None) -> BatchResult:
        """Integrate the points U (K, 3N) (or the states Z0 (nz, K)) at ``lam`` (a number, or one per run (K,))
        to ``t_end`` with ``n_out`` equally spaced outputs."""
        Z0 = self.initial_states(U) if Z0 is None else np.asarray(Z0, float)
        K, loop = Z0.shape[1], self.loop
        lams = np.broadcast_to(np.asarray(lam, float), (K,))
        p = np.tile(self.base.params[:, None], (1, K))         # (4, K): one parameter column per run
        p[1] = lams
        P = np.vstack([p, np.ones((loop.m, K)), np.full((1, K), t_end)])
        F = loop.integrator(n_out)
        maxe = np.full((K, n_out), np.nan)
        final = np.full((loop.nz, K), np.nan)
        for a in range(0, K, self.chunk):
            cols = slice(a, min(a + self.chunk, K))
            k = cols.stop - cols.start
            try:
                xf = np.asarray(call(F.map(k), x0=Z0[:, cols], p=P[:, cols])["xf"])
            except RuntimeError:  # one column failed: redo them one by one to keep the others
                xf = np.hstack([self._one(F, Z0[:, j], P[:, j], n_out) for j in range(cols.start, cols.stop)])
            Z = xf.reshape(loop.nz, k * n_out)                 # column j n_out + s: run j, output s
            vals = loop.pair_values_many(Z, np.repeat(p[:, cols], n_out, axis=1))
            e = np.abs(vals["e"]).reshape(k, n_out, loop.m)
            maxe[cols] = e.max(axis=2)
            final[:, cols] = Z[:, n_out - 1::n_out]
            mu_min = vals["mu"].reshape(k, n_out, loop.m).min(axis=(1, 2))
            maxe[cols][mu_min < self.base.collision_mu] = np.nan
        times = t_end * np.arange(1, n_out + 1) / n_out
        return BatchResult(times, maxe, ~np.all(np.isfinite(maxe), axis=1), final)

    def _one(self, F, z0, P, n_out) -> np.ndarray:
        try:
            return np.asarray(call(F, x0=z0, p=P)["xf"])
        except RuntimeError:
            return np.full((self.loop.nz, n_out), np.nan)
