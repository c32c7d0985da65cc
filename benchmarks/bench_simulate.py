"""Benchmark of the reference simulator against an event-restart numpy + solve_ivp baseline.

Run: ``python benchmarks/bench_simulate.py [--quick] [--paper] [--json out/bench.json]`` (``make bench``). Prints a side-by-side
table (time per run, per right-hand side, per event; joins, leaves, final E_asp; peak memory) for the
jittered triangular lattice at N = 100, 1000 (T = 10) and 10 000 (T = 0.5 by default, stated in the
table), each N in a fresh process with both implementations in it (for N <= 100 also the steady state: the
median of further runs of each in the same process), and each target of issue 13 as met
or not from the measured numbers. Nothing here asserts a time. ``--json FILE`` also writes the table's rows
atomically (schema ``flexflock-bench/1``; ``flexflock report --bench FILE`` draws run time against N from it). ``--paper`` adds the N = 5 paper
scenario against plain solve_ivp (target of team issue 3).
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline_numpy import EventRestartBaseline, NumpyFlock

from flexflock_base.atomic import write_json
from flexflock_ref import load_scenario, simulate
from flexflock_ref.families import (
    lattice_scenario,  # the one lattice generator (scenario families: simulator layer)
)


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


def _rhs_times(sc, min_time: float) -> dict:
    """Time of one right-hand side at the initial state: flexflock's compiled kernels on the candidate
    list the run starts with, and the baseline's numpy on the initial edges."""
    from flexflock_ref.candidates import build_candidates
    from flexflock_ref.graph import gradient_points, pairs_within
    from flexflock_ref.native.topology_kernels import TopologyKernels
    X = gradient_points(sc.model, np.array(sc.x), np.array(sc.y))
    e0 = pairs_within(X, sc.r_join)
    cand = build_candidates(sc, X, e0, 0.0).pairs
    on = set(map(tuple, e0.tolist()))
    mask = np.array([tuple(q) in on for q in cand.tolist()], dtype=float)
    f = TopologyKernels(sc.model, sc.n).bound_rhs(sc.params, cand, mask)
    z = np.concatenate([sc.x, sc.y, sc.theta, np.full(len(cand), sc.d_nom)])
    nf = NumpyFlock(sc.n, e0, field=sc.field, potential=sc.potential, lam=sc.lam, r=sc.r)
    z_np = np.concatenate([sc.x, sc.y, sc.theta, np.full(len(e0), sc.d_nom)])
    return {"edges0": len(e0), "candidates": len(cand), "rhs_ref": _timeit(lambda: f(0.0, z), min_time),
            "rhs_base": _timeit(lambda: nf.rhs(0.0, z_np), min_time)}


def one_case(n: int, t_end: float, potential: str, min_time: float, run_baseline: bool,
             with_compiled: bool = True) -> dict:
    """Both implementations on the lattice scenario, in this process: flexflock's engine "auto" (ARKODE
    where libsundials is installed), its scipy-stepped engine "compiled" for comparison, and the
    baseline (flexflock first, so the peak resident memory read after it is flexflock's)."""
    from threadpoolctl import threadpool_limits
    sc = lattice_scenario(n, potential=potential, t_end=t_end)
    row = {"n": n, "t_end": t_end, **_rhs_times(sc, min_time)}
    for tag, engine in (("ref", "auto"), ("cmp", "compiled")):  # "auto" first: the peak RSS is its own
        if tag == "cmp" and not with_compiled:
            continue
        w0, c0 = time.perf_counter(), time.process_time()
        tr = simulate(sc, engine=engine)
        m = tr.meta
        row.update({f"{tag}_wall": time.perf_counter() - w0, f"{tag}_cpu": time.process_time() - c0,
                    f"{tag}_status": tr.status, f"{tag}_joins": sum(e.kind == "join" for e in tr.events),
                    f"{tag}_leaves": sum(e.kind == "leave" for e in tr.events), f"{tag}_E_asp": float(tr.E_asp[-1]),
                    f"{tag}_nfev": m.get("rhs_evaluations"), f"{tag}_steps": m.get("steps"),
                    f"{tag}_nge": m.get("root_function_evaluations"), f"{tag}_roots": m.get("root_returns"),
                    f"{tag}_engine": m["engine"], f"{tag}_method": m["method_resolved"],
                    f"{tag}_la": m["linear_algebra"], f"{tag}_kernels": m.get("rhs_kernels", "-"),
                    f"{tag}_rebuilds": m["n_candidate_rebuilds"], f"{tag}_note": m.get("engine_note", ""),
                    f"{tag}_peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024})
    if run_baseline:
        b = EventRestartBaseline(n, np.array(sc.x), np.array(sc.y), np.array(sc.theta), field=sc.field,
                                 potential=sc.potential, d_nom=sc.d_nom, lam=sc.lam, r=sc.r,
                                 join_margin=sc.join_margin)

        def base_run():
            with threadpool_limits(limits=1, user_api="blas"):  # the same BLAS setting as flexflock's engine
                return b.run(t_end, np.linspace(0.0, t_end, sc.samples), rtol=sc.rtol, atol=sc.atol)
        w0, c0 = time.perf_counter(), time.process_time()
        out = base_run()
        row.update(base_wall=time.perf_counter() - w0, base_cpu=time.process_time() - c0, base_joins=out["joins"],
                   base_leaves=out["leaves"], base_E_asp=float(out["E_asp"][-1]), base_nfev=out["nfev"],
                   base_peak_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
        if n <= STEADY_MAX_N:
            # a campaign runs many simulations in one process: the time per run once each side's one-time
            # costs (library loading, first calls) are paid, median of STEADY_REPS further runs of each
            row.update(ref_cpu_steady=_median_cpu(lambda: simulate(sc, engine="auto")), base_cpu_steady=_median_cpu(base_run))
    return row


#: N up to which the benchmark also measures the steady state (repeated runs in the same process)
STEADY_MAX_N = 100
STEADY_REPS = 3


def _median_cpu(fn) -> float:
    times = []
    for _ in range(STEADY_REPS):
        c0 = time.process_time()
        fn()
        times.append(time.process_time() - c0)
    return float(np.median(times))


def _fmt_row(label: str, values, fmt: str) -> str:
    cells = [format(v, fmt) if v is not None else "-" for v in values]
    return f"  {label:30s}" + "".join(f" {c:>16s}" for c in cells)


def print_table(rows: list[dict]) -> None:
    print("== jittered triangular lattice, quadratic field, 12 neighbours, lambda 0.5, r 3.8, rtol 1e-6 ==")
    print("   columns: flexflock (engine auto) | flexflock engine compiled (scipy RK45 stepped from Python) | "
          "numpy + solve_ivp RK45 restarted at every event (same process, same semantics, 1 BLAS thread)")
    for r in rows:
        tags = ["ref"] + (["cmp"] if "cmp_cpu" in r else []) + (["base"] if "base_cpu" in r else [])
        ev = {t: r[f"{t}_joins"] + r[f"{t}_leaves"] for t in tags}
        print(f"-- N = {r['n']}, T = {r['t_end']:g}: {r['edges0']} initial edges, {r['candidates']} candidate pairs; "
              f"flexflock engine {r['ref_engine']} {r['ref_method']}, linear algebra: {r['ref_la']}, "
              f"right-hand side kernels: {r.get('ref_kernels', '-')}, "
              f"{r['ref_rebuilds']} Verlet refreshes, status {r['ref_status']}"
              + (f"; {r['ref_note']}" if r.get("ref_note") else ""))
        names = {"ref": f"flexflock {r['ref_engine']}", "cmp": "flexflock compiled", "base": "baseline"}
        print(_fmt_row("", [names[t] for t in tags], "s"))

        def line(label, key, fmt, tags=tags, r=r):
            print(_fmt_row(label, [r.get(f"{t}_{key}") for t in tags], fmt))
        line("time per run, wall [s]", "wall", ".2f")
        line("time per run, CPU [s]", "cpu", ".2f")
        if "ref_cpu_steady" in r:
            print(_fmt_row(f"  steady state (median of {STEADY_REPS})", [r.get(f"{t}_cpu_steady") for t in tags], ".3f"))
        rhs = {"ref": r["rhs_ref"], "cmp": r["rhs_ref"], "base": r["rhs_base"]}
        print(_fmt_row("time per RHS [us]", [rhs[t] * 1e6 for t in tags], ".0f"))
        line("RHS evaluations", "nfev", "d")
        line("steps", "steps", "d")
        line("root function evaluations", "nge", "d")
        line("root returns (event times)", "roots", "d")
        print(_fmt_row("time per event, CPU [ms]", [1e3 * r[f"{t}_cpu"] / max(ev[t], 1) for t in tags], ".2f"))
        line("joins", "joins", "d")
        line("leaves", "leaves", "d")
        line("final E_asp", "E_asp", ".4f")
        line("peak RSS after [MiB]", "peak_mib", ".0f")
        if "base_cpu" in r:
            print(f"  ratio baseline / flexflock {r['ref_engine']}: {r['base_cpu'] / r['ref_cpu']:.1f}x CPU, "
                  f"{r['base_wall'] / r['ref_wall']:.1f}x wall"
                  + (f"; baseline / flexflock compiled: {r['base_cpu'] / r['cmp_cpu']:.1f}x CPU" if "cmp_cpu" in r else ""))
    print("== targets (issue 13), flexflock engine auto ==")
    by_n = {r["n"]: r for r in rows}
    for n in (100, 1000):
        r = by_n.get(n)
        if r and "base_cpu" in r:
            ratio = r["base_cpu"] / r["ref_cpu"]
            print(f"  >= 20x the baseline at N = {n}: {ratio:.1f}x CPU (first run of each) -> "
                  f"{'met' if ratio >= 20 else 'NOT met'}")
            if "ref_cpu_steady" in r:
                st = r["base_cpu_steady"] / r["ref_cpu_steady"]
                print(f"    steady state (median of {STEADY_REPS} further runs of each): {st:.1f}x CPU -> "
                      f"{'met' if st >= 20 else 'NOT met'}")
    r = by_n.get(1000)
    if r and r["t_end"] == 10.0:
        print(f"  N = 1000, T = 10 within 5 s: {r['ref_wall']:.1f} s wall, {r['ref_cpu']:.1f} s CPU -> "
              f"{'met' if r['ref_cpu'] <= 5 else 'NOT met'}")
    if r:
        print(f"  one RHS at N = 1000 within 100 us: {r['rhs_ref'] * 1e6:.0f} us -> "
              f"{'met' if r['rhs_ref'] <= 100e-6 else 'NOT met'}")
    r = by_n.get(10000)
    if r:
        print(f"  peak memory under 1 GB at N = 10000: {r['ref_peak_mib']:.0f} MiB -> "
              f"{'met' if r['ref_peak_mib'] < 1024 else 'NOT met'}")
    if any("base_cpu" in r for r in rows):
        # the measured reason when a ratio target is missed: how much of flexflock's run is right-hand sides
        for r in rows:
            share = r["ref_nfev"] * r["rhs_ref"] / r["ref_cpu"] if r.get("ref_nfev") else float("nan")
            print(f"  N = {r['n']}: right-hand sides {100 * share:.0f} % of flexflock's CPU time (RHS ratio "
                  f"{r['rhs_base'] / r['rhs_ref']:.1f}x, {r['ref_nfev'] / max(r['ref_steps'] or 1, 1):.1f} per step); "
                  f"the rest is root finding, dense output, vector operations and Python per refresh and per run")


def run_cases(cases, potential: str, min_time: float, with_compiled: bool = True) -> list[dict]:
    """Each N in a fresh process (peak memory per case), flexflock and the baseline inside it."""
    rows = []
    for n, t_end, with_base in cases:
        cmd = [sys.executable, __file__, "--one", str(n), "--t-end", str(t_end), "--potential", potential,
               "--min-time", str(min_time)] + ([] if with_base else ["--no-baseline"]) + \
            ([] if with_compiled else ["--no-compiled"])
        out = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if out.returncode != 0:
            print(f"N = {n} failed:\n{out.stderr[-3000:]}")
            continue
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
        print(f"(N = {n} done)", flush=True)
    return rows


BENCH_SCHEMA = "flexflock-bench/1"


def bench_json(rows: list[dict], potential: str) -> dict:
    """The table as data: one row per N with flexflock's (``ref_*``) and the baseline's (``base_*``) numbers."""
    return {"schema": BENCH_SCHEMA, "scenario": "jittered triangular lattice (flexflock_ref.families.lattice_scenario)",
            "potential": potential, "rows": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter timing loops and horizons (T = 1 at N = 1000, "
                    "no N = 10000)")
    ap.add_argument("--paper", action="store_true", help="also the N = 5 paper scenario against solve_ivp")
    ap.add_argument("--potential", default="quadratic", choices=["quadratic", "log_barrier"],
                    help="potential of the lattice benchmarks")
    ap.add_argument("--t-end-10000", type=float, default=0.5,
                    help="horizon at N = 10000 (default 0.5: the baseline needs hours for T = 10 there)")
    ap.add_argument("--json", default=None, metavar="FILE",
                    help="also write the table as JSON here, atomically (e.g. out/bench.json; read by "
                         "`flexflock report --bench FILE`)")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--t-end", type=float, default=10.0, help=argparse.SUPPRESS)
    ap.add_argument("--min-time", type=float, default=1.0, help=argparse.SUPPRESS)
    ap.add_argument("--no-baseline", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--no-compiled", action="store_true", help="leave out the column of engine 'compiled'")
    args = ap.parse_args(argv)
    if args.one is not None:
        print(json.dumps(one_case(args.one, args.t_end, args.potential, args.min_time, not args.no_baseline,
                                  not args.no_compiled)))
        return 0
    mt = 0.3 if args.quick else 1.0
    if args.paper:
        bench_paper(mt)
    cases = [(100, 10.0, True), (1000, 1.0 if args.quick else 10.0, True)]
    if not args.quick:
        cases.append((10000, args.t_end_10000, True))
    rows = run_cases(cases, args.potential, mt, not args.no_compiled)
    print_table(rows)
    if args.json:
        write_json(Path(args.json), bench_json(rows, args.potential))
        print(f"table written to {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
