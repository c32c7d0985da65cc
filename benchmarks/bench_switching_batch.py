"""Benchmark of the batched switching runs (Theorem 2's thresholds) against the reference simulator.

Run: ``python benchmarks/bench_switching_batch.py [--n 5] [--k 16] [--lam 0.3] [--t-end 60]``.

The same K uniform starts of ``repair_thm2_rational_feasible`` (radius graph r = 10, rational barrier, finite join
rule, G(t0) connected) are run to t_end once by :class:`proofs_numeric.searches.switching_batch.SwitchingBatch`
(one mapped CVODES call per segment, joins located per run) and once by ``flexflock_ref.simulate`` per start (the
reference engine, its own event location) -- the baseline, same tolerances, same process. Printed: CPU and wall
seconds of each, the ratio batch / reference (below 1: the batch is faster), the number of joins, and the largest
relative difference of max|e|(t_end). The compiled loop and the reference's closed loops are built before timing.
Nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from flexflock_ref import simulate
from proofs_numeric.core.profiles import Horizon
from proofs_numeric.core.rules import max_abs_e_series
from proofs_numeric.searches.switching_problem import SwitchingProblem


def _timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=5)
    ap.add_argument("--k", type=int, default=16)
    ap.add_argument("--lam", type=float, default=0.3)
    ap.add_argument("--t-end", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args(argv)
    pb = SwitchingProblem(a.n, "quadratic", Horizon(a.t_end, 2))
    b = pb.batch
    rng = np.random.default_rng(a.seed)
    U = rng.uniform(size=(4 * a.k, pb.dim))
    U = U[b.connected(b.initial_states(U))][:a.k]           # the claim's hypothesis: G(t0) connected
    b.run(U[:1], a.lam, 1.0, 1)                               # build and compile the loop
    simulate(b.scenario(U[0], a.lam).with_overrides(t_end=1.0), t_eval=np.array([0.0, 1.0]))
    res, w_b, c_b = _timed(lambda: b.run(U, a.lam, a.t_end, 1))

    def reference():
        out, joins = [], 0
        for u in U:
            tr = simulate(b.scenario(u, a.lam).with_overrides(t_end=a.t_end), t_eval=np.array([0.0, a.t_end]))
            out.append(max_abs_e_series(tr)[-1])
            joins += sum(1 for e in tr.events if e.kind == "join")
        return np.array(out), joins

    (ref, joins), w_r, c_r = _timed(reference)
    diff = float(np.max(np.abs(res.max_abs_e[:, -1] - ref) / np.maximum(ref, 1e-12)))
    print(f"N = {a.n}, K = {len(U)} connected starts, lambda = {a.lam}, t_end = {a.t_end}, {joins} joins in all")
    print(f"batch      cpu {c_b:8.2f} s  wall {w_b:8.2f} s  ({1e3 * c_b / len(U):.0f} ms cpu per start)")
    print(f"reference  cpu {c_r:8.2f} s  wall {w_r:8.2f} s  ({1e3 * c_r / len(U):.0f} ms cpu per start)")
    print(f"ratio batch / reference: cpu {c_b / c_r:.2f}, wall {w_b / w_r:.2f}; max relative difference of "
          f"max|e|(t_end): {diff:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
