"""Engine "arkode": SUNDIALS ARKODE's explicit Runge-Kutta stepping in C on the compiled kernels.

The Butcher table: ``ArkodeOptions.table``; "auto" takes the 4-stage third-order explicit table of
ARK3(2)4L[2]SA at rtol >= 1e-8 (the steps are limited by the events there, not by accuracy: fewer
stages, fewer right-hand sides) and Dormand-Prince 5(4) below.

The same event semantics as engines "compiled" and "cvodes" (:mod:`flexflock_ref.events`), with the stepping
loop, the dense output at the output times and the event location inside ARKODE (ERKStep with its
root finding) and the switches applied in C (:mod:`flexflock_ref.native.arkode_glue`; the library: :mod:`flexflock_ref.native.arkode_library`). Python runs only at the start,
at a Verlet refresh (the list is stale at a step's end: the step is redone from its start on a new
list, as in :mod:`.compiled`), at the end, and -- when the scenario stops on an event
(``on_range_reached = "stop"``) or ``ArkodeOptions.apply = "python"`` -- at every event, where
:func:`flexflock_ref.events.apply_events` applies it.

The state at a located event: ARKODE's root time comes from its interpolant; at tight tolerances
(rtol below ``verify_below_rtol``) the state there is re-integrated from the step's start to that
time by a second ERKStep object (the verifying step) instead of interpolated.

Availability: :meth:`ArkodeEngine.available` (a probe, nothing built) is False when gcc or the SUNDIALS
library (Debian libsundials-dev) is missing; :meth:`ArkodeEngine.prepare` builds the library and refuses
the engine when the build fails. Engine "auto" then takes the next engine by cost ("compiled").
"""
from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from flexflock_base.settings import Validated, checked, interval, one_of, settings_type

from ..graph import join_condition
from ..native.arkode_glue import CODES, KINDS
from ..native.arkode_library import RunRecord, library, sundials_present, sundials_version
from ..native.topology_kernels import PairLoop, TopologyKernels
from ..storage import Block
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

#: the method at tight tolerances (``ArkodeOptions.tight_table``); meta["method_resolved"] names the one a run used
METHOD = "ERKStep ARKODE_DORMAND_PRINCE_7_4_5"

#: ARKODE's explicit tables ``ArkodeOptions.table`` accepts (names as in arkode/arkode_butcher_erk.h; the
#: numbers after the name: stages, embedded order, order)
TABLES = ("ARKODE_HEUN_EULER_2_1_2", "ARKODE_BOGACKI_SHAMPINE_4_2_3", "ARKODE_ARK324L2SA_ERK_4_2_3",
          "ARKODE_ZONNEVELD_5_3_4", "ARKODE_ARK436L2SA_ERK_6_3_4", "ARKODE_SAYFY_ABURUB_6_3_4",
          "ARKODE_CASH_KARP_6_4_5", "ARKODE_FEHLBERG_6_4_5", "ARKODE_DORMAND_PRINCE_7_4_5",
          "ARKODE_ARK548L2SA_ERK_8_4_5", "ARKODE_VERNER_8_5_6", "ARKODE_FEHLBERG_13_7_8",
          "ARKODE_ARK437L2SA_ERK_7_3_4", "ARKODE_ARK548L2SAb_ERK_8_4_5")


#: how a message names a table of TABLES
_TABLE_NAME = "an ARKODE ERK table name (flexflock_ref.engines.arkode.TABLES)"

@settings_type("arkode")
@dataclass(frozen=True)
class ArkodeOptions(Validated):
    """Choices of the ARKODE engine.

    Attributes
    ----------
    max_steps : int
        Accepted steps allowed in one run (a failure, not a hang).
    verify : str
        "on": the state at a located event is re-integrated from the step's start; "off": ARKODE's
        interpolant; "auto": "on" when rtol < ``verify_below_rtol``.
    apply : str
        Where switches are applied: "c" (in the glue), "python" (return at every event, apply with
        :func:`~flexflock_ref.events.apply_events`), "auto" ("python" only for stop conditions).
    interp_degree : int
        Degree of ARKODE's Hermite interpolant (-1: ARKODE's default, 5 for Dormand-Prince). 3 (cubic, from
        the step's end values and slopes) needs no right-hand side; degrees 4 and 5 cost extra
        right-hand sides at every evaluation, and the root finder evaluates it about ten times per
        event (degree 5 costs nearly three times the right-hand sides of degree 3 for the same events).
    vector_ops : str
        "compiled": the serial N_Vector's operations compiled with the glue (installed in the vectors'
        operation tables; Debian's libsundials is built without optimisation, see arkode_glue);
        "sundials": the library's own.
    max_err_test_fails : int
        ARKODE's ``ERKStepSetMaxErrTestFails``: error-test failures allowed in one step. After a
        switch the step restarts at the length it had, and a log-barrier edge that just joined near r
        needs one a thousand times shorter: ARKODE's default (7 failures, each cutting h by at most
        0.3) fails there where scipy's unlimited cuts do not (seen on the 12-agent lattice).
    table : str
        ARKODE's explicit Butcher table (a name of :data:`TABLES`), or "auto": ``loose_table`` at rtol >=
        ``tight_below_rtol``, ``tight_table`` below. Why two: at the benchmark's rtol 1e-6 the step is
        limited by the events (a reset after every switch; steps about equal to root returns), not by
        accuracy, so a table with fewer stages takes nearly the same steps for fewer right-hand sides
        (on the 1000-agent lattice ARK3(2)4L[2]SA's explicit table takes as many steps as Dormand-Prince
        with little more than half its right-hand sides). Which 4-stage third-order table: compared with
        rtol 1e-10 runs on 12 lattices (N = 100 seeds 0-7, N = 300 seeds 0-2,
        N = 1000 seed 0), in events of the tight run's sequence missing or added at rtol 1e-6:
        ARK324L2SA mean 1.0, worst 8 (final E_asp off by at most 2.6 %), Dormand-Prince mean 1.3,
        worst 9 (1.4 %), Bogacki-Shampine mean 8.0, worst 47 (8 %; 29 at N = 1000, apart from
        t = 2.8 on). At rtol 1e-6 no table fixes this system's near-tie switches; the fifth order
        needs far fewer steps at tight tolerances. The table a run used is in
        ``meta["method_resolved"]`` and ``meta["tolerances"]["method"]``.
    loose_table, tight_table : str
        The tables of "auto" (names of :data:`TABLES`).
    tight_below_rtol : float
        "auto" takes ``tight_table`` at rtol below this.
    """

    max_steps: int = 10_000_000
    table: str = checked("auto", one_of("auto", *TABLES, wants=f'"auto" or {_TABLE_NAME}'))
    loose_table: str = checked("ARKODE_ARK324L2SA_ERK_4_2_3", one_of(*TABLES, wants=_TABLE_NAME))
    tight_table: str = checked("ARKODE_DORMAND_PRINCE_7_4_5", one_of(*TABLES, wants=_TABLE_NAME))
    tight_below_rtol: float = checked(1e-8, interval(0, 1))
    verify: str = checked("auto", one_of("auto", "on", "off"))
    verify_below_rtol: float = 1e-8
    apply: str = checked("auto", one_of("auto", "c", "python"))
    interp_degree: int = 3
    max_err_test_fails: int = 50
    vector_ops: str = checked("compiled", one_of("compiled", "sundials"))

    def resolve_table(self, rtol: float) -> str:
        """The Butcher table a run at ``rtol`` uses."""
        if self.table != "auto":
            return self.table
        return self.tight_table if rtol < self.tight_below_rtol else self.loose_table




#: counters summed over the integrators of a run (one per candidate list): meta name -> field
_COUNTERS = {"steps": "steps", "step_attempts": "attempts", "rhs_evaluations": "nfe",
             "root_function_evaluations": "nge", "root_returns": "nroot_returns", "resets": "resets",
             "verifying_steps": "verify_steps", "error_test_failures": "netf"}


class ArkodeRun(EventRun):
    """State of one run of the ARKODE engine: the shared run state and the glue's run record."""

    def __init__(self, sc, tout: np.ndarray, rtol: float, atol: float, tol, opts: ArkodeOptions):
        super().__init__(sc, tout, tol)
        self.rtol, self.atol, self.opts = rtol, atol, opts
        self.lib = library(sc.model)
        self.tk = TopologyKernels(sc.model, sc.n)  # for the Python side: lists, apply_events, metrics
        self.p = np.ascontiguousarray(sc.params, dtype=float)
        self.counts = dict.fromkeys(_COUNTERS, 0)
        self._ev = None
        self.verify = {"on": True, "off": False}.get(opts.verify, rtol < opts.verify_below_rtol)
        self.table = opts.resolve_table(rtol)
        self.table_id = int(self.lib.ff_ark_table_id(self.table.encode()))
        if self.table_id < 0:
            raise RuntimeError(f"the ARKODE headers this library was built with have no table {self.table}")
        self.in_c = {"c": True, "python": False}.get(opts.apply, not self.rules.stop_on_range)
        self.h = 0.0
        self.start()

    # the glue reads and writes z and active in place (float 0/1 active set)
    def _active_of(self, act: np.ndarray) -> np.ndarray:
        return act.astype(float)

    def active_mask(self) -> np.ndarray:
        return self.active != 0

    def _take(self, z: np.ndarray, active: np.ndarray) -> None:
        self.z[:] = z
        self.active[:] = active

    def _new_loop(self, pairs: np.ndarray) -> PairLoop:
        return PairLoop(self.tk, pairs)

    def _gradient_points(self) -> np.ndarray:
        return self.tk.gradient_points(self.z.reshape(-1, 1))[0]

    def _struct(self) -> RunRecord:
        """The glue's run record for the current list; the arrays it points to are kept on self."""
        sc, rules, n = self.sc, self.rules, self.n
        pairs = self.loop.pairs
        m, nz = len(pairs), len(self.z)
        self._I = np.ascontiguousarray(pairs[:, 0])
        self._J = np.ascontiguousarray(pairs[:, 1])
        left = len(self.tout) - self.next_out
        self._Zout, self._Aout = np.empty((max(left, 1), nz)), np.empty((max(left, 1), m))
        cap = self.tol.max_events + 1 - len(self.events)
        if self._ev is None:  # one event log per run (rows from 0 after each drain): 4.8 MB at the default
            self._ev = np.empty((max(cap, 1), 6))  # max_events, once instead of once per list
        self._fired = np.empty(max(2 * m, 1), dtype=np.int64)
        self._Xb = None if self.cand.X_build is None else np.ascontiguousarray(self.cand.X_build, dtype=float)
        self._msg = ctypes.create_string_buffer(256)
        nan0 = (lambda v: 0.0 if math.isnan(v) else v)
        R = RunRecord(n=n, m=m, I=self._I.ctypes.data, J=self._J.ctypes.data, p=self.p.ctypes.data,
                 z=self.z.ctypes.data, active=self.active.ctypes.data, t=self.t, t_end=float(sc.t_end), h=self.h,
                 rtol=self.rtol, atol=self.atol, r=nan0(rules.r), r_join=nan0(rules.r_join),
                 coll_mu=rules.collision_mu, join_d=rules.join_d, radius=int(rules.radius),
                 has_range=int(rules.has_range), apply_events=int(self.in_c), verify=int(self.verify),
                 interp_degree=self.opts.interp_degree, max_etf=self.opts.max_err_test_fails,
                 fast_ops=int(self.opts.vector_ops == "compiled"), table=self.table_id,
                 Xb=None if self._Xb is None else self._Xb.ctypes.data,
                 max_disp=0.5 * self.tol.graph.skin * (sc.r or 0.0),
                 tout=self.tout.ctypes.data, ntout=len(self.tout), next_out=self.next_out,
                 Zout=self._Zout.ctypes.data, Aout=self._Aout.ctypes.data, out_cap=max(left, 1), n_out=0,
                 ev=self._ev.ctypes.data, ev_cap=max(cap, 0), n_ev=0, fired=self._fired.ctypes.data, n_fired=0,
                 max_steps=self.opts.max_steps - self.counts["steps"], priv=None,
                 msg=ctypes.cast(self._msg, ctypes.c_void_p))
        return R

    def _drain(self, R: RunRecord):
        """Samples and logged events the glue wrote since the last call."""
        if R.n_out:
            k0 = self.next_out
            ts = self.tout[k0:k0 + R.n_out]
            self.segments[-1].blocks.append(Block(ts.copy(), self._Zout[:R.n_out].T.copy(),
                                                  self._Aout[:R.n_out] != 0))
            self.next_out = int(R.next_out)
            R.n_out = 0
        from ..trajectory import Event
        rows = self._ev[:R.n_ev]
        # the pairs of all logged rows in one indexing (Python ints through tolist, as before)
        pairs = self.loop.pairs[rows[:, 2].astype(np.int64)].tolist()
        for (t, kind, _q, mu, V0, V1), (i, j) in zip(rows.tolist(), pairs):
            kind = KINDS[int(kind)]
            info = {"mu": mu}
            if kind == "join":
                info.update(threshold=self.rules.r_join, d=self.rules.join_d)
            self.events.append(Event(t, kind, (i, j), info, V0, V1))
        R.n_ev = 0
        R.ev_cap = max(0, self.tol.max_events + 1 - len(self.events))  # the buffer is at least this long
        if len(self.events) > self.tol.max_events:
            raise EngineFailure(f"more than {self.tol.max_events} events (chattering?)")

    def _python_events(self, R: RunRecord) -> bool:
        """Apply the roots the glue returned (apply "python"); False when the run stops here."""
        self.t = R.t
        act = self.active != 0
        fired = []
        for k in self._fired[:R.n_fired].tolist():
            q = k // 2
            kind = "collision" if k % 2 else ("range_reached" if act[q] else "join")
            fired.append((kind, q))
        if not self.apply(self.t, self.z, fired):
            return False
        if self.rules.radius:  # level-triggered joins at the new state (a second batch)
            mu = self.loop.mu_many(self.z.reshape(-1, 1))[:, 0]
            now = np.flatnonzero(join_condition(self.active != 0, mu, self.rules.r_join))
            if now.size and not self.apply(self.t, self.z, [("join", int(q)) for q in now]):
                return False
        return True

    def _one_list(self) -> str:
        """Integrate on the current candidate list until the end, a stale list, a stop or a failure."""
        if not self.in_c and self.rules.radius:  # initial level joins (the glue's own in mode "c")
            mu = self.loop.mu_many(self.z.reshape(-1, 1))[:, 0]
            now = np.flatnonzero(join_condition(self.active != 0, mu, self.rules.r_join))
            if now.size and not self.apply(self.t, self.z, [("join", int(q)) for q in now]):
                return "stopped"
        R = self._struct()
        try:
            code = self.lib.ff_ark_new(ctypes.byref(R))
            self._drain(R)
            if code < 0:
                raise EngineFailure(self._msg.value.decode())
            while True:
                code = CODES[int(self.lib.ff_ark_run(ctypes.byref(R)))]
                self.t, self.h = R.t, R.h
                self._drain(R)
                if code != "event":
                    break
                if not self._python_events(R):
                    return "stopped"
                if self.lib.ff_ark_restart(ctypes.byref(R)):
                    raise EngineFailure(f"ERKStepReset failed at t = {self.t:.10g}")
            if code == "failed":
                raise EngineFailure(self._msg.value.decode())
            return code
        finally:
            for name, slot in _COUNTERS.items():
                self.counts[name] += int(getattr(R, slot))
            self.lib.ff_ark_free(ctypes.byref(R))

    def run(self, progress) -> None:
        t_end = self.sc.t_end
        self.keep_until(0.0)
        while True:
            code = self._one_list()
            if code in ("end", "stopped"):
                break
            # stale: the glue handed back the state at the start of the step that made it stale
            if self.cand.built_t == self.t:
                self.h *= 0.5  # a list built here is stale after one step: a shorter step
                if self.h <= 1e-12 * max(1.0, t_end):
                    raise EngineFailure(f"the candidate list goes stale within {self.h:.3g} time units at "
                                   f"t = {self.t:.10g} (gradient points move too fast)")
            else:
                self.refresh()
        if self.status == "ok":
            self.keep_until(t_end)


    def execute(self, progress) -> EngineOutcome:
        out = super().execute(progress)
        progress.update(self.t)  # Python sees the time only between lists
        return out

    def meta(self) -> EngineMeta:
        return EngineMeta(
            engine="arkode", method=f"ERKStep {self.table}", method_resolved=(f"ERKStep {self.table}",),
            backend=(f"sundials {sundials_version(self.lib)}",), linear_algebra=("none (explicit method)",),
            n_candidate_rebuilds=len(self.segments) - 1, counters=dict(self.counts),
            notes={"event_location": "ARKODE root finding (ERKStepRootInit)",
                   "event_application": "C glue" if self.in_c else "python (events.apply_events)",
                   "event_state": "verifying step" if self.verify else "ARKODE interpolant",
                   "rhs_kernels": "simd (libmvec)" if self.lib.simd else "scalar"})


@dataclass(frozen=True)
class ArkodeEngine(NativeEngine):
    """SUNDIALS ARKODE's explicit stepping in C (the engine at scale); ``options``: :class:`ArkodeOptions`."""

    options: ArkodeOptions = field(default_factory=ArkodeOptions)
    name: ClassVar[str] = "arkode"
    options_type: ClassVar[type] = ArkodeOptions

    def available(self, model) -> tuple[bool, str]:
        if not sundials_present():
            return False, "gcc or libsundials_arkode not found"
        return True, ""

    def build(self, model) -> None:
        library(model)

    def cost(self, sc, costs: EngineCosts = COSTS) -> float:
        return costs.kernels_per_call + costs.kernels_per_state * system_size(sc)[0]

    def run(self, sc, tout: np.ndarray, *, rtol: float, atol: float, tolerances, progress) -> EngineOutcome:
        tout = np.ascontiguousarray(tout, dtype=float)
        return ArkodeRun(sc, tout, rtol, atol, tolerances, self.options).execute(progress)
