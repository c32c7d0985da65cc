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
    variants = (("flexflock default (native after 3 runs)", {}),
                ("flexflock, SX virtual machine", {"native": "off"}),
                ("flexflock, CasADi jit", {"jit": True, "native": "off"}))
    for label, kw in variants:
        t0 = time.perf_counter()
        tr = simulate(sc, integrator=kw)
        setup = time.perf_counter() - t0
        for _ in range(3):  # the default switches to the compiled library after 3 integrations
            simulate(sc, integrator=kw)
        dt = _timeit(lambda kw=kw: simulate(sc, integrator=kw), min_time)
        backend = simulate(sc, integrator=kw).meta["backend"]
        rows.append((f"{label} [{','.join(backend)}]", dt, float(np.abs(tr.final_state() - ref).max()), setup))
    for method in ("LSODA", "DOP853", "RK45"):
        res = nf.simulate(z0, 50.0, rtol=1e-9, atol=1e-11, method=method)
        dt = _timeit(lambda m=method: nf.simulate(z0, 50.0, rtol=1e-9, atol=1e-11, method=m), min_time, 20)
        rows.append((f"numpy + solve_ivp {method}", dt, float(np.abs(res.y[:15, -1] - ref).max()), None))
    best_base = min(r[1] for r in rows if r[0].startswith("numpy"))
    for label, dt, err, setup in rows:
        extra = f", first call {setup:.2f} s" if setup is not None else ""
        print(f"  {label:50s} {1 / dt:8.1f} sims/s  ({dt * 1e3:8.2f} ms/run)  final-state error {err:.1e}"
              f"  ratio vs best baseline {best_base / dt:6.1f}x{extra}")


def lattice_scenario(n: int, seed: int = 0, potential: str = "quadratic", spacing: float = 1.0,
                     r: float = 3.8, lam: float = 0.5, t_end: float = 10.0) -> Scenario:
    """Jittered triangular lattice, quadratic field (X = -2 (x, y), so mu = 2 x distance).

    Default: physical spacing 1, i.e. nearest neighbours at mu = 2 = d_nom, and r = 3.8 between the
    second shell (mu = 3.46) and the third (mu = 4): 12 neighbours inside, lambda = 0.5 < ln(r/d_nom)
    (Theorem 2's hypothesis). The second shell pulls inwards, so the flock contracts and rearranges:
    hundreds of joins and some leaves at N = 100 over T = 10.
    ``spacing = 2.6, r = 10, lam = 1`` is the harsher setup measured before (mu = 5.2 to the nearest
    neighbours: a violent contraction, a switch every few milliseconds).
    """
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(n))
    pts = [(spacing * (i + 0.5 * (j % 2)), spacing * math.sqrt(3) / 2 * j) for j in range(side) for i in range(side)][:n]
    P = np.array(pts) + rng.normal(0, 0.02 * spacing, (n, 2))
    return Scenario.from_dict({
        "scenario": {"name": f"lattice_{n}"},
        "model": {"field": "quadratic", "policy": "asp", "potential": potential, "d_nom": 2.0, "lambda": lam,
                  "r": r},
        "graph": {"kind": "radius"},
        "initial": {"x": P[:, 0].tolist(), "y": P[:, 1].tolist(), "theta": rng.uniform(-np.pi, np.pi, n).tolist()},
        "run": {"t_end": t_end, "samples": max(2, round(t_end) + 1), "rtol": 1e-6, "atol": 1e-8}})


def bench_radius(n: int, run_baseline: bool, min_time: float, potential: str = "quadratic",
                 t_end: float = 10.0) -> None:
    sc = lattice_scenario(n, potential=potential, t_end=t_end)
    from flexflock_ref.graph import GRAPH_TOL, gradient_points, pairs_within
    X = gradient_points(sc.field, np.array(sc.x), np.array(sc.y))
    e0 = pairs_within(X, sc.r_join)
    cand = pairs_within(X, sc.r * (1 + GRAPH_TOL.skin))
    print(f"== radius graph N = {n}, T = {t_end:g}, {potential} potential, r = {sc.r}, rtol 1e-6: {len(e0)} initial "
          f"edges ({2 * len(e0) / n:.1f} neighbours per agent), {len(cand)} candidate pairs ==")
    model = build_model(sc.field, sc.policy, sc.potential)
    t0 = time.perf_counter()
    cl = closed_loop(model, n, cand, IntegratorOptions())
    t_build = time.perf_counter() - t0
    mask = np.array([tuple(q) in set(map(tuple, e0.tolist())) for q in cand.tolist()], dtype=float)
    z = np.concatenate([sc.x, sc.y, sc.theta, np.full(len(cand), 2.0)])
    p = sc.params
    t_ref = _timeit(lambda: cl.rhs_value(z, p, mask), min_time)
    nf = NumpyFlock(n, e0, field="quadratic", potential=potential, r=sc.r)
    z_np = np.concatenate([sc.x, sc.y, sc.theta, np.full(len(e0), 2.0)])
    t_np = _timeit(lambda: nf.rhs(0.0, z_np), min_time)
    print(f"  RHS evaluation: flexflock {t_ref * 1e6:.0f} us (CasADi {cl.backend.upper()}, {cl.m} candidate pairs, "
          f"built in {t_build:.2f} s), numpy {t_np * 1e6:.0f} us on the {len(e0)} edges: ratio {t_np / t_ref:.2f}x")
    t0 = time.perf_counter()
    tr = simulate(sc)
    t_run = time.perf_counter() - t0
    kinds = {k: sum(e.kind == k for e in tr.events) for k in ("join", "leave", "collision")}
    print(f"  flexflock run: {t_run:.2f} s (status {tr.status}: {tr.message}), events {kinds}, "
          f"{tr.meta['n_candidate_rebuilds']} candidate-list rebuilds, method {tr.meta['method_resolved']}, "
          f"E_asp {tr.E_asp[0]:.3g} -> {tr.E_asp[-1]:.3g}")
    if run_baseline:
        t0 = time.perf_counter()
        res = nf.simulate(z_np, t_end, rtol=1e-6, atol=1e-8, method="LSODA")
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
    ap.add_argument("--t-end-1000", type=float, default=0.1,
                    help="horizon of the N = 1000 run (default 0.1: the target is stated for T = 10, but that "
                         "run has thousands of located switches and takes far longer than a benchmark should)")
    args = ap.parse_args(argv)
    mt = 0.3 if args.quick else 1.5
    bench_paper(mt)
    bench_radius(100, True, mt, args.potential)
    if not args.skip_1000:
        bench_radius(1000, False, mt, args.potential, args.t_end_1000)
    return 0


if __name__ == "__main__":
    sys.exit(main())
