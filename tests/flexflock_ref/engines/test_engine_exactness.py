"""The suite every engine of the engine table must pass (parametrised over ``ENGINE_TABLE``; an engine not
available on this machine is skipped with its reason): against the reference path (engine "cvodes" on
CasADi's SX virtual machine, events located by re-integration), at tight tolerances, the same event
sequence (kinds, pairs, order), event times to 1e-8, final state to 1e-6 (issue 13 item 4); the protocol
(options type, side-effect-free probe, one metadata type). "cvodes" itself runs the suite too (on its
default options, which switch to the compiled library; the Verlet test excepted, see there). Engine-specific
checks stay in test_compiled_engine.py and test_arkode_engine.py."""
from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from flexflock_ref import load_scenario, simulate
from flexflock_ref.engines.base import EngineMeta
from flexflock_ref.engines.cvodes import CvodesEngine
from flexflock_ref.engines.table import ENGINE_TABLE
from flexflock_ref.families import lattice_scenario
from flexflock_ref.graph import GRAPH_TOL
from flexflock_ref.integrate import CvodesOptions
from flexflock_ref.models import model_of
from flexflock_ref.simulate import SIM_TOL

TIGHT = {"rtol": 1e-12, "atol": 1e-14}
#: the reference: CVODES on the SX virtual machine (no native library)
REFERENCE = CvodesEngine(CvodesOptions(native="off"))


@functools.cache
def _unavailable(name: str) -> str:
    """Why engine ``name`` cannot run here ("" when it can); asked once per process."""
    ok, why = ENGINE_TABLE[name].available(model_of("quadratic", "asp", "quadratic"))
    return "" if ok else f"engine {name!r} unavailable here: {why}"


#: every engine of the table; one that is unavailable here is skipped when its test starts (the probe needs the
#: lowered model: asked at collection, every pytest-xdist worker derived it before running anything)
ENGINES = list(ENGINE_TABLE)


@pytest.fixture(autouse=True)
def _skip_unless_available(request):
    callspec = getattr(request.node, "callspec", None)
    if callspec is not None and "engine" in callspec.params and _unavailable(callspec.params["engine"]):
        pytest.skip(_unavailable(callspec.params["engine"]))


@functools.cache
def _reference_run(sc):
    """The reference path of ``sc`` at TIGHT tolerances, run once per process: every engine's parameter of a
    test compares against the same deterministic run (it was repeated for each engine, ~2.5 CPU s each on
    the log-barrier lattice). Callers only read it."""
    return simulate(sc, engine=REFERENCE, **TIGHT)


def _same_events(got, ref, t_tol=1e-8):
    assert [(e.kind, e.pair) for e in got.events] == [(e.kind, e.pair) for e in ref.events]
    np.testing.assert_allclose([e.time for e in got.events], [e.time for e in ref.events], rtol=0, atol=t_tol)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("potential", ["quadratic", "log_barrier"])
@pytest.mark.slow
def test_event_sequence_equals_the_located_path(engine, potential):
    """Small radius graph with switches: same events as the CVODES engine, times to 1e-8, state to 1e-6."""
    sc = lattice_scenario(12, potential=potential, t_end=3.0)
    ref = _reference_run(sc)
    got = simulate(sc, engine=engine, **TIGHT)
    assert ref.status == got.status == "ok", (ref.message, got.message)
    assert len(ref.events) >= 5  # the scenario switches: the comparison is not vacuous
    _same_events(got, ref)
    np.testing.assert_allclose(got.final_state(), ref.final_state(), rtol=0, atol=1e-6)
    if potential == "quadratic":
        # (the log barrier's potential of an edge at mu = r (1 - 1e-3), just joined, changes by ~4e3
        # per unit of mu: V there is ill-conditioned in the event time, so it is not compared)
        for side in ("V_before", "V_after"):
            np.testing.assert_allclose([getattr(e, side) for e in got.events],
                                       [getattr(e, side) for e in ref.events], rtol=1e-8)
    assert got.meta["engine"] == engine and ref.meta["engine"] == "cvodes"


@pytest.mark.parametrize("engine", ENGINES)
def test_static_graph_equals_the_located_path(engine):
    sc = load_scenario("paper_static_asp_cubic").with_overrides(t_end=10.0, samples=11)
    ref = _reference_run(sc)
    got = simulate(sc, engine=engine, **TIGHT)
    np.testing.assert_allclose(got.x, ref.x, rtol=0, atol=1e-6)
    np.testing.assert_allclose(got.V, ref.V, rtol=1e-7)


#: the engine object each engine name runs the Verlet test on (see its docstring), and that test's skin
VERLET_ENGINE = {"cvodes": REFERENCE}
VERLET_SKIN = 0.02


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.slow
def test_verlet_refreshes_change_nothing(engine):
    """A tiny skin forces many candidate-list refreshes; the run equals the all-pairs run.

    "cvodes" runs on the SX path here (``VERLET_ENGINE``): its closed loop is built per candidate list, so on
    its default options every refreshed list integrated ``native_after`` times was compiled by gcc (about 45
    libraries, > 60 CPU s, each used once). Outside this test that never happens: a Verlet list starts above
    ``all_pairs_max`` pairs, far above ``native_max_states``; the compiled path equals the SX path bit for bit
    (test_simulate.py::test_native_backend_matches_sx), and a refresh on it runs in
    test_simulate.py::test_verlet_list_matches_all_pairs. Skin 0.02: about 110 refreshes on "cvodes" (0.01 made
    about 210); every engine fails here with a refresh that does not carry d or the active set over."""
    sc = lattice_scenario(12, t_end=2.0)
    run_on = VERLET_ENGINE.get(engine, engine)
    ref = simulate(sc, engine=run_on, **TIGHT)
    tight = dataclasses.replace(SIM_TOL, graph=dataclasses.replace(GRAPH_TOL, all_pairs_max=1, skin=VERLET_SKIN))
    got = simulate(sc, engine=run_on, tolerances=tight, **TIGHT)
    assert got.meta["n_candidate_rebuilds"] > 5
    _same_events(got, ref)
    np.testing.assert_allclose(got.final_state(), ref.final_state(), atol=1e-6)


@pytest.mark.parametrize("engine", ENGINES)
def test_the_engine_object_equals_its_name(engine):
    """simulate(engine=<object>) and simulate(engine=<name>) are the same run; the options are the engine's
    own frozen type, and the metadata has the protocol's types."""
    obj = ENGINE_TABLE[engine]
    assert dataclasses.is_dataclass(obj.options) and isinstance(obj.options, obj.options_type)
    with pytest.raises(dataclasses.FrozenInstanceError):
        obj.options.__setattr__(dataclasses.fields(obj.options)[0].name, None)
    sc = lattice_scenario(12, t_end=1.0)
    by_name, by_object = simulate(sc, engine=engine), simulate(sc, engine=obj)
    np.testing.assert_array_equal(by_name.final_state(), by_object.final_state())
    assert [(e.kind, e.pair, e.time) for e in by_name.events] == [(e.kind, e.pair, e.time) for e in by_object.events]
    meta = by_object.meta
    assert meta["engine"] == engine
    common = {f.name for f in dataclasses.fields(EngineMeta)} - {"counters", "notes", "method"}
    for key in common:
        want = list if key in ("method_resolved", "backend", "linear_algebra") else (int if key == "n_candidate_rebuilds"
                                                                                       else str)
        assert isinstance(meta[key], want), (key, meta[key])


@pytest.mark.parametrize("engine", ENGINES)
def test_an_unknown_option_is_refused(engine):
    from flexflock_base.errors import InvalidArgument
    with pytest.raises(InvalidArgument, match="no option 'no_such_option'"):
        ENGINE_TABLE[engine].configured(no_such_option=1)


def test_the_probe_compiles_nothing(tmp_path, monkeypatch):
    """available() of every engine of the table builds no library (none is even looked up) and writes
    nothing to the cache."""
    from flexflock_ref.native import arkode_library, topology_kernels
    model = model_of("cubic", "fixed", "log_barrier")  # the model itself is cached (lowered) when it is made
    monkeypatch.setenv("FLEXFLOCK_CACHE", str(tmp_path))
    libraries = (topology_kernels.library, arkode_library.library)
    before = [f.cache_info()[:2] for f in libraries]
    for engine in ENGINE_TABLE.values():
        engine.available(model)
    assert [f.cache_info()[:2] for f in libraries] == before
    assert not any(tmp_path.iterdir())
