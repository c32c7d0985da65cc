"""The two pure computations the full-profile thresholds repeat at N = 8, against the plain code they replaced.

Run: ``python benchmarks/bench_threshold_classify.py [--n 8] [--runs 50] [--calls 40]``. Prints CPU seconds (this
process's user + system) and the ratio for

* the match of an undecided run's end state to a trapping class's core under every placement of its agents
  (:func:`proofs_numeric.searches.undecided._near`, vectorised over blocks of placements, against the loop over
  ``itertools.permutations`` one placement at a time): ``--runs`` random end states on K_N, none near the class,
  so that every placement is tried (the case of the N = 8 quadratic bisection, where no undecided start matched);
* the canonical labelling of a trapping state's structure (:func:`proofs_numeric.equilibria.trapping.
  canonical_key`, the relabellings built once per N and each labelled graph remembered, against the chunked
  generator and fancy indexing of before): ``--calls`` calls on a few structures, as the polishing repeats them.

Both give the same answers as their baselines (checked here on every input, and in the tests). Nothing asserts a
time; the baselines are in this file, so the ratio is measured in one run on the same machine.
"""
from __future__ import annotations

import argparse
import itertools
import math
import resource
from types import SimpleNamespace

import numpy as np

from proofs_numeric.equilibria import trapping
from proofs_numeric.equilibria.critical import HI, LO, REST
from proofs_numeric.searches.undecided import UndecidedRule, _near


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def near_loop(kc, Xc, mu_run, frac, n, d_nom, rule) -> bool:
    """The match one placement at a time (the code before)."""
    prob = kc.seed.problem
    sat = [k for k, m in enumerate(prob.modes) if m != REST]
    edges = [prob.edges[k] for k in sat]
    modes = np.array([prob.modes[k] for k in sat])
    core = sorted({a for e in edges for a in e})
    mu_c = np.array([math.hypot(*(Xc[i] - Xc[j])) for i, j in edges])
    index = {e: k for k, e in enumerate(itertools.combinations(range(n), 2))}
    pos = {a: k for k, a in enumerate(core)}
    for perm in itertools.permutations(range(n), len(core)):
        ks = [index[tuple(sorted((perm[pos[i]], perm[pos[j]])))] for i, j in edges]
        if (np.max(np.abs(mu_run[ks] - mu_c)) <= rule.match_tol * d_nom
                and np.max(1.0 - modes * frac[ks]) <= rule.sat_tol):
            return True
    return False


def canonical_key_chunked(n: int, edges, modes) -> tuple:
    """The canonical labelling as before: permutations generated in chunks of 5040, the full relabelled matrix."""
    L = np.full((n, n), 2, dtype=np.int8)
    for (i, j), m in zip(edges, modes):
        L[i, j] = L[j, i] = m
    iu = np.triu_indices(n, 1)
    best, best_p = None, None
    it = itertools.permutations(range(n))
    while block := list(itertools.islice(it, 5040)):
        chunk = np.array(block, dtype=np.int16)
        tri = L[chunk[:, :, None], chunk[:, None, :]][:, iu[0], iu[1]]
        k = np.lexsort(tri.T[::-1])[0]
        cand = tuple(int(v) for v in tri[k])
        if best is None or cand < best:
            best, best_p = cand, tuple(int(v) for v in chunk[k])
    return best, best_p


def bench_match(n: int, runs: int, rng) -> tuple:
    edges = tuple(itertools.combinations(range(n), 2))
    modes = tuple((HI, LO, REST)[k % 3] for k in range(len(edges)))     # a core of all n agents
    kc = SimpleNamespace(seed=SimpleNamespace(problem=SimpleNamespace(modes=modes, edges=edges)))
    Xc, rule = rng.normal(size=(n, 2)) * 2, UndecidedRule()
    cases = [(rng.uniform(1, 3, size=len(edges)), rng.uniform(-1, 1, size=len(edges))) for _ in range(runs)]
    t0 = _cpu()
    old = [near_loop(kc, Xc, mu, fr, n, 2.0, rule) for mu, fr in cases]
    t1 = _cpu()
    new = [_near(kc, Xc, mu, fr, n, 2.0, rule) for mu, fr in cases]
    t2 = _cpu()
    assert old == new
    return t1 - t0, t2 - t1


def bench_canonical(n: int, calls: int, rng) -> tuple:
    edges = tuple(itertools.combinations(range(n), 2))
    shapes = [tuple(int(v) for v in rng.integers(-1, 2, size=len(edges))) for _ in range(4)]
    seq = [shapes[k % len(shapes)] for k in range(calls)]
    t0 = _cpu()
    old = [canonical_key_chunked(n, edges, m) for m in seq]
    t1 = _cpu()
    new = [trapping.canonical_key(n, edges, m) for m in seq]
    t2 = _cpu()
    assert old == new
    return t1 - t0, t2 - t1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--calls", type=int, default=40)
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    rows = [("match of a run to a class core (no match)", f"{a.runs} runs", *bench_match(a.n, a.runs, rng)),
            ("canonical labelling of a structure", f"{a.calls} calls, 4 structures", *bench_canonical(a.n, a.calls, rng))]
    print(f"N = {a.n}; CPU seconds (user + system), baseline = the code before, in this file")
    for name, what, old, new in rows:
        print(f"  {name:44s} {what:24s} before {old:8.3f} s  now {new:8.3f} s  ratio {old / max(new, 1e-9):7.1f}x")


if __name__ == "__main__":
    main()
