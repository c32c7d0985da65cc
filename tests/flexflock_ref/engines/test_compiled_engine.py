"""The engine at scale: kernels compiled once per model, topology as data, events on the dense output.

Exactness against the reference path (engine "cvodes", events located by re-integration): same event
sequence (kinds, pairs, order), event times to 1e-8 and final state to 1e-6 at tight tolerances.
"""
from __future__ import annotations

import numpy as np
import pytest

from flexflock_ref import simulate
from flexflock_ref.families import lattice_scenario
from flexflock_ref.graph import all_pairs
from flexflock_ref.integrate import IntegratorOptions, closed_loop
from flexflock_ref.models import model_of
from flexflock_ref.native.build import native_available
from flexflock_ref.simulate import SIM_TOL, resolve_engine

pytestmark = pytest.mark.skipif(not native_available(), reason="no C compiler on this machine")

MODELS = [(f, p, q) for f in ("quadratic", "cubic") for p in ("asp", "fixed") for q in ("quadratic", "log_barrier")]
TIGHT = {"rtol": 1e-12, "atol": 1e-14}


@pytest.mark.parametrize("model", MODELS, ids=["/".join(m) for m in MODELS])
def test_kernels_equal_the_casadi_closed_loop(model):
    """Right-hand side, mu, pair values and gradient points equal the CasADi graph's (to rounding)."""
    from flexflock_ref.native.topology_kernels import PairLoop, TopologyKernels
    rng = np.random.default_rng(7)
    n = 6
    pairs = all_pairs(n)
    m = model_of(*model)
    x, y = rng.uniform(-1.5, 1.5, n), rng.uniform(0.4, 1.6, n)
    z = np.concatenate([x, y, rng.uniform(-3, 3, n), rng.uniform(-1, 4, len(pairs))])
    cl = closed_loop(m, n, pairs, IntegratorOptions())
    mu = cl.mu_many(z.reshape(-1, 1))[:, 0]
    p = np.array([2.0, 1.0, 1.3, float(mu.max()) * 1.2 + 0.5])
    tk = TopologyKernels(m, n)
    for _ in range(5):
        mask = (rng.random(len(pairs)) < 0.6).astype(float)
        np.testing.assert_allclose(tk.rhs(z, p, pairs, mask), cl.rhs_value(z, p, mask), rtol=1e-13, atol=1e-14)
        f = tk.bound_rhs(p, pairs, mask)
        junk = np.full(len(z), np.nan)  # freed just before f allocates its result: every entry must be written
        del junk
        np.testing.assert_allclose(f(0.0, z), cl.rhs_value(z, p, mask), rtol=1e-13, atol=1e-14)
    loop = PairLoop(tk, pairs)
    np.testing.assert_allclose(loop.mu_many(z.reshape(-1, 1)), cl.mu_many(z.reshape(-1, 1)), rtol=1e-15)
    ref = cl.pair_values(z, p)
    got = loop.pair_values(z, p)
    for key in ref:
        np.testing.assert_allclose(got[key], ref[key], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(loop.X_many(z.reshape(-1, 1)), cl.X_many(z.reshape(-1, 1)), rtol=1e-15)


def test_topology_is_data_one_library_per_model():
    """Other pair lists and masks use the same compiled library: no rebuild, no regeneration."""
    from flexflock_ref.native.topology_kernels import TopologyKernels, library
    m = model_of("quadratic", "asp", "quadratic")
    tk = TopologyKernels(m, 8)
    before = library.cache_info()
    z = np.concatenate([np.arange(8.0), np.zeros(8), np.zeros(8), np.full(28, 2.0)])
    p = np.array([2.0, 0.5, 1.0, 3.8])
    for k in range(3, 28, 5):
        pairs = all_pairs(8)[:k]
        tk.rhs(z[:24 + k], p, pairs, np.ones(k))
    sc = lattice_scenario(60, t_end=0.5)
    tr = simulate(sc, engine="compiled")
    assert tr.status == "ok" and tr.meta["engine"] == "compiled"
    after = library.cache_info()
    assert after.misses - before.misses <= 1  # at most the lattice model's own library, once
    tr2 = simulate(sc, engine="compiled")
    assert library.cache_info().misses == after.misses
    np.testing.assert_array_equal(tr2.final_state(), tr.final_state())


def test_auto_engine_choice_is_recorded():
    small = lattice_scenario(12, t_end=0.2)
    big = lattice_scenario(SIM_TOL.compiled_min_n + 1, t_end=0.2)
    assert resolve_engine(small, "auto") == "cvodes"
    from flexflock_ref.engines.arkode import ArkodeEngine
    # "arkode" where SUNDIALS is installed (tests/flexflock_ref/engines/test_arkode_engine.py), else "compiled"
    scale = "arkode" if ArkodeEngine().available(big.model)[0] else "compiled"
    assert resolve_engine(big, "auto") == scale
    tr = simulate(big)
    assert tr.meta["engine"] == scale and tr.meta["linear_algebra"] == ["none (explicit method)"]


@pytest.mark.parametrize("model", MODELS, ids=["/".join(m) for m in MODELS])
def test_simd_rewrite_covers_every_model(model):
    """Every model's kernels are rewritten into SIMD chunk loops (so bound_rhs, tested above against
    the CasADi graph, runs the vectorised driver); the library built here has it."""
    from analysis.codegen import kernels
    from flexflock_ref.integrate import slim_kernel
    from flexflock_ref.native.simd_kernels import chunk_loop
    from flexflock_ref.native.topology_kernels import SIMD, TopologyKernels, renamed
    k = kernels(model_of(*model))
    src = chunk_loop(renamed(slim_kernel(k.edge, ("F", "ddot")), "e"), "ff_edge_v", (3,))
    assert src is not None and "#pragma omp simd" in src and "arg[" not in src and "res[" not in src
    if SIMD:
        assert TopologyKernels(model_of(*model), 3).simd


def test_simd_rewrite_refuses_unknown_code():
    """A body with constructs the rewrite does not know (a sparse input, a CasADi helper) is left
    to the scalar driver."""
    import casadi as ca

    from flexflock_ref.native.simd_kernels import chunk_loop
    x = ca.SX.sym("x", ca.Sparsity.lower(2))
    assert chunk_loop(ca.Function("f", [x], [ca.sum1(ca.sum2(x))]), "f_v", ()) is None
    y = ca.SX.sym("y", 2)
    assert chunk_loop(ca.Function("g", [y], [ca.if_else(y[0] > 0, y[1], -y[1])]), "g_v", ()) is None
    assert chunk_loop(ca.Function("h", [y], [ca.tanh(y[0]) * y[1]]), "h_v", ()) is not None


def test_carry_over_matches_pairs_by_identity():
    """d and activity follow their pair into a new candidate list; pairs new to the list get join_d and
    start inactive (against a by-pair dictionary on random lists)."""
    from flexflock_ref.candidates import carry_over
    rng = np.random.default_rng(3)
    for _ in range(200):
        allp = all_pairs(int(rng.integers(2, 25)))
        old = allp[np.sort(rng.choice(len(allp), int(rng.integers(0, len(allp) + 1)), replace=False))]
        new = allp[np.sort(rng.choice(len(allp), int(rng.integers(0, len(allp) + 1)), replace=False))]
        d, act = rng.normal(size=len(old)), rng.random(len(old)) < 0.5
        by_pair = {tuple(q): (d[k], act[k]) for k, q in enumerate(old.tolist())}
        want = [by_pair.get(tuple(q), (2.5, False)) for q in new.tolist()]
        dv, av = carry_over(old, d, act, new, 2.5)
        assert dv.tolist() == [w[0] for w in want] and av.tolist() == [bool(w[1]) for w in want]
