"""Engine "arkode": SUNDIALS ARKODE (ERKStep, root finding, dense output) in C on the compiled kernels.

Exactness against the reference path (engine "cvodes", events located by re-integration): same event
sequence (kinds, pairs, order), event times to 1e-8 and final state to 1e-6 at tight tolerances; the
switches applied in the C glue equal those applied by :func:`flexflock_ref.events.apply_events`; the
glue's compiled vector operations equal SUNDIALS' own; "auto" falls back to "compiled" where the
library is missing.
"""
from __future__ import annotations

import numpy as np
import pytest

from flexflock_ref import simulate
from flexflock_ref.engines.arkode import ArkodeEngine
from flexflock_ref.engines.cvodes import CvodesEngine
from flexflock_ref.families import lattice_scenario
from flexflock_ref.integrate import CvodesOptions
from flexflock_ref.simulate import SIM_TOL, resolve_engine
from tests.planted.engines import have_arkode


@pytest.fixture(autouse=True, scope="module")
def _needs_arkode():
    """Skip where the engine cannot build. Asked when the module's first test starts, not at collection: the
    probe derives the quadratic model and compiles the library, which every pytest-xdist worker would do
    while collecting (the one that never runs these tests waiting on the other's gcc)."""
    if not have_arkode():
        pytest.skip("no gcc or libsundials-dev on this machine")

TIGHT = {"rtol": 1e-12, "atol": 1e-14}
REFERENCE = CvodesEngine(CvodesOptions(native="off"))


def _same_events(got, ref, t_tol=1e-8):
    assert [(e.kind, e.pair) for e in got.events] == [(e.kind, e.pair) for e in ref.events]
    np.testing.assert_allclose([e.time for e in got.events], [e.time for e in ref.events], rtol=0, atol=t_tol)


def test_run_metadata_records_the_c_path():
    """The C glue applied the switches, a verifying step gave the event states at tight tolerances, and the
    counters are filled (the exactness itself: test_engine_exactness.py)."""
    got = simulate(lattice_scenario(12, t_end=3.0), engine="arkode", **TIGHT)
    assert len(got.events) >= 5
    assert got.meta["engine"] == "arkode" and got.meta["event_application"] == "C glue"
    assert got.meta["event_state"] == "verifying step" and got.meta["verifying_steps"] >= len(got.events) // 2
    assert got.meta["root_returns"] >= 1 and got.meta["rhs_evaluations"] > got.meta["steps"]


def test_collisions_fire_once_per_crossing():
    """Collisions with "continue" (a threshold crossed and stayed below): each recorded once, as on the
    located path (the glue once logged each twice: the verified state sat a rounding error above)."""
    sc = lattice_scenario(12, t_end=3.0).with_overrides(collision_mu=1.95)
    ref = simulate(sc, engine=REFERENCE, **TIGHT)
    assert sum(e.kind == "collision" for e in ref.events) >= 5
    for apply in ("c", "python"):
        got = simulate(sc, engine="arkode", integrator={"apply": apply}, **TIGHT)
        _same_events(got, ref)
        np.testing.assert_allclose(got.final_state(), ref.final_state(), rtol=0, atol=1e-6)


@pytest.mark.slow
def test_stop_on_range_reached_equals_the_located_path():
    """on_range_reached = "stop": the events go back to Python (apply_events) and the run stops at the
    first range_reached, at the located path's time and state. (N = 16, seed 1: stops at t = 0.75 after 18
    joins, soon enough for the reference path to be cheap.)"""
    sc = lattice_scenario(16, seed=1, t_end=1.0).with_overrides(on_range_reached="stop")
    ref = simulate(sc, engine=REFERENCE, **TIGHT)
    got = simulate(sc, engine="arkode", **TIGHT)
    assert ref.status == got.status == "stopped", (ref.message, got.message)
    assert got.events[-1].kind == "range_reached"
    assert got.meta["event_application"].startswith("python")
    _same_events(got, ref)
    np.testing.assert_allclose(got.t[-1], ref.t[-1], atol=1e-8)
    np.testing.assert_allclose(got.final_state(), ref.final_state(), rtol=0, atol=1e-6)


def test_switches_in_c_equal_apply_events():
    """The glue's batches (order, d of a new edge, V before/after) equal events.apply_events."""
    sc = lattice_scenario(60, t_end=1.0)
    c = simulate(sc, engine="arkode")
    py = simulate(sc, engine="arkode", integrator={"apply": "python"})
    assert len(c.events) >= 20
    assert [(e.kind, e.pair, e.time) for e in c.events] == [(e.kind, e.pair, e.time) for e in py.events]
    np.testing.assert_array_equal(c.final_state(), py.final_state())
    for side in ("V_before", "V_after"):  # the sums' order differs (C sequential, numpy pairwise)
        np.testing.assert_allclose([getattr(e, side) for e in c.events], [getattr(e, side) for e in py.events],
                                   rtol=1e-12)


def test_compiled_vector_operations_equal_sundials_own():
    """The N_Vector operations compiled with the glue give SUNDIALS' own results (to rounding)."""
    sc = lattice_scenario(60, t_end=1.0)
    fast = simulate(sc, engine="arkode")
    lib = simulate(sc, engine="arkode", integrator={"vector_ops": "sundials"})
    _same_events(fast, lib, t_tol=1e-12)
    assert fast.meta["steps"] == lib.meta["steps"]
    np.testing.assert_allclose(fast.final_state(), lib.final_state(), rtol=0, atol=1e-10)


def test_agrees_with_the_compiled_engine_at_scale():
    """N = 100 at the benchmark's tolerances: the same joins and leaves as the scipy engine's up to the
    events that tolerance moves, and E_asp to the tolerance's level."""
    sc = lattice_scenario(100, t_end=2.0)
    a = simulate(sc, engine="arkode")
    b = simulate(sc, engine="compiled")
    ka = [(e.kind, e.pair) for e in a.events]
    kb = [(e.kind, e.pair) for e in b.events]
    assert len(ka) >= 100 and len(set(ka) ^ set(kb)) <= 0.05 * len(ka)
    np.testing.assert_allclose(a.E_asp[-1], b.E_asp[-1], rtol=1e-2)


def test_auto_takes_arkode_and_falls_back_to_compiled(monkeypatch):
    """"auto" takes "arkode" for large radius graphs; with the library unavailable it takes "compiled"
    and says why in the metadata; an explicit "arkode" is then refused."""
    from flexflock_base.errors import InvalidArgument
    big = lattice_scenario(SIM_TOL.compiled_min_n + 1, t_end=0.2)
    assert resolve_engine(big, "auto") == "arkode"
    tr = simulate(big)
    assert tr.meta["engine"] == "arkode" and tr.meta["engine_note"] == ""
    assert tr.meta["linear_algebra"] == ["none (explicit method)"]
    monkeypatch.setattr(ArkodeEngine, "available", lambda self, model: (False, "libsundials_arkode not found (test)"))
    assert resolve_engine(big, "auto") == "compiled"
    tr = simulate(big)
    assert tr.meta["engine"] == "compiled" and "libsundials_arkode not found (test)" in tr.meta["engine_note"]
    with pytest.raises(InvalidArgument, match="not available"):
        simulate(big, engine="arkode")


def test_missing_library_is_reported_not_raised(monkeypatch):
    """The probe: no SUNDIALS on the library path means unavailable with a reason, not an exception."""
    import ctypes.util

    from flexflock_ref.models import model_of
    from flexflock_ref.native import arkode_library
    real = ctypes.util.find_library
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None if "sundials" in name else real(name))
    real_cdll = ctypes.CDLL

    def cdll(name, *a, **kw):  # the probe's direct load of the development link fails too
        if "sundials" in str(name):
            raise OSError(f"{name}: cannot open shared object file (test)")
        return real_cdll(name, *a, **kw)
    monkeypatch.setattr(ctypes, "CDLL", cdll)
    arkode_library.find_arkode.cache_clear()
    try:
        ok, why = ArkodeEngine().available(model_of("quadratic", "asp", "quadratic"))
    finally:
        arkode_library.find_arkode.cache_clear()  # the next caller probes the real library path again
    assert not ok and "sundials" in why


def test_bad_options_are_refused():
    from flexflock_base.errors import InvalidArgument
    from flexflock_ref.engines.arkode import ArkodeOptions
    for kw in ({"verify": "maybe"}, {"apply": "fortran"}, {"vector_ops": "gpu"}, {"table": "RK4"},
               {"table": "DORMAND_PRINCE_7_4_5"}, {"loose_table": "auto"}, {"tight_table": "x"},
               {"tight_below_rtol": 0.0}, {"tight_below_rtol": float("nan")}):
        with pytest.raises(InvalidArgument):
            ArkodeOptions(**kw)


def test_butcher_table_by_tolerance_recorded_and_used():
    """"auto": ARK3(2)4L[2]SA's explicit table at the loose default rtol, Dormand-Prince 5(4) at tight ones; an
    explicit table is taken; the run's metadata names it, and the right-hand sides per step show the C
    side stepped with it (4 stages against 7)."""
    from flexflock_ref.engines.arkode import ArkodeOptions
    assert ArkodeOptions().resolve_table(1e-6) == "ARKODE_ARK324L2SA_ERK_4_2_3"
    assert ArkodeOptions().resolve_table(1e-9) == "ARKODE_DORMAND_PRINCE_7_4_5"
    sc = lattice_scenario(60, t_end=1.0)
    loose = simulate(sc, engine="arkode")
    dp = simulate(sc, engine="arkode", integrator={"table": "ARKODE_DORMAND_PRINCE_7_4_5"})
    tight = simulate(sc, engine="arkode", **TIGHT)
    assert loose.meta["method_resolved"] == ["ERKStep ARKODE_ARK324L2SA_ERK_4_2_3"]
    assert loose.meta["tolerances"]["method"] == "ERKStep ARKODE_ARK324L2SA_ERK_4_2_3"
    assert dp.meta["method_resolved"] == tight.meta["method_resolved"] == ["ERKStep ARKODE_DORMAND_PRINCE_7_4_5"]
    per_step = {k: tr.meta["rhs_evaluations"] / tr.meta["step_attempts"] for k, tr in (("ark324", loose), ("dp", dp))}
    # 4 stages against 7 (6 with FSAL), with room for the resets' extra evaluations
    assert per_step["ark324"] <= 4.5 and per_step["dp"] >= 6.0, per_step
    # the two tables at the loose rtol: the same switches (the events the tolerance moves aside)
    # and E_asp at the tolerance's level, both against the tight run
    ref = [(e.kind, e.pair) for e in tight.events]
    for tr in (loose, dp):
        got = [(e.kind, e.pair) for e in tr.events]
        assert len(ref) >= 20 and len(set(got) ^ set(ref)) <= max(2, 0.03 * len(ref))
        np.testing.assert_allclose(tr.E_asp[-1], tight.E_asp[-1], rtol=1e-4)
