"""Benchmark of the reference simulator against a plain numpy + solve_ivp baseline (same process).

Run: ``python benchmarks/bench_simulate.py [--quick] [--skip-1000]``. Prints measured numbers and ratios;
nothing here asserts a time. Targets (team issue 3): N = 5 paper scenario, T = 50: >= 20x the
baseline's simulations per second at equal accuracy; radius graphs at N = 1000 (~10-12 neighbours):
<= 100 us per RHS evaluation, <= 2 s per run, peak memory < 1 GB.
"""
from __future__ import annotations

import argparse
import math
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline_numpy import NumpyFlock

from analysis.model import build_model
from flexflock_ref import Scenario, load_scenario, simulate
from flexflock_ref.integrate import IntegratorOptions, closed_loop


def _timeit(fn, min_time=1.0, max_reps=200):
    fn()
    reps, t0 = 0, time.perf_counter()
    while reps < max_reps and (time.perf_counter() - t0 < min_time or reps < 3):
        fn()
        reps += 1
    return (time.perf_counter() - t0) / reps


def bench_paper(min_time: float) -> None:
    print("== N = 5, paper_static_asp_cubic, T = 50 (501 samples), rtol 1e-9 / atol 1e-11 ==")
    sc = load_scenario("paper_static_asp_cubic").with_overrides(t_end=50.0, samples=501)
    ref = simulate(sc, rtol=1e-13, atol=1e-15).final_state()
    z0 = np.concatenate([sc.x, sc.y, sc.theta, np.zeros(10)])
    nf = NumpyFlock(5, np.array([(i, j) for i in range(5) for j in range(i + 1, 5)]), field="cubic")
    rows = []
    for label, kw in (("flexflock (CVODES BDF)", {}), ("flexflock (CVODES BDF, jit)", {"jit": True})):
        t0 = time.perf_counter()
        tr = simulate(sc, integrator=kw)
        setup = time.perf_counter() - t0
        dt = _timeit(lambda kw=kw: simulate(sc, integrator=kw), min_time)
        rows.append((label, dt, float(np.abs(tr.final_state() - ref).max()), setup))
    for method in ("LSODA", "DOP853", "RK45"):
        res = nf.simulate(z0, 50.0, rtol=1e-9, atol=1e-11, method=method)
        dt = _timeit(lambda m=method: nf.simulate(z0, 50.0, rtol=1e-9, atol=1e-11, method=m), min_time, 20)
        rows.append((f"numpy + solve_ivp {method}", dt, float(np.abs(res.y[:15, -1] - ref).max()), None))
    best_base = min(r[1] for r in rows if r[0].startswith("numpy"))
    for label, dt, err, setup in rows:
        extra = f", first call {setup:.2f} s" if setup is not None else ""
        print(f"  {label:32s} {1 / dt:8.1f} sims/s  ({dt * 1e3:8.2f} ms/run)  final-state error {err:.1e}"
              f"  ratio vs best baseline {best_base / dt:6.1f}x{extra}")


def lattice_scenario(n: int, seed: int = 0, potential: str = "quadratic") -> Scenario:
    """Jittered triangular lattice, quadratic field (mu = 2 distance), r = 10: 12 neighbours inside.

    The default potential is quadratic: with the log barrier the second shell (mu ~ 9) starts next to the
    barrier's spurious minimum near (r - mu) mu = 1 and the run is stiff from t = 0 (see the closing note
    of issue 3); ``--potential log_barrier`` measures that case.
    """
    rng = np.random.default_rng(seed)
    a = 2.6  # shells at a, sqrt(3) a = 4.5 (inside r / 2 = 5) and 2 a = 5.2 (outside)
    side = math.ceil(math.sqrt(n))
    pts = [(a * (i + 0.5 * (j % 2)), a * math.sqrt(3) / 2 * j) for j in range(side) for i in range(side)][:n]
    P = np.array(pts) + rng.normal(0, 0.05, (n, 2))
    return Scenario.from_dict({
        "scenario": {"name": f"lattice_{n}"},
        "model": {"field": "quadratic", "policy": "asp", "potential": potential, "d_nom": 2.0, "lambda": 1.0,
                  "r": 10.0},
        "graph": {"kind": "radius"},
        "initial": {"x": P[:, 0].tolist(), "y": P[:, 1].tolist(), "theta": rng.uniform(-np.pi, np.pi, n).tolist()},
        "run": {"t_end": 10.0, "samples": 11, "rtol": 1e-6, "atol": 1e-8}})


def bench_radius(n: int, run_baseline: bool, min_time: float, potential: str = "quadratic") -> None:
    sc = lattice_scenario(n, potential=potential)
    from flexflock_ref.graph import gradient_points, pairs_within
    X = gradient_points(sc.field, np.array(sc.x), np.array(sc.y))
    e0 = pairs_within(X, sc.r_join)
    print(f"== radius graph N = {n}, T = 10, {potential} potential, rtol 1e-6: {len(e0)} initial edges "
          f"({2 * len(e0) / n:.1f} neighbours per agent) ==")
    z = np.concatenate([sc.x, sc.y, sc.theta, np.full(len(e0), 2.0)])
    p = sc.params
    cl = closed_loop(build_model(sc.field, sc.policy, sc.potential), n, e0, IntegratorOptions())
    t_ref = _timeit(lambda: cl.rhs(z, p, np.ones(len(e0))), min_time)
    nf = NumpyFlock(n, e0, field="quadratic", potential=potential, r=10.0)
    t_np = _timeit(lambda: nf.rhs(0.0, z), min_time)
    print(f"  RHS evaluation: flexflock {t_ref * 1e6:.0f} us (CasADi {'SX' if cl.sym.__name__ == 'SX' else 'MX'}"
          f", {cl.m} pairs), numpy {t_np * 1e6:.0f} us, ratio {t_np / t_ref:.2f}x")
    t0 = time.perf_counter()
    tr = simulate(sc)
    t_run = time.perf_counter() - t0
    joins = sum(e.kind == "join" for e in tr.events)
    print(f"  flexflock run: {t_run:.2f} s (status {tr.status}: {tr.message}), {joins} joins, "
          f"{tr.meta['n_candidate_rebuilds']} candidate-list rebuilds, final E_asp {tr.E_asp[-1]:.3g}")
    if run_baseline:
        t0 = time.perf_counter()
        res = nf.simulate(z, 10.0, rtol=1e-6, atol=1e-8, method="LSODA")
        t_b = time.perf_counter() - t0
        print(f"  numpy + solve_ivp LSODA on the *initial* edge set (no switching, so not the same problem): "
              f"{t_b:.2f} s, {res.nfev} RHS evaluations, status {res.status}")
    print(f"  peak RSS so far: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter timing loops")
    ap.add_argument("--skip-1000", action="store_true", help="skip the N = 1000 radius graph")
    ap.add_argument("--potential", default="quadratic", choices=["quadratic", "log_barrier"],
                    help="potential of the radius-graph benchmarks")
    args = ap.parse_args(argv)
    mt = 0.3 if args.quick else 1.5
    bench_paper(mt)
    bench_radius(100, True, mt, args.potential)
    if not args.skip_1000:
        bench_radius(1000, False, mt, args.potential)
    return 0


if __name__ == "__main__":
    sys.exit(main())
