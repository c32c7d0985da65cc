"""The engine protocol: an engine object, one outcome type, one metadata type, and the run state engines share.

Modelled on SciPy's ``OdeSolver`` and diffrax's ``AbstractSolver``. An engine is a frozen object
(:class:`Engine`) that carries its options (``engine.options``, a frozen dataclass of the engine's own
type), answers :meth:`Engine.available` without side effects (no compilation: a cheap probe of the
machine), builds what it needs in :meth:`Engine.prepare` (native libraries, cached per machine), and
simulates in :meth:`Engine.run`, returning an :class:`EngineOutcome` whose ``meta`` is an
:class:`EngineMeta` -- the same fields and types for every engine.

Every engine has the same event semantics (:mod:`flexflock_ref.events`). The parts of a run that do not
depend on how the ODE is stepped are :class:`EventRun`: the initial state (graph at t0, candidate list,
d carried over), the application of a batch of located events, the samples kept at a stop or a failure,
and the failure path (:class:`EngineFailure` ends a run "failed" with its message, never escapes; an error raised
inside a CVODES callback, a Ctrl-C among them, escapes: :mod:`flexflock_ref.callbacks`).
"""
from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import lru_cache
from typing import ClassVar

import numpy as np

from flexflock_base.errors import InvalidArgument

from ..callbacks import native_call
from ..candidates import build_candidates, carry_over
from ..events import EventRules, apply_events
from ..graph import gradient_points, initial_edges
from ..storage import Segment


class EngineFailure(Exception):
    """Raised inside a run: the run ends with status "failed" and this message."""


class EngineUnavailable(InvalidArgument):
    """An engine cannot run here (no compiler, no SUNDIALS, a failed build); the message says why."""


@dataclass(frozen=True)
class EngineMeta:
    """What every engine records about a run (merged into the trajectory's metadata).

    Attributes
    ----------
    engine : str
        The engine's name in :data:`flexflock_ref.engines.table.ENGINE_TABLE`.
    method : str
        The method recorded as ``meta["tolerances"]["method"]``.
    method_resolved, backend, linear_algebra : tuple of str
        What ran (one entry per distinct choice over the run's candidate lists).
    n_candidate_rebuilds : int
    native_error : str
        Why a native library was not used ("" when it was, or was not wanted).
    counters : dict str -> int
        Engine-specific counts (steps, right-hand sides, ...).
    notes : dict str -> str
        Engine-specific descriptions (event location, kernels, ...).
    """

    engine: str
    method: str
    method_resolved: tuple
    backend: tuple
    linear_algebra: tuple
    n_candidate_rebuilds: int
    native_error: str = ""
    counters: dict = field(default_factory=dict)
    notes: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """The flat metadata entries (lists for the tuples, as JSON has them)."""
        return {"engine": self.engine, "n_candidate_rebuilds": int(self.n_candidate_rebuilds),
                "method_resolved": list(self.method_resolved), "backend": list(self.backend),
                "native_error": self.native_error, "linear_algebra": list(self.linear_algebra),
                **{k: int(v) for k, v in self.counters.items()}, **{k: str(v) for k, v in self.notes.items()}}


@dataclass(frozen=True)
class EngineOutcome:
    """What :meth:`Engine.run` returns.

    Attributes
    ----------
    segments : list of Segment
        One per candidate list, each with the kept samples (:mod:`flexflock_ref.storage`).
    events : list of Event
    status, message : str
        "ok", "stopped" or "failed", and why.
    edges0 : int array (M0, 2)
        Initial edge set.
    meta : EngineMeta
    """

    segments: list
    events: list
    status: str
    message: str
    edges0: np.ndarray
    meta: EngineMeta


@dataclass(frozen=True)
class EngineCosts:
    """CPU seconds of one right-hand side, per state of the system (3N + pairs) and per call.

    Measured by ``benchmarks/bench_static.py --costs`` on the static lattice (N = 12, 100, 1000; the
    values vary by about a third between runs on a shared machine). The estimates rank engines for
    "auto"; they are not predictions of run time.

    Attributes
    ----------
    cvodes_sx_per_state, cvodes_mx_per_state : float
        The CVODES closed loop in CasADi's SX virtual machine (the slope between N = 12 and N = 100) and
        as an MX graph of mapped kernels (N = 1000, above ``CvodesOptions.sx_max_pairs``).
    cvodes_native_per_state : float
        The closed loop as a compiled library (used up to ``CvodesOptions.native_max_states``): not
        resolved by the measurement at that size (the call dominates), taken as the compiled kernels'
        (the same generated expressions, compiled by gcc).
    cvodes_per_call : float
        CVODES calls its right-hand side from C: no Python per call.
    kernels_per_state : float
        The compiled topology kernels (the slope between N = 100 and N = 1000).
    kernels_per_call : float
        Per call from the ARKODE glue: a C call (not measured: negligible beside the states).
    scipy_per_call : float
        Engine "compiled": scipy's RK45 work per right-hand side (measured on a right-hand side that
        does almost nothing, 8656 states) plus the Python call of the kernels (their intercept).
    cvodes_event_work : float
        On a switching (radius) graph the CVODES engine evaluates this many right-hand sides per one of
        an explicit engine (events detected on a grid and located by re-integration, a restart per
        switch): the CPU ratio cvodes / compiled divided by their per-right-hand-side costs on the
        41-agent lattice (T = 3, 127 events; 14 to 17 in repeated runs).
    """

    cvodes_sx_per_state: float = 1.7e-7
    cvodes_mx_per_state: float = 3.3e-7
    cvodes_native_per_state: float = 1.5e-8
    cvodes_per_call: float = 0.0
    kernels_per_state: float = 1.5e-8
    kernels_per_call: float = 0.0
    scipy_per_call: float = 6.8e-5
    cvodes_event_work: float = 15.0


COSTS = EngineCosts()


def system_size(sc) -> tuple[int, int]:
    """(states 3N + pairs, pairs) of ``sc``'s system: its static edges, or for a radius graph the
    six neighbours per agent of a planar packing (an estimate: the candidate list is built at run time)."""
    n = sc.n
    pairs = {"complete": n * (n - 1) // 2, "edges": len(sc.edges or ())}.get(sc.graph, 6 * n)
    return 3 * n + pairs, pairs


class Engine(ABC):
    """A simulation engine: subclasses are frozen dataclasses with one field, ``options``.

    ``name`` is the engine's key in the engine table; ``options_type`` the type of ``options``.
    """

    name: ClassVar[str]
    options_type: ClassVar[type]
    #: the run (and the assembly of its arrays) with one BLAS thread (numpy on short vectors)
    single_blas_thread: ClassVar[bool] = True
    options: object

    def available(self, model) -> tuple[bool, str]:
        """(True, "") when this machine can run ``model`` with this engine, else (False, why).

        A probe without side effects: nothing is compiled or written.
        """
        return True, ""

    def prepare(self, model) -> None:
        """Build what a run of ``model`` needs (native libraries, cached); raises :class:`EngineUnavailable`."""

    @abstractmethod
    def cost(self, sc, costs: EngineCosts = COSTS) -> float:
        """Estimated CPU seconds of one right-hand side's worth of work on ``sc``'s system (what "auto"
        ranks by: the right-hand side and the work the engine does around each one)."""

    @abstractmethod
    def run(self, sc, tout: np.ndarray, *, rtol: float, atol: float, tolerances, progress) -> EngineOutcome:
        """Simulate ``sc`` with samples at ``tout`` (T,); ``tolerances`` is a ``SimOptions``."""

    def configured(self, **changes) -> Engine:
        """The same engine with some options changed (an unknown option is an InvalidArgument)."""
        names = {f.name for f in dataclasses.fields(self.options_type)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise InvalidArgument(f"engine {self.name!r} has no option {', '.join(map(repr, unknown))} "
                                  f"(options: {', '.join(sorted(names))})")
        return dataclasses.replace(self, options=dataclasses.replace(self.options, **changes))


class NativeEngine(Engine):
    """An engine whose runs need one native library per model: :meth:`prepare` builds it through
    :meth:`build` (cached by content) and turns a failed build into :class:`EngineUnavailable`."""

    @abstractmethod
    def build(self, model) -> None:
        """Build (or load from the cache) the model's library; raises RuntimeError when that fails."""

    def prepare(self, model) -> None:
        ok, why = self.available(model)
        if ok:
            try:
                self.build(model)
                return
            except RuntimeError as exc:
                why = str(exc).splitlines()[0][:300]
        raise EngineUnavailable(f"engine {self.name!r} is not available here: {why}")


@lru_cache(maxsize=1)
def _blas_controller():
    from threadpoolctl import ThreadpoolController
    return ThreadpoolController()


def one_blas_thread():
    """A context with one BLAS thread: the engines' numpy calls are on short vectors, where waking BLAS
    threads costs more than it saves and idle OpenBLAS threads spin. The controller is made once (its
    library scan would otherwise be paid at every ``threadpool_limits``)."""
    return _blas_controller().limit(limits=1, user_api="blas")


class EventRun:
    """The state of one run that every engine shares.

    A subclass sets what its candidate lists need, then calls :meth:`start`; it provides
    ``_new_loop(pairs)`` (the evaluator of a candidate list: ``mu_many``, ``pair_values``, ...),
    ``_gradient_points()`` (N, 2) at the current state, ``run(progress)`` and ``meta()``. ``self.active`` is the active set as the engine keeps it (bool, or float for the C glue);
    :meth:`active_mask` is its bool view.
    """

    #: a failure message ends with "(after t = ...)" and the remaining samples up to t are kept
    failure_keeps_samples: ClassVar[bool] = True

    def __init__(self, sc, tout: np.ndarray, tol):
        self.sc, self.tout, self.tol = sc, tout, tol
        self.rules = EventRules.of(sc)
        self.p, self.n = sc.params, sc.n
        self.events: list = []
        self.segments: list = []
        self.status, self.message = "ok", ""
        self.t = 0.0
        self.next_out = 0  # index of the first output time not yet recorded

    # ---- the initial state ------------------------------------------------------------------------
    def start(self) -> None:
        """The graph at t0, its candidate list, the state z = [x, y, theta, d] and the active set."""
        sc = self.sc
        x, y, th = (np.asarray(v, float) for v in (sc.x, sc.y, sc.theta))
        X0 = gradient_points(sc.model, x, y)
        e0 = np.asarray(initial_edges(sc, X0), dtype=np.int64).reshape(-1, 2)
        self.edges0 = e0
        d0 = np.full(len(e0), sc.d_nom) if sc.d0 is None else np.broadcast_to(np.asarray(sc.d0, float), (len(e0),))
        cand = build_candidates(sc, X0, e0, 0.0, self.tol.graph)
        d, act = carry_over(e0, d0, np.ones(len(e0), bool), cand.pairs, self.rules.join_d)
        self._set_list(cand)
        self.z = np.concatenate([x, y, th, d])
        self.active = self._active_of(act)

    def _set_list(self, cand) -> None:
        """A new candidate list: its loop becomes ``self.loop``, its samples a new segment."""
        self.cand = cand
        self.loop = self._new_loop(cand.pairs)
        self.segments.append(Segment(self.loop))

    def _new_loop(self, pairs: np.ndarray):
        raise NotImplementedError

    def _gradient_points(self) -> np.ndarray:
        raise NotImplementedError

    def _active_of(self, act: np.ndarray) -> np.ndarray:
        """The engine's representation of a bool active set."""
        return act

    def active_mask(self) -> np.ndarray:
        return self.active

    def refresh(self) -> None:
        """A new candidate list at the current state, d and the active set carried over by pair."""
        old, on = self.loop, self.active_mask()
        cand = build_candidates(self.sc, self._gradient_points(), old.pairs[on], self.t, self.tol.graph)
        d, act = carry_over(old.pairs, self.z[3 * self.n:], on, cand.pairs, self.rules.join_d)
        self._set_list(cand)
        self.z = np.concatenate([self.z[:3 * self.n], d])
        self.active = self._active_of(act)

    # ---- events -----------------------------------------------------------------------------------
    def apply(self, te: float, ze: np.ndarray, fired: list) -> bool:
        """Apply the located events ``fired`` [(kind, pair index)] at ``te`` with state ``ze`` (nz,).

        Returns False when the run stops there (the state at the stopping event is then the last sample).
        """
        out = apply_events(self.rules, self.loop, self.p, te, ze, self.active_mask(), fired)
        self.events.extend(out.events)
        if len(self.events) > self.tol.max_events:
            raise EngineFailure(f"more than {self.tol.max_events} events (chattering?)")
        self.t = te
        self._take(out.z, out.active)
        if out.stop_message:
            self.status, self.message = "stopped", out.stop_message
            self.segments[-1].keep(np.array([self.t]), self.z.reshape(-1, 1), self.active_mask())
            return False
        return True

    def _take(self, z: np.ndarray, active: np.ndarray) -> None:
        """The state and active set after a switch become the run's."""
        self.z, self.active = z, self._active_of(active)

    # ---- samples and the end of a run -------------------------------------------------------------
    def keep_until(self, t: float) -> None:
        """Samples at the remaining output times <= t, all at the current state (end, stop, failure)."""
        k1 = int(np.searchsorted(self.tout, t, side="right"))
        if k1 > self.next_out:
            ts = self.tout[self.next_out:k1]
            self.segments[-1].keep(ts, np.repeat(self.z[:, None], len(ts), axis=1), self.active_mask())
            self.next_out = k1

    def threads(self):
        """The context a run's stepping runs in (one BLAS thread for the engines at scale)."""
        return one_blas_thread()

    def run(self, progress) -> None:
        raise NotImplementedError

    def meta(self) -> EngineMeta:
        raise NotImplementedError

    def execute(self, progress) -> EngineOutcome:
        """Run to the end, a stop or a failure; the outcome."""
        try:
            # one recording of callback errors for the whole run (each CVODES call checks it: .callbacks)
            with self.threads(), native_call():
                self.run(progress)
        except EngineFailure as exc:
            self.status = "failed"
            if self.failure_keeps_samples:
                self.message = f"{exc} (after t = {self.t:.10g})"
                self.keep_until(self.t)
            else:
                self.message = str(exc)
        return EngineOutcome(self.segments, self.events, self.status, self.message, self.edges0, self.meta())
