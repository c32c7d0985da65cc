"""The reference simulator: RHS against an independent numpy closed loop, V, events, convergence."""
from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from analysis.model import build_model
from analysis.system import build_system
from flexflock_ref import Scenario, load_scenario, simulate
from flexflock_ref.integrate import IntegratorOptions, closed_loop
from flexflock_ref.metrics import lyapunov
from flexflock_ref.output import csv_text, write_csv, write_json_meta, write_npz
from tests.paths import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))
from baseline_numpy import NumpyFlock

MODELS = [(f, p, q) for f in ("quadratic", "cubic") for p in ("asp", "fixed") for q in ("quadratic", "log_barrier")]


@st.composite
def states(draw, n=4):
    x = draw(st.lists(st.floats(-1.5, 1.5), min_size=n, max_size=n))
    y = draw(st.lists(st.floats(0.4, 1.6), min_size=n, max_size=n))  # cubic: one side of y = 0
    th = draw(st.lists(st.floats(-3.2, 3.2), min_size=n, max_size=n))
    m = n * (n - 1) // 2
    d = draw(st.lists(st.floats(-3.0, 5.0), min_size=m, max_size=m))
    mask = draw(st.lists(st.booleans(), min_size=m, max_size=m))
    return np.array(x + y + th + d), np.array(mask)


@pytest.mark.parametrize("model", MODELS, ids=["/".join(m) for m in MODELS])
@given(sm=states())
def test_rhs_matches_independent_numpy(model, sm):
    z, mask = sm
    n = 4
    field, policy, pot = model
    pairs = np.array([(i, j) for i in range(n) for j in range(i + 1, n)])
    X = np.stack([z[:n], z[n:2 * n]], 1) * (-2.0 if field == "quadratic" else 1.0)
    if field == "cubic":
        X = np.stack([-4 * z[:n], -3 * z[n:2 * n] ** 2 - 2], 1)
    mu = np.linalg.norm(X[pairs[:, 1]] - X[pairs[:, 0]], axis=1)
    r = float(mu.max()) * 1.2 + 0.5   # every pair inside the barrier
    mu_ok = mu > 1e-3
    mask = mask & mu_ok
    p = np.array([2.0, 1.0, 1.3, r])
    cl = closed_loop(build_model(field, policy, pot), n, pairs, IntegratorOptions())
    ref = cl.rhs_value(z, p, mask.astype(float))
    nf = NumpyFlock(n, pairs[mask], field=field, policy=policy, potential=pot, d_nom=2.0, lam=1.0, k_f=1.3, r=r)
    zz = np.concatenate([z[:3 * n], z[3 * n:][mask]])
    out = nf.rhs(0.0, zz)
    np.testing.assert_allclose(ref[:3 * n], out[:3 * n], rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(ref[3 * n:][mask], out[3 * n:], rtol=1e-12, atol=1e-12)
    assert np.all(ref[3 * n:][~mask] == 0.0)  # inactive pairs: d frozen
    assert np.isclose(lyapunov(cl, z, p, mask), nf.lyapunov(zz), rtol=1e-12)


def test_lyapunov_matches_analysis_system():
    sc = load_scenario("paper_static_asp_cubic")
    m = build_model(sc.field, sc.policy, sc.potential)
    sysm = build_system(m, sc.n)
    rng = np.random.default_rng(1)
    z = np.concatenate([sc.x, sc.y, sc.theta, rng.uniform(0, 3, len(sysm.edges))])
    cl = closed_loop(m, sc.n, np.array(sysm.edges), IntegratorOptions())
    assert np.isclose(lyapunov(cl, z, sc.params, np.ones(len(sysm.edges))), float(sysm.V(z, sc.params)), rtol=1e-13)


def test_static_run_matches_numpy_solve_ivp():
    sc = load_scenario("paper_static_asp_cubic").with_overrides(t_end=10.0, samples=11)
    tr = simulate(sc, rtol=1e-11, atol=1e-13)
    nf = NumpyFlock(sc.n, tr.edges, field="cubic", policy="asp", d_nom=2.0, lam=1.0, k_f=1.0)
    z0 = np.concatenate([sc.x, sc.y, sc.theta, np.zeros(len(tr.edges))])
    res = nf.simulate(z0, 10.0, rtol=1e-11, atol=1e-13)
    assert tr.status == "ok"
    np.testing.assert_allclose(tr.final_state(), res.y[:15, -1], atol=1e-7)
    np.testing.assert_allclose(tr.d[-1], res.y[15:, -1], atol=1e-7)


def test_self_convergence():
    """Halving the tolerances 100 times (1e-7 -> 1e-9) moves the final state by at most 100 * rtol."""
    sc = load_scenario("paper_static_fixed_cubic").with_overrides(t_end=20.0, samples=5)
    coarse = simulate(sc, rtol=1e-7, atol=1e-9).final_state()
    fine = simulate(sc, rtol=1e-9, atol=1e-11).final_state()
    finest = simulate(sc, rtol=1e-11, atol=1e-13).final_state()
    assert np.max(np.abs(coarse - finest)) <= 100 * 1e-7
    assert np.max(np.abs(fine - finest)) <= 100 * 1e-9


@pytest.mark.parametrize("name", ["paper_static_asp_cubic", "paper_static_fixed_quadratic"])
def test_static_v_nonincreasing_and_facts(name):
    sc = load_scenario(name).with_overrides(t_end=20.0, samples=81)
    tr = simulate(sc)
    assert tr.status == "ok" and not tr.events
    assert np.all(np.diff(tr.V) <= 1e-9 * (1 + tr.V[:-1]))
    assert tr.active.all() and tr.edges.shape == (10, 2)
    assert np.all(tr.lambda2 > 0) and np.allclose(tr.lambda2, 5.0)  # K_5 has lambda_2 = 5
    assert tr.meta["initial_graph_connected"] and tr.meta["model_key"]
    E = ((tr.mu - 2.0) ** 2).sum(axis=1) / 11.0  # paper's E: 10 undirected edges, |E| + 1 = 11
    np.testing.assert_allclose(tr.E, E, rtol=1e-12)


def test_switching_events_located_and_recorded():
    sc = load_scenario("paper_switching_asp_cubic").with_overrides(t_end=2.0, samples=21)
    tr = simulate(sc)
    assert tr.status == "ok"
    joins = [e for e in tr.events if e.kind == "join"]
    assert joins, "the built-in switching scenario gains edges early"
    for ev in joins:
        assert 0 < ev.time <= 2.0
        assert abs(ev.values["mu"] - sc.r_join) < 1e-6       # located on the threshold
        assert ev.V_after > ev.V_before                      # log barrier: V jumps up at a join
    times = [e.time for e in tr.events]
    assert times == sorted(times)
    k = [tuple(p) for p in tr.edges.tolist()].index(joins[0].pair)
    after = tr.t > joins[0].time
    assert tr.active[after, k].all() and not tr.active[tr.t < joins[0].time, k].any()
    assert np.all(np.isnan(tr.mu[~tr.active])) and np.all(np.isfinite(tr.mu[tr.active]))
    assert np.all(tr.max_mu < sc.r) and np.all(tr.min_mu > 0)


def _leaving(action):
    # d_nom = 9 repels the close pair (1, 2) hard, which stretches (0, 2) out to r = 10
    return Scenario.from_dict({
        "model": {"field": "quadratic", "policy": "fixed", "potential": "quadratic", "d_nom": 9.0, "r": 10.0},
        "graph": {"kind": "radius"},
        "initial": {"x": [0.0, 4.6, 4.85], "y": [0.0, 0.0, 0.0], "theta": [0.0, 0.0, 3.14159]},
        "run": {"t_end": 2.0, "samples": 21, "on_range_reached": action}})


def test_range_reached_continue_then_leave():
    tr = simulate(_leaving("continue"))
    kinds = [(e.kind, e.pair) for e in tr.events]
    assert kinds[:2] == [("range_reached", (0, 2)), ("leave", (0, 2))]
    assert abs(tr.events[0].values["mu"] - 10.0) < 1e-6
    assert tr.status == "ok" and len(tr.t) == 21
    k = [tuple(p) for p in tr.edges.tolist()].index((0, 2))
    assert not tr.active[-1, k]


def test_range_reached_stop():
    tr = simulate(_leaving("stop"))
    assert tr.status == "stopped" and "range_reached" in tr.message
    assert tr.t[-1] == pytest.approx(tr.events[0].time)


def test_failure_keeps_trajectory():
    # a CVODES step budget far too small for this run: a failure, reported, samples before it kept
    sc = load_scenario("paper_static_asp_cubic").with_overrides(t_end=5.0, samples=11)
    tr = simulate(sc, integrator={"max_num_steps": 30})
    assert tr.status == "failed" and "CVODES" in tr.message
    assert 1 <= len(tr.t) < 11 and np.all(np.isfinite(tr.x))


def test_outputs(tmp_path):
    tr = simulate(load_scenario("paper_static_fixed_cubic").with_overrides(t_end=1.0, samples=5))
    write_npz(tmp_path / "o.npz", tr)
    write_csv(tmp_path / "o.csv", tr)
    write_json_meta(tmp_path / "o.json", tr, rerun="flexflock simulate x")
    z = np.load(tmp_path / "o.npz")
    for k in ("t", "x", "y", "theta", "edges", "active", "d", "mu", "s", "e", "V", "E", "E_asp", "Dstar"):
        assert k in z
    lines = csv_text(tr).splitlines()
    assert lines[0].split(",")[:2] == ["t", "x_0"] and len(lines[0].split(",")) == 16 and len(lines) == 6
    import json
    meta = json.loads((tmp_path / "o.json").read_text())
    assert meta["status"] == "ok" and meta["rerun"] and meta["versions"]["casadi"]
    assert not list(tmp_path.glob(".*"))  # no temporaries left behind


#: the Verlet test's skin (see its docstring)
VERLET_SKIN = 0.02


@pytest.mark.slow
def test_verlet_list_matches_all_pairs():
    """The Verlet candidate list changes no result, even when it goes stale within one detection step.

    A tiny skin makes the list stale before the first detection point after every refresh (the case that
    once looped forever refreshing at the same state); the run must shorten its steps and agree with the
    all-pairs run. Skin 0.02: about 120 refreshes and 130 shortened steps (0.002 made ~1200, 25 s); planted
    refresh bugs fail here (d or the active set not carried over; without the shortening the run never ends)."""
    import dataclasses

    from flexflock_ref.graph import GRAPH_TOL
    from flexflock_ref.simulate import SIM_TOL
    sc = load_scenario("paper_switching_asp_cubic").with_overrides(t_end=1.0, samples=5)
    # tight tolerances: ~10^2 refreshes each restart CVODES, and at rtol 1e-9 that alone moves the
    # final state by ~5e-5 (about what halving rtol 1e-9 does); at 1e-12 the runs agree to ~6e-8
    tol = {"rtol": 1e-12, "atol": 1e-14}
    ref = simulate(sc, **tol)
    tight = dataclasses.replace(SIM_TOL, graph=dataclasses.replace(GRAPH_TOL, all_pairs_max=1, skin=VERLET_SKIN))
    tr = simulate(sc, tolerances=tight, **tol)
    assert tr.status == "ok", tr.message
    assert tr.meta["n_candidate_rebuilds"] > 5
    assert [(e.kind, e.pair) for e in tr.events] == [(e.kind, e.pair) for e in ref.events]
    np.testing.assert_allclose([e.time for e in tr.events], [e.time for e in ref.events], atol=1e-8)
    np.testing.assert_allclose(tr.final_state(), ref.final_state(), rtol=0, atol=1e-6)


def test_pointwise_helpers_match_per_column_evaluation():
    """The mapped helpers (gradient points, mu) agree column by column with single evaluations."""
    from flexflock_ref.graph import all_pairs, gradient_points
    rng = np.random.default_rng(3)
    n = 6
    cl = closed_loop(build_model("cubic", "asp", "quadratic"), n, all_pairs(n), IntegratorOptions())
    Z = rng.normal(size=(cl.nz, 5))
    X = cl.X_many(Z)
    mu = cl.mu_many(Z)
    for k in range(Z.shape[1]):
        Xk = gradient_points("cubic", Z[:n, k], Z[n:2 * n, k])
        np.testing.assert_allclose(X[k], Xk, rtol=1e-13)
        np.testing.assert_allclose(mu[:, k], np.linalg.norm(Xk[cl.pairs[:, 1]] - Xk[cl.pairs[:, 0]], axis=1),
                                   rtol=1e-12)


def test_native_backend_matches_sx():
    """The compiled right-hand side, Jacobian and mapped metrics give the SX path's trajectory."""
    from flexflock_ref.native.build import native_available
    if not native_available():
        pytest.skip("no C compiler on this machine")
    sc = load_scenario("paper_switching_asp_cubic").with_overrides(t_end=1.0, samples=6)
    sx = simulate(sc, integrator={"native": "off"})
    nat = simulate(sc, integrator={"native": "on"})
    assert sx.meta["backend"] == ["sx"] and nat.meta["backend"] == ["native"], nat.meta["native_error"]
    assert [(e.kind, e.pair) for e in nat.events] == [(e.kind, e.pair) for e in sx.events]
    for key in ("x", "y", "theta", "V", "E_asp"):
        np.testing.assert_allclose(getattr(nat, key), getattr(sx, key), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(nat.mu[nat.active], sx.mu[sx.active], rtol=1e-12)


def test_threads_share_cached_closed_loops_safely():
    """Closed loops (and their bound buffers) are shared through a cache: concurrent runs must not mix."""
    from concurrent.futures import ThreadPoolExecutor
    scs = [load_scenario("paper_static_asp_cubic").with_overrides(t_end=2.0 + 0.5 * k, samples=21) for k in range(4)]
    serial = [simulate(sc).final_state() for sc in scs]
    with ThreadPoolExecutor(max_workers=4) as ex:
        for _ in range(3):
            par = list(ex.map(lambda sc: simulate(sc).final_state(), scs))
            for a, b in zip(par, serial):
                np.testing.assert_array_equal(a, b)


def test_lambda2_decides_connectivity_as_the_edge_search():
    """lambda_2 (dense below GraphOptions.dense_lambda2_max_n, where the eigenvalue itself decides
    connectivity; sparse above): exactly 0 on every disconnected graph, the full spectrum's second
    eigenvalue on connected ones, paths (the smallest lambda_2 of a connected graph) included."""
    from scipy.linalg import eigvalsh

    from flexflock_ref.graph import is_connected, lambda2, laplacian, pairs_within
    rng = np.random.default_rng(7)
    seen = {True: 0, False: 0}
    for trial in range(60):
        n = int(rng.choice([2, 3, 12, 100, 300, 301, 420]))
        if trial % 6 == 0:
            e = np.stack([np.arange(n - 1), np.arange(1, n)], axis=1)  # a path
        else:
            e = pairs_within(rng.uniform(0.0, 1.3 * np.sqrt(n), (n, 2)), float(rng.uniform(0.8, 2.2)))
        lam, conn = lambda2(n, e), is_connected(n, e)
        seen[conn] += 1
        if not conn:
            assert lam == 0.0
            continue
        full = eigvalsh(laplacian(n, e).toarray())[1]
        np.testing.assert_allclose(lam, full, rtol=1e-9, atol=1e-12)
    assert seen[True] >= 10 and seen[False] >= 10
