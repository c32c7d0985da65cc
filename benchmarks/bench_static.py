"""Benchmark of the simulator on a static graph against a plain numpy + LSODA implementation.

Run: ``python benchmarks/bench_static.py [--n 1000] [--t-end 10] [--engines auto,cvodes,compiled,arkode] [--costs]``.

The scenario: the jittered lattice of :func:`flexflock_ref.families.lattice_scenario` (N = 1000: 12
neighbours, about 6000 edges) with its initial radius graph frozen into a static edge list
(``graph.kind = "edges"``), quadratic potential -- no switches, one ODE of 3N + M states. The
baseline integrates the same ODE (``benchmarks/baseline_numpy.NumpyFlock``, written from the paper's
equations) with ``solve_ivp(method="LSODA")`` at the scenario's rtol/atol and the same output times,
in this process, with one BLAS thread as the scale engines use. Printed per engine: CPU and wall time,
the final-state difference to the baseline, and the ratio flexflock / baseline (above 1: flexflock is
slower). ``--costs`` first measures the right-hand-side costs behind engine "auto"'s ranking
(``flexflock_ref.engines.base.EngineCosts``). Nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline_numpy import NumpyFlock

from flexflock_base.errors import InvalidArgument
from flexflock_ref import simulate
from flexflock_ref.families import lattice_scenario
from flexflock_ref.graph import gradient_points, initial_edges


def static_scenario(n: int, t_end: float):
    """The lattice with its initial radius graph as a static edge list (quadratic potential)."""
    sc = lattice_scenario(n, t_end=t_end)
    e0 = initial_edges(sc, gradient_points(sc.model, np.array(sc.x), np.array(sc.y)))
    return sc.with_overrides(graph="edges", edges=[list(map(int, e)) for e in e0], name=f"static_lattice_{n}")


def _timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def _per_call(fn, min_time: float = 0.3) -> float:
    """CPU seconds of one call of ``fn`` (repeated for at least ``min_time``)."""
    fn()
    reps, c0 = 0, time.process_time()
    while time.process_time() - c0 < min_time or reps < 5:
        fn()
        reps += 1
    return (time.process_time() - c0) / reps


def measure_costs(sizes=(100, 1000)) -> None:
    """The right-hand-side costs behind ``flexflock_ref.engines.base.EngineCosts``, measured here.

    At each size (the static lattice): one right-hand side of the CVODES closed loop (SX virtual machine
    when the pairs allow it, else the MX graph; the compiled library at the smallest size), and of the
    compiled topology kernels; scipy's per-call overhead is RK45's time per right-hand side on a
    right-hand side that does nothing. Per-state costs: time / (3N + M); per-call: the intercept.
    """
    from scipy.integrate import RK45

    from flexflock_ref.integrate import ClosedLoop, IntegratorOptions
    from flexflock_ref.native.topology_kernels import TopologyKernels
    print("== right-hand-side costs (CPU seconds) for flexflock_ref.engines.base.EngineCosts ==")
    kern = []
    for n in sizes:
        sc = static_scenario(n, 1.0)
        pairs = np.array(sc.edges)
        nz = 3 * n + len(pairs)
        z = np.concatenate([sc.x, sc.y, sc.theta, np.full(len(pairs), sc.d_nom)])
        mask = np.ones(len(pairs))
        cl = ClosedLoop(sc.model, n, pairs, IntegratorOptions(native="off"))
        t_cv = _per_call(lambda cl=cl, z=z, mask=mask, sc=sc: cl.rhs_value(z, sc.params, mask))
        f = TopologyKernels(sc.model, n).bound_rhs(sc.params, pairs, mask)
        t_k = _per_call(lambda f=f, z=z: f(0.0, z))
        kern.append((nz, t_k))
        print(f"  N = {n:5d}, {nz:6d} states: CVODES closed loop ({cl.backend}) {t_cv:.3g} s = {t_cv / nz:.3g} s/state; "
              f"compiled kernels {t_k:.3g} s = {t_k / nz:.3g} s/state")
    # the compiled CVODES library only where "auto" uses it (at most IntegratorOptions.native_max_states
    # states: gcc's time grows fast with size)
    sc = static_scenario(12, 1.0)
    pairs = np.array(sc.edges)
    nz = 36 + len(pairs)
    z = np.concatenate([sc.x, sc.y, sc.theta, np.full(len(pairs), sc.d_nom)])
    cl = ClosedLoop(sc.model, 12, pairs, IntegratorOptions(native="off"))
    t_sx = _per_call(lambda: cl.rhs_value(z, sc.params, np.ones(len(pairs))))
    print(f"  N = 12, {nz} states: CVODES closed loop (sx) {t_sx:.3g} s (mostly the Python call: the intercept)")
    if cl.use_native():
        t_nat = _per_call(lambda: cl.rhs_value(z, sc.params, np.ones(len(pairs))))
        print(f"    (native library) {t_nat:.3g} s: the Python call dominates at this size")
    (n0, t0), (n1, t1) = kern[0], kern[-1]
    slope = (t1 - t0) / (n1 - n0)
    print(f"  compiled kernels: {slope:.3g} s/state, intercept {t0 - slope * n0:.3g} s/call")
    nz = kern[-1][0]
    ones = np.ones(nz)
    calls = [0]

    def cheap(t, _y):  # a right-hand side that costs next to nothing: what is left is scipy's own work
        calls[0] += 1
        return np.cos(t) * ones
    solver = RK45(cheap, 0.0, np.ones(nz), 1e9, rtol=1e-6, atol=1e-8)
    c0 = time.process_time()
    while solver.status == "running" and calls[0] < 2000:
        solver.step()
    print(f"  scipy RK45 overhead per right-hand side at {nz} states: {(time.process_time() - c0) / calls[0]:.3g} s")
    # the CVODES engine's event work on a switching graph, relative to engine "compiled"
    from flexflock_ref.engines.base import COSTS
    from flexflock_ref.engines.table import ENGINE_TABLE
    sw = lattice_scenario(41, t_end=3.0)
    cpu = {}
    for name in ("compiled", "cvodes"):
        simulate(sw, engine=name)  # libraries and closed loops built: the second run is the steady state
        tr, _wall, cpu[name] = _timed(lambda name=name: simulate(sw, engine=name))
        print(f"  lattice N = 41 (radius, T = 3, {len(tr.events)} events), engine {name}: CPU {cpu[name]:.3f} s")
    per_rhs = {"compiled": ENGINE_TABLE["compiled"].cost(sw),
               "cvodes": ENGINE_TABLE["cvodes"].cost(sw) / COSTS.cvodes_event_work}
    print(f"  cvodes_event_work (right-hand sides of cvodes per one of compiled): "
          f"{cpu['cvodes'] / cpu['compiled'] * per_rhs['compiled'] / per_rhs['cvodes']:.3g}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--engines", default="auto,cvodes,compiled,arkode")
    ap.add_argument("--costs", action="store_true", help="also measure the right-hand-side costs of the engine table")
    args = ap.parse_args(argv)
    if args.costs:
        measure_costs()
    from threadpoolctl import threadpool_limits
    sc = static_scenario(args.n, args.t_end)
    tout = np.linspace(0.0, sc.t_end, sc.samples)
    edges = np.array(sc.edges)
    print(f"== static lattice N = {sc.n}, {len(edges)} edges ({3 * sc.n + len(edges)} states), T = {sc.t_end:g}, "
          f"{sc.samples} samples, rtol {sc.rtol:g} / atol {sc.atol:g} ==")
    nf = NumpyFlock(sc.n, edges, field=sc.field, policy=sc.policy, potential=sc.potential, d_nom=sc.d_nom,
                    lam=sc.lam, k_f=sc.k_f, r=sc.r)
    z0 = np.concatenate([sc.x, sc.y, sc.theta, np.full(len(edges), sc.d_nom)])
    with threadpool_limits(limits=1, user_api="blas"):
        base, b_wall, b_cpu = _timed(lambda: nf.simulate(z0, sc.t_end, rtol=sc.rtol, atol=sc.atol, method="LSODA",
                                                         t_eval=tout))
    print(f"  baseline numpy + LSODA: CPU {b_cpu:7.2f} s, wall {b_wall:7.2f} s, {base.nfev} right-hand sides")
    z_base = base.y[:, -1]
    for engine in [e.strip() for e in args.engines.split(",") if e.strip()]:
        try:
            tr, wall, cpu = _timed(lambda engine=engine: simulate(sc, engine=engine))
        except InvalidArgument as exc:  # an engine unavailable here: say so, go on
            print(f"  flexflock {engine:9s}: not run ({type(exc).__name__}: {str(exc).splitlines()[0][:120]})")
            continue
        m = tr.meta
        err = float(np.abs(tr.final_state() - z_base[:tr.final_state().size]).max())
        print(f"  flexflock {engine:9s}: CPU {cpu:7.2f} s, wall {wall:7.2f} s  [{m['engine']} {m['method_resolved']} "
              f"{m['backend']}]  final-state difference to the baseline {err:.1e}  "
              f"ratio flexflock / baseline {cpu / b_cpu:5.2f}x CPU, {wall / b_wall:5.2f}x wall")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
