"""Falsification power near lambda_c: starts near a trapping class against uniform random, same budget.

For each (N, lambda) of the band (repaired Theorem 1, complete graph, quadratic field; lambda just below the
quick ledger's lambda_c bracket), K seeds of each method get the same budget and stop at the first witness (a
start the batched trap rule calls trapped on [T, 10 T] (30 T if undecided) whose replay by the reference
simulator at 100x tighter tolerances on [0, 30 T] passes the decay bound again: the thresholds' rule).
A method's cost to the first hit counts every simulation: screened starts up to the hit, every replay, and
for ``discovered`` the whole discovery:

* ``random``: uniform starts (:func:`~proofs_numeric.searches.targeted.uniform_search`);
* ``discovered``: uniform starts at ``lambda - offset`` until a witness, one reference run of it on [0, 30 T]
  classified into its trapping class (Newton, no simulation; repeated up to 3 witnesses until a class exists at
  lambda), then :func:`~proofs_numeric.searches.class_seeded.class_search` at lambda with the rest of the
  budget. Nothing is carried between seeds or rows: each seed discovers its own class.
* ``ledger`` (with ``--ledger``): the same search seeded with the classes of a ledger's ``trapping_classes``
  (precomputed: their cost is the ledger's, not counted here).
* ``split`` (:func:`~proofs_numeric.searches.splitting.splitting_search`): multilevel splitting from uniform
  starts, no prior knowledge, everything charged;
* ``split-class`` (with ``--ledger``): splitting whose fresh starts are class-shaped (the class given, free);
* ``split-seed``: uniform search at ``lambda - seed_offset`` to a replayed witness, then splitting at lambda
  seeded with that witness's start; ``split-seed`` charges the seed's search, ``seed-free`` is the same runs
  without it (the seed given, as the threshold bisection has it from its lower lambda).

``--rule long`` judges every method (and random) by the trap rule on a horizon ten times longer: screen on
[T, 100 T] (undecided: [T, 300 T]), replay at tight tolerances on [0, 300 T] (the issue's "confirm by a horizon
ten times longer with a decay bound"); ``stock`` is the thresholds' rule (10 T / 30 T).

Prints per row random's hit rate (hits over the simulations spent, a miss counting the budget: geometric
maximum likelihood), per method the hits and the median and mean cost to the first hit over K seeds (a miss
counted at the budget, so random's mean is a lower bound), and the ratios random / method.

    python benchmarks/bench_class_search.py [--k 10] [--budget 300] [--band 4:0.271,4:0.2715,5:0.341]
        [--offset 0.01] [--ledger out/ledger.json[,more.json]] [--rule stock|long] [--methods split,...]

Session 23's measurement (both rules, K = 10, what the rows mean): ``docs/results/class_search_bench.md``.
"""
from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

from proofs_numeric.core.profiles import Horizon
from proofs_numeric.core.rules import TRAP
from proofs_numeric.searches.class_seeded import (
    ClassSearch,
    ClassSeed,
    class_sampler,
    class_search,
    discover_classes,
)
from proofs_numeric.searches.problems import StaticProblem
from proofs_numeric.searches.splitting import Splitting, splitting_search
from proofs_numeric.searches.targeted import uniform_search


def cost(res, budget: int, extra: int = 0) -> tuple[bool, int]:
    """(hit?, simulations to the first hit: screened starts + replays + extra; the budget on a miss)."""
    if res.sims_to_hit is None:
        return False, budget
    return True, min(budget, extra + res.sims_to_hit + res.n_replays)


def discovered(problem, lam, offset, rng, budget, ce):
    disc = discover_classes(problem, lam - offset, rng, budget=budget // 2, witnesses=3, alive_at=lam)
    if disc.simulations >= budget:
        return False, budget, disc
    rest = class_search(problem, lam, list(disc.classes), rng,
                        ClassSearch(**{**ce.__dict__, "budget": max(budget - disc.simulations, ce.population)}))
    return (*cost(rest, budget, disc.simulations), disc)


RULES = {"stock": TRAP, "long": replace(TRAP, horizon_factor=100.0, replay_factor=300.0)}


def seeded(problem, lam, seed_offset, rng, budget, sp):
    """(charged run, free run): a uniform search at lam - seed_offset to one witness, splitting from its start."""
    disc = uniform_search(problem, lam - seed_offset, rng, budget, max_replays=sp.max_replays)
    spent = disc.n_sims + disc.n_replays
    if disc.witness_u is None:
        return (False, budget), (False, budget)
    res = splitting_search(problem, lam, rng, sp, seeds=[disc.witness_u])
    return cost(res, budget, spent), cost(res, budget)


def summary(runs, budget) -> dict:
    c = np.array([r[1] for r in runs], float)
    hits = sum(r[0] for r in runs)
    return {"hits": hits, "costs": c.tolist(), "median": float(np.median(c)), "mean": float(c.mean()),
            "per_hit": float(c.sum() / hits) if hits else float("inf")}


def row(n, lam, k, budget, offset, seed, ledger_classes, *, adapt=True, rule="stock", methods=("discovered",),
        seed_offset=0.003, max_replays=32):
    problem = StaticProblem(n, "quadratic", Horizon(60.0, 121), rule=RULES[rule])
    ce = ClassSearch(budget=budget, adapt=adapt, max_replays=max_replays)
    sp = Splitting(budget=budget, max_replays=max_replays)
    out = {"n": n, "lambda": lam, "k": k, "budget": budget, "offset": offset, "rule": rule, "seconds": {}}

    def timed(name, runs):
        t0, c0 = time.perf_counter(), time.process_time()
        got = [runs(j) for j in range(k)]
        out["seconds"][name] = {"wall": round(time.perf_counter() - t0, 1), "cpu": round(time.process_time() - c0, 1)}
        return got

    rnd = timed("random", lambda j: cost(uniform_search(problem, lam, np.random.default_rng([seed, n, j]), budget,
                                                        max_replays=max_replays), budget))
    out["random"] = summary(rnd, budget)
    if "discovered" in methods:
        dis = timed("discovered", lambda j: discovered(problem, lam, offset, np.random.default_rng([seed, n, j, 1]),
                                                       budget, ce))
        out["discovered"] = summary(dis, budget)
        out["discovery_sims_mean"] = float(np.mean([d[2].simulations for d in dis]))
    if ledger_classes is not None and "ledger" in methods:
        out["ledger"] = summary(timed("ledger", lambda j: cost(class_search(
            problem, lam, ledger_classes, np.random.default_rng([seed, n, j, 2]), ce), budget)), budget)
    if "split" in methods:
        out["split"] = summary(timed("split", lambda j: cost(splitting_search(
            problem, lam, np.random.default_rng([seed, n, j, 3]), sp), budget)), budget)
    if ledger_classes is not None and "split-class" in methods:
        fresh = class_sampler(problem, lam, ledger_classes)
        out["split-class"] = summary(timed("split-class", lambda j: cost(splitting_search(
            problem, lam, np.random.default_rng([seed, n, j, 4]), sp, fresh=fresh), budget)), budget)
    if "split-seed" in methods:
        both = timed("split-seed", lambda j: seeded(problem, lam, seed_offset, np.random.default_rng([seed, n, j, 5]),
                                                    budget, sp))
        out["split-seed"] = summary([b[0] for b in both], budget)
        out["seed-free"] = summary([b[1] for b in both], budget)
    r = out["random"]
    out["random_hit_rate"] = r["hits"] / sum(x[1] for x in rnd)
    for m in ALL_METHODS:
        if m in out:
            out[m]["ratio_median"] = r["median"] / out[m]["median"]
            out[m]["ratio_mean"] = r["mean"] / out[m]["mean"]
    return out


ALL_METHODS = ("discovered", "ledger", "split", "split-class", "split-seed", "seed-free")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--k", type=int, default=10)
    ap.add_argument("--budget", type=int, default=300)
    ap.add_argument("--band", default="4:0.271,4:0.2715,5:0.341")
    ap.add_argument("--offset", type=float, default=0.01, help="lambda offset of the discovery (below the band)")
    ap.add_argument("--ledger", default=None, help="ledger JSON file(s), comma-separated, whose trapping_classes seed 'ledger' and 'split-class'")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--json", default=None)
    ap.add_argument("--no-adapt", action="store_true", help="no cross-entropy on scale and jitter")
    ap.add_argument("--rule", choices=sorted(RULES), default="stock", help="trap rule of every method (docstring)")
    ap.add_argument("--methods", default="discovered,ledger", help=f"comma list of {','.join(ALL_METHODS)}")
    ap.add_argument("--seed-offset", type=float, default=0.003, help="lambda offset of split-seed's seed search")
    ap.add_argument("--max-replays", type=int, default=32, help="replays allowed per search (every method)")
    a = ap.parse_args()
    wanted = tuple(m.strip() for m in a.methods.split(","))
    if not set(wanted) <= set(ALL_METHODS):
        ap.error(f"--methods: unknown {sorted(set(wanted) - set(ALL_METHODS))}")
    classes = None
    if a.ledger:
        classes = []
        for path in a.ledger.split(","):
            with open(path) as fh:
                classes += [ClassSeed.from_ledger(c) for c in json.load(fh).get("trapping_classes", [])
                            if c.get("potential") == "quadratic"]
    methods = [m for m in ALL_METHODS if (m in wanted or (m == "seed-free" and "split-seed" in wanted))
               and (classes is not None or m not in ("ledger", "split-class"))]
    head = f"{'N':>2} {'lambda':>7} {'rand rate':>9} {'random hits med mean':>21}"
    for m in methods:
        head += f" | {m + ' hits med mean':>24} {'ratio med':>9} {'mean':>6}"
    print(head)
    rows = []
    for item in a.band.split(","):
        n, lam = item.split(":")
        r = row(int(n), float(lam), a.k, a.budget, a.offset, a.seed,
                None if classes is None else [c for c in classes if c.n == int(n)], adapt=not a.no_adapt,
                rule=a.rule, methods=tuple(methods), seed_offset=a.seed_offset, max_replays=a.max_replays)
        rows.append(r)
        x = r["random"]
        line = (f"{r['n']:>2} {r['lambda']:>7.4f} {r['random_hit_rate']:>9.4f} {x['hits']:>5}/{a.k:<2} "
                f"{x['median']:>6.1f} {x['mean']:>6.1f}")
        for m in methods:
            y = r[m]
            line += (f" | {y['hits']:>8}/{a.k:<2} {y['median']:>6.1f} {y['mean']:>6.1f} {y['ratio_median']:>9.2f}"
                     f" {y['ratio_mean']:>6.2f}")
        print(line, flush=True)
    print("cost to the first hit: screened starts + replays (+ discovery: uniform starts at lambda - offset, their "
          "replays, one reference run per witness), a miss counted at the budget; med/mean over K seeds; ratio = "
          "random / method (random's mean is a lower bound when it misses); rand rate: random's hits / simulations")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
