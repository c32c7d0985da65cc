"""The two engines at scale ("compiled": scipy stepping; "arkode": SUNDIALS ARKODE in C) against the reference
path (engine "cvodes", events located by re-integration), at tight tolerances: the same event sequence
(kinds, pairs, order), event times to 1e-8, final state to 1e-6 (issue 13 item 4). Engine-specific checks
stay in test_compiled_engine.py and test_arkode_engine.py."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexflock_ref import load_scenario, simulate
from flexflock_ref.families import lattice_scenario
from flexflock_ref.graph import GRAPH_TOL
from flexflock_ref.native.build import native_available
from flexflock_ref.simulate import SIM_TOL
from tests.planted.engines import have_arkode

TIGHT = {"rtol": 1e-12, "atol": 1e-14}


ENGINES = [pytest.param("compiled", marks=pytest.mark.skipif(not native_available(), reason="no C compiler")),
           pytest.param("arkode", marks=pytest.mark.skipif(not have_arkode(), reason="no gcc or libsundials-dev"))]


def _same_events(got, ref, t_tol=1e-8):
    assert [(e.kind, e.pair) for e in got.events] == [(e.kind, e.pair) for e in ref.events]
    np.testing.assert_allclose([e.time for e in got.events], [e.time for e in ref.events], rtol=0, atol=t_tol)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("potential", ["quadratic", "log_barrier"])
def test_event_sequence_equals_the_located_path(engine, potential):
    """Small radius graph with switches: same events as the CVODES engine, times to 1e-8, state to 1e-6."""
    sc = lattice_scenario(12, potential=potential, t_end=3.0)
    ref = simulate(sc, engine="cvodes", integrator={"native": "off"}, **TIGHT)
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
    ref = simulate(sc, engine="cvodes", integrator={"native": "off"}, **TIGHT)
    got = simulate(sc, engine=engine, **TIGHT)
    np.testing.assert_allclose(got.x, ref.x, rtol=0, atol=1e-6)
    np.testing.assert_allclose(got.V, ref.V, rtol=1e-7)


@pytest.mark.parametrize("engine", ENGINES)
def test_verlet_refreshes_change_nothing(engine):
    """A tiny skin forces many candidate-list refreshes; the run equals the all-pairs run."""
    sc = lattice_scenario(12, t_end=2.0)
    ref = simulate(sc, engine=engine, **TIGHT)
    tight = dataclasses.replace(SIM_TOL, graph=dataclasses.replace(GRAPH_TOL, all_pairs_max=1, skin=0.01))
    got = simulate(sc, engine=engine, tolerances=tight, **TIGHT)
    assert got.meta["n_candidate_rebuilds"] > 5
    _same_events(got, ref)
    np.testing.assert_allclose(got.final_state(), ref.final_state(), atol=1e-6)
