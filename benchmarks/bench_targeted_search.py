"""Falsification power near lambda_c: cross-entropy seeded near earlier failures against uniform random.

For each (N, lambda) of the band (the quadratic field, complete graph, repaired Theorem 1; lambda just below
the lambda_c bracket of the quick ledger, where uniform starts rarely fail), K seeds of each method get the
same budget of simulations and stop at the first witness (a start whose continuation to 10 T and whose replay
at 100x tighter tolerances on [0, 30 T] both pass the trap rule, :mod:`proofs_numeric.searches.trapped_runs`):

* ``random``: uniform starts (:func:`~proofs_numeric.searches.targeted.uniform_search`);
* ``targeted``: uniform starts at ``lambda - seed_offset`` until a first witness there (their simulations are
  charged to this method's budget), then :func:`~proofs_numeric.searches.targeted.targeted_search` at lambda
  seeded with it.

Prints per row the hit rate of random (hits / simulations up to each hit, or the budget on a miss: the
geometric maximum-likelihood estimate), the mean simulations to the first
hit with misses counted at the budget (a lower bound on the true mean), the hits of each and their ratio.

    python benchmarks/bench_targeted_search.py [--k 10] [--budget 200] [--offset 0.01] [--band 4:0.276,4:0.28,5:0.347,5:0.349]
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from proofs_numeric.core.profiles import Horizon
from proofs_numeric.searches.problems import StaticProblem
from proofs_numeric.searches.targeted import CrossEntropy, SearchResult, targeted_search, uniform_search


def seeded(problem, lam, offset, rng, budget, ce) -> tuple[SearchResult, int | None]:
    """(the whole search, seed cost included; the simulations of its cross-entropy part to the hit, or None)."""
    first = uniform_search(problem, lam - offset, rng, budget)
    if first.witness_u is None:
        return SearchResult(first.n_sims, first.n_replays, None), None
    rest = targeted_search(problem, lam, [np.asarray(first.witness_u)], rng,
                           CrossEntropy(**{**ce.__dict__, "budget": max(budget - first.n_sims, ce.population)}))
    hit = None if rest.sims_to_hit is None else first.n_sims + rest.sims_to_hit
    # the cross-entropy part alone (the seed given) is what it costs inside a threshold search
    return SearchResult(first.n_sims + rest.n_sims, first.n_replays + rest.n_replays, hit, rest.witness_u), \
        (rest.sims_to_hit if rest.sims_to_hit is not None else budget)


def row(n, lam, k, budget, offset, seed):
    problem = StaticProblem(n, "quadratic", Horizon(60.0, 121))
    ce = CrossEntropy(budget=budget)
    t0 = time.perf_counter()
    rnd = [uniform_search(problem, lam, np.random.default_rng([seed, n, j]), budget) for j in range(k)]
    t1 = time.perf_counter()
    both = [seeded(problem, lam, offset, np.random.default_rng([seed, n, j, 1]), budget, ce) for j in range(k)]
    tgt = [b[0] for b in both]
    ce_only = [b[1] for b in both if b[1] is not None]
    t2 = time.perf_counter()

    def mean_to_hit(runs):
        return float(np.mean([r.sims_to_hit if r.sims_to_hit is not None else budget for r in runs]))

    def per_hit(runs):  # geometric maximum likelihood of the simulations per hit (inf without a hit)
        hits = sum(r.sims_to_hit is not None for r in runs)
        spent = sum(r.sims_to_hit if r.sims_to_hit is not None else budget for r in runs)
        return spent / hits if hits else float("inf")

    hits_r = sum(r.sims_to_hit is not None for r in rnd)
    # geometric maximum likelihood: hits over the simulations up to each hit (or the whole budget on a miss)
    rate = hits_r / sum(r.sims_to_hit if r.sims_to_hit is not None else budget for r in rnd)
    return {"n": n, "lambda": lam, "k": k, "budget": budget, "random_hit_rate": rate,
            "random_hits": hits_r, "random_mean_sims_to_hit": mean_to_hit(rnd),
            "targeted_hits": sum(r.sims_to_hit is not None for r in tgt), "targeted_mean_sims_to_hit": mean_to_hit(tgt),
            "ratio": mean_to_hit(rnd) / mean_to_hit(tgt), "random_sims_per_hit": per_hit(rnd),
            "targeted_sims_per_hit": per_hit(tgt), "ratio_per_hit": per_hit(rnd) / per_hit(tgt),
            "ce_only_mean_sims_to_hit": float(np.mean(ce_only)) if ce_only else float("nan"),
            "seconds_random": round(t1 - t0, 1),
            "seconds_targeted": round(t2 - t1, 1)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--k", type=int, default=10)
    ap.add_argument("--budget", type=int, default=200)
    ap.add_argument("--offset", type=float, default=0.01, help="lambda offset of the seeding witness")
    ap.add_argument("--band", default="4:0.276,4:0.28,5:0.347,5:0.349")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    rows = []
    print(f"{'N':>2} {'lambda':>7} {'rand hit rate':>13} {'rand hits':>9} {'rand sims':>9} {'tgt hits':>8} "
          f"{'tgt sims':>8} {'ratio':>6} {'rand/hit':>8} {'tgt/hit':>8} {'ratio/hit':>9} {'CE only':>7}")
    for item in a.band.split(","):
        n, lam = item.split(":")
        r = row(int(n), float(lam), a.k, a.budget, a.offset, a.seed)
        rows.append(r)
        print(f"{r['n']:>2} {r['lambda']:>7.4f} {r['random_hit_rate']:>13.4f} {r['random_hits']:>6}/{a.k:<2} "
              f"{r['random_mean_sims_to_hit']:>9.1f} {r['targeted_hits']:>5}/{a.k:<2} {r['targeted_mean_sims_to_hit']:>8.1f} "
              f"{r['ratio']:>6.2f} {r['random_sims_per_hit']:>8.1f} {r['targeted_sims_per_hit']:>8.1f} "
              f"{r['ratio_per_hit']:>9.2f} {r['ce_only_mean_sims_to_hit']:>7.1f}", flush=True)
    print("sims: mean simulations to the first hit over K seeds, a miss counted at the budget (both means are lower"
          " bounds); /hit: simulations spent per hit (geometric maximum likelihood); ratios = random / targeted; CE only:"
          " mean simulations of the cross-entropy part once the seed is given (as inside a threshold search)")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
