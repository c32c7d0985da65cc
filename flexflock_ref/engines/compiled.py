"""Engine "compiled": an explicit Runge-Kutta method with dense output on the compiled topology kernels.

The right-hand side is :class:`~flexflock_ref.native.topology_kernels.TopologyKernels` (compiled once per
model; the candidate pairs and the active mask are arrays passed per call), integrated by scipy's
``DOP853`` (or ``RK45``) one step at a time. After every accepted step the event conditions of
:mod:`flexflock_ref.events` are evaluated on all candidate pairs at the step's end (one compiled call); when some
hold, each flagged pair's crossing is found by Brent's method on the step's dense output (the
interpolant of the step, no new integration) restricted to the pair's two agents, to
``event_time_tol``. All flagged pairs whose condition holds at the earliest crossing are applied
there together (simultaneous events in one batch), and the method restarts from the interpolated
state with the step size it had (a one-step method carries no other history, so a restart costs one
right-hand side).

Why an explicit method (README, 'Simulator speed'): at the benchmark's tolerances the
closed loop is not stiff (a stiff solver takes as many steps) and an implicit method would need a
Jacobian of 3N + Mc states at every candidate-list change.

A Verlet list that goes stale at a step's end (some X_i moved more than skin r / 2) is refreshed at
the step's start, where it was valid, and the step is redone on the new list.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from flexflock_base.settings import Validated, checked, interval, one_of, settings_type

from ..events import hits_at
from ..graph import join_condition
from ..native.build import native_available
from ..native.topology_kernels import PairLoop, TopologyKernels, library
from .base import (
    COSTS,
    EngineCosts,
    EngineFailure,
    EngineMeta,
    EngineOutcome,
    EventRun,
    NativeEngine,
    system_size,
)

#: scipy's explicit Runge-Kutta methods with dense output (dispatch by name: the class's name in
#: scipy.integrate, imported when a run starts, so that choosing an engine loads no SciPy)
METHODS = {"dop853": "DOP853", "rk45": "RK45", "rk23": "RK23"}


def stepper(method: str):
    """The scipy.integrate class of ``method`` (a key of :data:`METHODS`)."""
    import scipy.integrate
    return getattr(scipy.integrate, METHODS[method])


@settings_type("compiled")
@dataclass(frozen=True)
class CompiledOptions(Validated):
    """Choices of the compiled engine.

    Attributes
    ----------
    method : str
        "rk45" (Dormand-Prince 5(4), free 4th-order dense output: 6 right-hand sides a step),
        "dop853" (order 8, 7th-order dense output, 12 + 3) or "rk23".
    max_steps : int
        Accepted steps allowed in one run (a failure, not a hang).
    verify : str
        "on": the state at a located event comes from a verifying integration from the step's
        start (plus one Newton correction of the time on it) instead of the interpolant, whose error
        is not controlled; "off": the interpolant; "auto": "on" when rtol < ``verify_below_rtol``
        (at looser tolerances the interpolant's error is below the steps' own).
    """

    method: str = checked("rk45", one_of(*METHODS))
    max_steps: int = 10_000_000
    verify: str = checked("auto", one_of("auto", "on", "off"))
    verify_below_rtol: float = checked(1e-8, interval(0, 1))


#: the dense output of one step restricted to some components (scipy's two interpolant layouts)
_SUB_INTERPOLANT = {
    "RkDenseOutput": lambda sol, idx: type(sol)(sol.t_old, sol.t, sol.y_old[idx], sol.Q[idx]),
    "Dop853DenseOutput": lambda sol, idx: type(sol)(sol.t_old, sol.t, sol.y_old[idx], sol.F[:, idx]),
}


class _SubState:
    """The dense output of one step restricted to the agents of some pairs, evaluated by the kernels.

    ``pairs`` (h, 2) global agent indices; ``mu(ts)`` gives (h, K) at the times ``ts`` (K,),
    ``mu_one(t, r)`` the value of row r at one time (the function Brent's method calls: addresses of
    the constant arrays taken once).
    """

    def __init__(self, tk: TopologyKernels, sol, pairs: np.ndarray):
        n = tk.n
        self.agents = np.unique(pairs)
        a = len(self.agents)
        self.tk, self.a = tk, a
        self.sub = _SUB_INTERPOLANT[type(sol).__name__](sol, np.concatenate([self.agents, n + self.agents]))
        self.local = np.searchsorted(self.agents, pairs).astype(np.int64)
        self._z = np.zeros(3 * a)  # [x(a), y(a), theta(a)]: theta is not read by mu
        self._out = np.zeros(1)
        self._ws = tk.workspace.ctypes.data

    def mu(self, ts) -> np.ndarray:
        ts = np.atleast_1d(np.asarray(ts, dtype=float))
        xy = self.sub(ts).reshape(2 * self.a, len(ts))
        Z = np.vstack([xy, np.zeros((self.a, len(ts)))])
        return self.tk.mu_many(Z, self.local, n_agents=self.a)

    def mu_one(self, t: float, r: int) -> float:
        self._z[:2 * self.a] = self.sub._call_impl(np.asarray(t, dtype=float))
        loc = self.local[r:r + 1]
        self.tk.lib.ff_mu(self.a, 1, 1, self._z.ctypes.data, 3 * self.a, loc[:, 0].ctypes.data,
                          loc[:, 1].ctypes.data, self._out.ctypes.data, self._ws)
        return float(self._out[0])


class CompiledRun(EventRun):
    """State of one run of the compiled engine: the shared run state and scipy's stepper."""

    def __init__(self, sc, tout: np.ndarray, rtol: float, atol: float, tol, opts: CompiledOptions):
        super().__init__(sc, tout, tol)
        self.rtol, self.atol, self.opts = rtol, atol, opts
        self.tk = TopologyKernels(sc.model, sc.n)
        self.steps = self.restarts = self.verify_steps = 0
        self.verify = {"on": True, "off": False}.get(opts.verify, rtol < opts.verify_below_rtol)
        self.h = None
        self.start()

    def _new_loop(self, pairs: np.ndarray) -> PairLoop:
        return PairLoop(self.tk, pairs)

    def _gradient_points(self) -> np.ndarray:
        return self.tk.gradient_points(self.z.reshape(-1, 1))[0]

    def _record(self, sol, t_hi: float, inclusive: bool):
        """Samples at the output times up to ``t_hi`` from the dense output ``sol`` of the last step."""
        tout = self.tout
        k0 = self.next_out
        k1 = int(np.searchsorted(tout, t_hi, side="right" if inclusive else "left"))
        if k1 <= k0:
            return
        ts = tout[k0:k1]
        Z = sol(ts) if sol is not None else np.repeat(self.z[:, None], len(ts), axis=1)
        self.segments[-1].keep(ts, Z.reshape(len(self.z), -1), self.active)
        self.next_out = k1

    def _solver(self):
        fun = self.tk.bound_rhs(self.p, self.cand.pairs, self.active.astype(float))
        kw = {} if self.h is None else {"first_step": min(self.h, self.sc.t_end - self.t)}
        self.restarts += 1
        return stepper(self.opts.method)(fun, self.t, self.z, self.sc.t_end, rtol=self.rtol, atol=self.atol,
                                         **kw)

    def _level_joins(self):
        if not self.rules.radius:
            return
        mu = self.loop.mu_many(self.z.reshape(-1, 1))[:, 0]
        now = np.flatnonzero(join_condition(self.active, mu, self.rules.r_join))
        if now.size:
            self.apply(self.t, self.z, [("join", int(q)) for q in now])

    def _locate(self, sol, conds: dict, z_end: np.ndarray) -> tuple[float, np.ndarray, list]:
        """Earliest crossing in the step of ``sol`` among the flagged pairs; the batch firing there.

        All flagged pairs are evaluated on ``locate_substeps`` points of the interpolant at once; Brent's
        method then runs only for the pairs whose first sign change is in the earliest sub-interval.
        """
        ta, tb = sol.t_old, sol.t
        hits = hits_at(conds, 0)
        q_idx = np.array([q for _k, q in hits], dtype=np.int64)
        kinds = [k for k, _q in hits]
        sub = _SubState(self.tk, sol, self.loop.pairs[q_idx])
        ts = np.linspace(ta, tb, self.tol.locate_substeps + 1)
        mu = sub.mu(ts)
        G = np.stack([self.rules.g(kind, mu[r]) for r, kind in enumerate(kinds)])  # (h, L + 1)
        below = G[:, 1:] <= 0
        first = np.where(below.any(axis=1), below.argmax(axis=1) + 1, len(ts) - 1)
        c = int(first.min())
        from scipy.optimize import brentq  # only at an event: a run without one loads no scipy.optimize
        roots = []
        for r in np.flatnonzero(first == c):
            def g(t, r=r):
                return float(self.rules.g(kinds[r], sub.mu_one(t, r)))
            roots.append(brentq(g, ts[c - 1], ts[c], xtol=self.tol.event_time_tol) if G[r, c - 1] > 0 else ts[c - 1])
        k0 = int(np.argmin(roots))
        te = roots[k0]
        state = (lambda t: self._step_to(sol, t)) if self.verify else sol
        ze = state(te)
        if self.verify:
            # one Newton correction of the earliest crossing on the integrated (not interpolated)
            # state, the slope taken from the interpolant
            r0 = int(np.flatnonzero(first == c)[k0])
            q0, kind0 = hits[r0][1], kinds[r0]
            gv = float(self.rules.g(kind0, self.loop.mu_many(ze.reshape(-1, 1))[q0, 0]))
            dt = 1e-6 * (tb - ta)
            slope = (self.rules.g(kind0, sub.mu_one(min(tb, te + dt), r0))
                     - self.rules.g(kind0, sub.mu_one(max(ta, te - dt), r0))) / (min(tb, te + dt) - max(ta, te - dt))
            if slope != 0 and np.isfinite(slope):
                t2 = float(np.clip(te - gv / slope, ta, tb))
                if t2 != te:
                    te, ze = t2, state(t2)
        # the batch: every flagged pair whose condition holds at te (the root is known to a tolerance
        # on either side: step forward by it until the earliest one has fired)
        for _ in range(4):
            mu_e = self.loop.mu_many(ze.reshape(-1, 1))[:, 0]
            fired = [(kind, q) for kind, q in hits if self.rules.g(kind, mu_e[q]) <= 0]
            if fired or te >= tb:
                break
            te = min(tb, te + self.tol.event_time_tol)
            ze = state(te)
        if not fired:
            te, ze = tb, z_end.copy()
            mu_e = self.loop.mu_many(ze.reshape(-1, 1))[:, 0]
            fired = [(kind, q) for kind, q in hits if self.rules.g(kind, mu_e[q]) <= 0]
        return te, ze, fired

    def _step_to(self, sol, t: float) -> np.ndarray:
        """The state at ``t`` in the step of ``sol`` by integration from the step's start (the
        verifying step: usually one step of length t - t_old, error-controlled like every other)."""
        if t <= sol.t_old:
            return sol.y_old.copy()
        fun = self.tk.bound_rhs(self.p, self.cand.pairs, self.active.astype(float))
        solver = stepper(self.opts.method)(fun, sol.t_old, sol.y_old, t, rtol=self.rtol, atol=self.atol,
                                           first_step=t - sol.t_old)
        while solver.status == "running":
            solver.step()
            self.verify_steps += 1
        if solver.status == "failed":
            raise EngineFailure(f"verifying step failed at t = {t:.10g}")
        return solver.y.copy()

    def run(self, progress) -> None:
        t_end = self.sc.t_end
        self.keep_until(0.0)
        self._level_joins()
        solver = self._solver()
        mu_prev = self.loop.mu_many(self.z.reshape(-1, 1))[:, 0]
        while self.t < t_end:
            if self.steps >= self.opts.max_steps:
                raise EngineFailure(f"more than {self.opts.max_steps} steps")
            msg = solver.step()
            self.steps += 1
            if solver.status == "failed":
                raise EngineFailure(f"{self.opts.method.upper()} failed at t = {self.t:.10g}: {msg}")
            t1, z1 = solver.t, solver.y
            if not np.all(np.isfinite(z1)):
                raise EngineFailure(f"non-finite state at t = {t1:.10g}")
            if self.cand.verlet:
                X1 = self.tk.gradient_points(z1.reshape(-1, 1))
                stale = self.cand.stale_column(X1, self.sc.r, self.tol.graph)
                if stale is not None:
                    if self.cand.built_t == self.t:
                        # the list built here is stale after one step: take a shorter one (refreshing
                        # again at the same state would change nothing)
                        self.h = 0.5 * solver.step_size
                        if self.h <= 1e-12 * max(1.0, t_end):
                            raise EngineFailure(f"the candidate list goes stale within {self.h:.3g} time units at "
                                           f"t = {self.t:.10g} (gradient points move too fast)")
                    else:  # redo the step from its start, where the old list was valid, on a new one
                        self.h = solver.step_size
                        self.refresh()
                    solver = self._solver()
                    mu_prev = self.loop.mu_many(self.z.reshape(-1, 1))[:, 0]
                    continue
            mu1 = self.loop.mu_many(z1.reshape(-1, 1))
            conds = self.rules.conditions(self.active, mu_prev, mu1)
            quiet = not any(c.any() for c in conds.values())
            # the interpolant costs right-hand sides (3 for DOP853): only for an event or an output time
            wanted = not quiet or (self.next_out < len(self.tout) and self.tout[self.next_out] <= t1)
            sol = solver.dense_output() if wanted else None
            if quiet:
                if sol is not None:
                    self._record(sol, t1, True)
                self.t, self.z, mu_prev = t1, z1, mu1[:, 0]
                progress.update(self.t)
                continue
            te, ze, fired = self._locate(sol, conds, z1)
            self._record(sol, te, False)  # samples before the switch; a sample at te sees the new edges
            self.h = solver.step_size
            if not self.apply(te, ze, fired):
                return
            self._level_joins()
            solver = self._solver()
            mu_prev = self.loop.mu_many(self.z.reshape(-1, 1))[:, 0]
            progress.update(self.t)
        self.keep_until(t_end)


    def meta(self) -> EngineMeta:
        return EngineMeta(
            engine="compiled", method=self.opts.method, method_resolved=(self.opts.method,),
            backend=("topology-kernels",), linear_algebra=("none (explicit method)",),
            n_candidate_rebuilds=len(self.segments) - 1,
            counters={"steps": self.steps, "restarts": self.restarts, "verifying_steps": self.verify_steps,
                      "rhs_evaluations": self.tk.nfev},
            notes={"rhs_kernels": "simd (libmvec)" if self.tk.simd else "scalar"})


@dataclass(frozen=True)
class CompiledEngine(NativeEngine):
    """scipy's explicit Runge-Kutta stepping on the compiled topology kernels; ``options``: :class:`CompiledOptions`."""

    options: CompiledOptions = field(default_factory=CompiledOptions)
    name: ClassVar[str] = "compiled"
    options_type: ClassVar[type] = CompiledOptions

    def available(self, model) -> tuple[bool, str]:
        return (True, "") if native_available() else (False, "no C compiler (gcc) found")

    def build(self, model) -> None:
        library(model)

    def cost(self, sc, costs: EngineCosts = COSTS) -> float:
        return costs.scipy_per_call + costs.kernels_per_state * system_size(sc)[0]

    def run(self, sc, tout: np.ndarray, *, rtol: float, atol: float, tolerances, progress) -> EngineOutcome:
        return CompiledRun(sc, tout, rtol, atol, tolerances, self.options).execute(progress)
