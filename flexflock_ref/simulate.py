"""Simulation entry point: options, the choice of engine, the run's metadata.

The engines (:mod:`flexflock_ref.engines`, one protocol: :mod:`flexflock_ref.engines.base`) have the
same event semantics (:mod:`.events`: joins level-triggered at mu <= r (1 - join_margin), leaves when
mu reaches r, collisions at ``collision_mu``; a new edge's d set to ``join_d``; V before and after
every switch). The table (:data:`flexflock_ref.engines.table.ENGINE_TABLE`):

* ``"cvodes"`` (:mod:`.engines.cvodes`): CVODES on a closed loop built per candidate list, events
  detected on a grid of ``detect_substeps`` points per output interval and located by re-integration
  -- the reference path (small graphs, tight tolerances, implicit BDF where stiff).
* ``"compiled"`` (:mod:`.engines.compiled`): kernels compiled once per model and driven by the
  topology as data (:mod:`.native.topology_kernels`), scipy's explicit Runge-Kutta stepped with events
  checked at every step and located on its dense output.
* ``"arkode"`` (:mod:`.engines.arkode`): the same kernels in one library with C glue to SUNDIALS
  ARKODE (explicit tables, its root finding and dense output; switches applied in C) -- the engine at
  scale where libsundials is installed.

``"auto"`` ranks the engines available here by estimated cost (:func:`.engines.table.auto_order`), for
every graph kind, and takes the first whose native library builds; ``engine_note`` in the metadata
says which cheaper one was unavailable and why. The choice is recorded in the metadata (``engine``,
``method_resolved``, ``linear_algebra``: the same fields and types for every engine).
"""
from __future__ import annotations

import contextlib
import math
import time as _time
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from flexflock_base import provenance

from .graph import GRAPH_TOL, GraphTolerances, is_connected
from .progress import make_progress
from .scenario import Scenario
from .trajectory import Trajectory

if TYPE_CHECKING:
    from .engines.base import Engine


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
    compiled_min_n : int
        Engine "auto" keeps scenarios of at most this many agents on "cvodes", whatever their graph.
        Not a cost crossover (on small scenarios the compiled engine is far faster on a lattice and far
        slower on the stiff 5-agent paper switching scenario): it keeps the paper's small, stiff
        scenarios on the implicit reference path, where a per-right-hand-side cost misleads.
    graph : GraphTolerances
        Candidate lists (Verlet skin, all-pairs threshold) and graph facts.
    """

    detect_substeps: int = 4
    locate_substeps: int = 16
    event_time_tol: float = 1e-10
    max_block_values: int = 4_000_000
    max_events: int = 100_000
    compiled_min_n: int = 40
    graph: GraphTolerances = GRAPH_TOL


SIM_TOL = SimTolerances()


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


def _named(engine: str) -> Engine:
    from flexflock_base.errors import InvalidArgument

    from .engines.table import ENGINE_NAMES, ENGINE_TABLE
    if engine not in ENGINE_TABLE:
        raise InvalidArgument(f"engine must be an Engine or one of {', '.join(ENGINE_NAMES)}, got {engine!r}")
    return ENGINE_TABLE[engine]


def resolve_engine(sc: Scenario, engine: str | Engine, tol: SimTolerances = SIM_TOL) -> str:
    """The name of the engine ``engine`` (a name of ``engines.table.ENGINE_NAMES`` or an engine object)
    means for ``sc``.

    For "auto": the cheapest engine available here by the probe (nothing is compiled; the run itself
    may still fall back when a library does not build, see :func:`choose_engine`).
    """
    from .engines.base import Engine
    from .engines.table import auto_order
    if isinstance(engine, Engine):
        return engine.name
    if engine != "auto":
        return _named(engine).name
    return next(e for e in auto_order(sc, tol) if e.available(sc.model)[0]).name


def choose_engine(sc: Scenario, engine: str | Engine = "auto", tol: SimTolerances = SIM_TOL,
                  integrator: dict | None = None) -> tuple[Engine, str]:
    """The engine object a run of ``sc`` uses, prepared (its native library built), and the note the
    metadata records ("" unless "auto" passed over a cheaper engine that is unavailable here).

    An explicit engine that cannot run here is an :class:`~flexflock_base.errors.InvalidArgument`.
    ``integrator`` (legacy): option changes applied to the chosen engine's options.
    """
    # the engines are imported by the run that uses one (they bring CasADi, SciPy or native code): a
    # scenario is validated, and a malformed one refused, without them
    from .engines.base import Engine, EngineUnavailable
    from .engines.table import auto_order
    if engine == "auto":
        skipped = []
        for candidate in auto_order(sc, tol):
            ok, why = candidate.available(sc.model)
            try:
                if not ok:
                    raise EngineUnavailable(why)
                candidate.prepare(sc.model)
            except EngineUnavailable as exc:
                skipped.append(f"engine {candidate.name!r} unavailable ({_reason(candidate, exc)})")
                continue
            chosen, note = candidate, ""
            if skipped:
                note = f"auto: {'; '.join(skipped)}; fell back to {candidate.name!r}"
            break
        else:
            raise EngineUnavailable(f"no engine can run this scenario here: {'; '.join(skipped)}")
    else:
        chosen = engine if isinstance(engine, Engine) else _named(engine)
        ok, why = chosen.available(sc.model)
        if not ok:
            raise EngineUnavailable(f"engine {chosen.name!r} is not available here: {why}")
        chosen.prepare(sc.model)
        note = ""
    return (chosen.configured(**integrator) if integrator else chosen), note


def _reason(engine: Engine, exc: Exception) -> str:
    """The reason of an EngineUnavailable without the "engine ... is not available here: " prefix."""
    prefix = f"engine {engine.name!r} is not available here: "
    msg = str(exc)
    return msg.removeprefix(prefix)


def simulate(sc: Scenario, *, t_eval=None, rtol: float | None = None, atol: float | None = None,
             progress=None, tolerances: SimTolerances = SIM_TOL, integrator: dict | None = None,
             engine: str | Engine = "auto") -> Trajectory:
    """Simulate ``sc`` and return a :class:`Trajectory`.

    Parameters
    ----------
    t_eval : array (T,), optional
        Output times, increasing, in [0, t_end]; default ``linspace(0, t_end, samples)``.
    rtol, atol : float, optional
        Override the scenario's tolerances (of every engine).
    progress : None | bool | callable(t, t_end)
        True: a tqdm bar on a TTY for runs longer than about a second; a callable is called with
        the current time; None/False: silent.
    tolerances : SimTolerances
        Event-loop choices (detection and location of events).
    integrator : dict, optional
        Kept for compatibility: changes to the chosen engine's options (fields of
        :class:`~flexflock_ref.integrate.CvodesOptions`, :class:`~flexflock_ref.engines.compiled.CompiledOptions`
        or :class:`~flexflock_ref.engines.arkode.ArkodeOptions`); prefer an engine object, e.g.
        ``engine=CvodesEngine(CvodesOptions(native="off"))``.
    engine : str or Engine
        An engine object (:mod:`flexflock_ref.engines`), or "auto" or a name of the engine table
        (see the module docstring).
    """
    from flexflock_base.errors import InvalidArgument
    if t_eval is None:
        tout = np.linspace(0.0, sc.t_end, sc.samples)
    else:
        tout = np.asarray(t_eval, dtype=float).reshape(-1)
        if tout.size < 1 or np.any(np.diff(tout) <= 0) or tout[0] < 0 or tout[-1] > sc.t_end * (1 + 1e-12):
            raise InvalidArgument("t_eval must be increasing within [0, t_end]")
    rtol = sc.rtol if rtol is None else float(rtol)
    atol = sc.atol if atol is None else float(atol)
    chosen, engine_note = choose_engine(sc, engine, tolerances, integrator)
    wall = _time.perf_counter()
    bar = make_progress(progress, sc.t_end)
    from .storage import assemble
    try:
        out = chosen.run(sc, tout, rtol=rtol, atol=atol, tolerances=tolerances, progress=bar)
    finally:
        bar.close()
    # the engines at scale: one BLAS thread for the metrics too (idle OpenBLAS threads spin)
    from .engines.base import one_blas_thread
    with one_blas_thread() if chosen.single_blas_thread else contextlib.nullcontext():
        arrays = assemble(out.segments, sc.n, sc.params, sc.d_nom)
    method = out.meta.method
    meta = {"scenario": sc.to_dict(), "source": sc.source, "model_key": sc.model.key, "model": sc.model.name,
            "hypotheses": hypothesis_facts(sc, out.edges0), "seed": None if sc.random is None else sc.random["seed"],
            "tolerances": {"rtol": rtol, "atol": atol, "method": method,
                           "join_margin": sc.join_margin, "collision_mu": sc.collision_mu, **asdict(tolerances)},
            "versions": _versions(), "wall_time_s": _time.perf_counter() - wall, "native_error": "",
            "engine_note": engine_note,
            **out.meta.as_dict()}
    meta.update(meta["hypotheses"])
    return Trajectory(**arrays, status=out.status, message=out.message or "completed", events=out.events, meta=meta)
