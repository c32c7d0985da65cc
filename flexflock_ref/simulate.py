"""Simulation entry point: options, the choice of engine, the run's metadata.

Three engines with the same event semantics (:mod:`.events`: joins level-triggered at
mu <= r (1 - join_margin), leaves when mu reaches r, collisions at ``collision_mu``; a new edge's d
set to ``join_d``; V before and after every switch):

* ``"cvodes"`` (:mod:`.located_run`): CVODES on a closed loop built per candidate list, events
  detected on a grid of ``detect_substeps`` points per output interval and located by re-integration
  -- the reference path (small graphs, tight tolerances, implicit BDF where stiff).
* ``"compiled"`` (:mod:`.dense_run`): kernels compiled once per model and driven by the topology as
  data (:mod:`.topology_kernels`), scipy's explicit DOP853 stepped with events checked at every step
  and located on its dense output.
* ``"arkode"`` (:mod:`.arkode_run`): the same kernels in one library with C glue to SUNDIALS ARKODE
  (explicit Dormand-Prince 5(4), its root finding and dense output; switches applied in C) -- the
  engine at scale where libsundials is installed.

``"auto"`` takes "arkode" (or "compiled" where SUNDIALS is missing: ``engine_note`` in the metadata
says so) for radius graphs with more than ``SimTolerances.compiled_min_n`` agents when a C compiler is
present, and "cvodes" otherwise (README 'Simulator speed'). The choice is recorded in the metadata
(``engine``, ``method_resolved``, ``linear_algebra``).
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import asdict, dataclass

import numpy as np

from flexflock_base import provenance

# the engines are imported by the run that uses one (each brings its own part of SciPy or native code)
from .graph import GRAPH_TOL, GraphTolerances, is_connected
from .progress import make_progress
from .scenario import Scenario
from .trajectory import Trajectory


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
        Engine "auto" takes "compiled" for radius graphs above this many agents. Not a measured
        crossover (the compiled engine was already 90x faster on a 20-agent lattice, and 200x slower on
        the stiff 5-agent paper switching scenario): it keeps the paper's small scenarios on the
        reference path.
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


#: engine names (dispatch by name; "auto" resolved by :func:`resolve_engine`)
ENGINES = ("auto", "cvodes", "compiled", "arkode")


def resolve_engine(sc: Scenario, engine: str, tol: SimTolerances = SIM_TOL) -> str:
    """The engine ``engine`` ("auto" | "cvodes" | "compiled" | "arkode") means for ``sc``."""
    from flexflock_base.errors import InvalidArgument
    if engine not in ENGINES:
        raise InvalidArgument(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if engine != "auto":
        return engine
    from .compiled import native_available  # the compiled engines need gcc once per machine and model
    big = sc.graph == "radius" and sc.n > tol.compiled_min_n
    if not (big and native_available()):
        return "cvodes"
    from .arkode_run import available  # ARKODE where libsundials is present, else the scipy stepping
    return "arkode" if available(sc.model)[0] else "compiled"


def _engine_note(sc: Scenario, engine: str, chosen: str) -> str:
    """Why "auto" took "compiled" (ARKODE unavailable here), for the metadata; an explicit "arkode"
    that cannot run here is refused."""
    from flexflock_base.errors import InvalidArgument
    if chosen != "arkode" and not (engine == "auto" and chosen == "compiled"):
        return ""
    from .arkode_run import available
    ok, why = available(sc.model)
    if chosen == "arkode" and not ok:
        raise InvalidArgument(f"engine 'arkode' is not available here: {why}")
    return "" if ok else f"auto: engine 'arkode' unavailable ({why}); fell back to 'compiled'"


def simulate(sc: Scenario, *, t_eval=None, rtol: float | None = None, atol: float | None = None,
             progress=None, tolerances: SimTolerances = SIM_TOL, integrator: dict | None = None,
             engine: str = "auto") -> Trajectory:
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
        Further options of the engine: :class:`~flexflock_ref.integrate.IntegratorOptions` fields
        (``max_num_steps``, ``jit``, ...) for "cvodes", :class:`~flexflock_ref.dense_run.DenseOptions`
        fields (``method``) for "compiled", :class:`~flexflock_ref.arkode_run.ArkodeOptions` fields for
        "arkode".
    engine : str
        "auto", "cvodes", "compiled" or "arkode" (see the module docstring).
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
    chosen = resolve_engine(sc, engine, tolerances)
    engine_note = _engine_note(sc, engine, chosen)
    wall = _time.perf_counter()
    bar = make_progress(progress, sc.t_end)
    from .storage import assemble
    try:
        if chosen == "compiled":
            from .dense_run import DenseOptions, run_dense
            dense = DenseOptions(**(integrator or {}))
            out = run_dense(sc, tout, rtol, atol, tolerances, dense, bar)
            method = dense.method
        elif chosen == "arkode":
            from .arkode_run import ArkodeOptions, run_arkode
            out = run_arkode(sc, tout, rtol, atol, tolerances, ArkodeOptions(**(integrator or {})), bar)
            method = out.stats["method_resolved"][0]  # the Butcher table depends on rtol (ArkodeOptions.table)
        else:
            from .integrate import IntegratorOptions
            from .located_run import run_located
            opts = IntegratorOptions(rtol=rtol, atol=atol, method=sc.method, **(integrator or {}))
            out = run_located(sc, tout, opts, tolerances, bar)
            method = opts.method
    finally:
        bar.close()
    if chosen == "cvodes":
        arrays = assemble(out.segments, sc.n, sc.params, sc.d_nom)
    else:  # the engines at scale: one BLAS thread for the metrics too (idle OpenBLAS threads spin)
        from .arkode_run import one_blas_thread
        with one_blas_thread():
            arrays = assemble(out.segments, sc.n, sc.params, sc.d_nom)
    meta = {"scenario": sc.to_dict(), "source": sc.source, "model_key": sc.model.key, "model": sc.model.name,
            "hypotheses": hypothesis_facts(sc, out.edges0), "seed": None if sc.random is None else sc.random["seed"],
            "tolerances": {"rtol": rtol, "atol": atol, "method": method,
                           "join_margin": sc.join_margin, "collision_mu": sc.collision_mu, **asdict(tolerances)},
            "versions": _versions(), "wall_time_s": _time.perf_counter() - wall, "native_error": "",
            "engine_note": engine_note,
            **out.stats}
    meta.update(meta["hypotheses"])
    return Trajectory(**arrays, status=out.status, message=out.message or "completed", events=out.events, meta=meta)
