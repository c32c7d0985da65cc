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

Classes (``--ledger``, comma-separated files): a ledger's ``"trapping_classes"`` or a saved thresholds run's
``thresholds[*].undecided_classes`` (``docs/results/thresholds_full.json``): classes the toolkit computed
(:mod:`proofs_numeric.equilibria.trapping`: a witness's end polished by Newton, certified in interval
arithmetic, continued in lambda to its end), never typed-in states; they seed ``ledger`` and ``split-class``.
``--confirm class`` judges every replay of every method and of random alike by the thresholds' own class rule,
:func:`proofs_numeric.searches.class_confirm.confirm_by_class` (the long replay stays on a member certified in arb
and attracting at lambda, with certified max|e*| >= conv_tol; the classes are polished from the replays' own end
states, :func:`~proofs_numeric.searches.undecided.discover`, Newton, no simulation), whatever the trap rule says;
``--confirm rule`` (default) is the trap rule alone. ``paid``
(:func:`proofs_numeric.searches.class_discovery.paid_class_search`, session 25): discovers its own class by
screening uniform starts at ``--discover-at`` (default lambda - offset), everything charged.

The band where the rare failures are real (session 24, ``docs/results/class_search_bench.md``): N = 7,
lambda in [0.468, 0.473], below the end (0.474465) of the certified attracting class with 5 edges up, 7 down,
9 at rest, where its limit error max|e*| (0.016 at 0.468, 0.0088 at 0.471) is well above the rule's margin and
uniform starts almost never land in its basin.

Prints per row random's hit rate (hits over the simulations spent, a miss counting the budget: geometric
maximum likelihood), per method the hits and the median and mean cost to the first hit over K seeds (a miss
counted at the budget, so random's mean is a lower bound), and the ratios random / method.

    python benchmarks/bench_class_search.py [--k 10] [--budget 300] [--band 4:0.271,4:0.2715,5:0.341]
        [--offset 0.01] [--ledger out/ledger.json[,more.json]] [--rule stock|long] [--methods split,...]
        [--confirm rule|class] [--shape 0.9,1.2,0.01] [--seed 7] [--random-from RUN.json]
    nice -n 19 python benchmarks/bench_class_search.py --k 10 --band 7:0.471 --rule long --confirm class \
        --budget 2048 --ledger docs/results/thresholds_full.json --methods ledger,split-class --shape 0.9,1.2,0.01

``--rate COUNT``: random's hit rate measured directly on COUNT uniform starts per band point (one batch, every
screen-trapped start replayed and class-checked). ``--pool A.json,B.json``: runs of other seed sets (``--seed``)
pooled per band point (median, mean and cost per hit over all seeds); nothing is simulated.

Sessions 23 and 24 (both rules, K = 10 per seed set, what the rows mean): ``docs/results/class_search_bench.md``;
session 24's rows with their witnesses: ``docs/results/class_search_bench_n7.json``.
"""
from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import replace

import numpy as np

from flexflock_base.atomic import write_json
from proofs_numeric.core.profiles import Horizon
from proofs_numeric.core.rules import TRAP
from proofs_numeric.searches.class_confirm import ClassConfirm, ClassConfirmed, ClassVerdict, confirm_by_class
from proofs_numeric.searches.class_discovery import DISCOVERY, Discovery, paid_class_search
from proofs_numeric.searches.class_seeded import (
    ClassSearch,
    ClassSeed,
    class_sampler,
    class_search,
    discover_classes,
)
from proofs_numeric.searches.problems import StaticProblem
from proofs_numeric.searches.splitting import Splitting, splitting_search
from proofs_numeric.searches.targeted import FirstHit, uniform_search
from proofs_numeric.searches.undecided import discover


def read_json(path):
    with open(path) as fh:
        return json.load(fh)


def load_classes(paths) -> list:
    """Class entries (dicts, quadratic potential, one per id) of ledgers (``trapping_classes``) and saved
    thresholds runs (``thresholds[*].undecided_classes``)."""
    out: dict = {}
    for path in paths:
        doc = read_json(path)
        rows = list(doc.get("trapping_classes", []))
        rows += [c for t in doc.get("thresholds", []) for c in (t.get("undecided_classes") or [])]
        for c in rows:
            if c.get("potential") == "quadratic" and c.get("critical_point_X"):
                out.setdefault(c["id"], c)
    return list(out.values())


CONFIRM = ClassConfirm()     # the thresholds' class rule, its default tolerances


class Decider:
    """The replay of every method (random's and every search's alike): the problem's tight long replay, judged by

    * ``confirm="class"``: the thresholds' own class rule,
      :func:`proofs_numeric.searches.class_confirm.confirm_by_class` (the replay stays, on the second half of its
      window, within match_tol of a class member that is certified in arb at lambda, attracting for the holonomic
      linearisation, with certified max|e*| >= conv_tol), whatever the trap rule says of it (a converged or
      failed replay is never a hit). The classes it is judged against are the rule's, not the search's: those
      polished from the replays' own end states (Newton, no simulation; :func:`.undecided.discover`), kept in
      ``known`` (one list shared by every method and seed of a row: a cache, the verdict of a replay does not
      depend on which replay polished its class first);
    * ``confirm="rule"``: the trap rule alone (sessions 23-24's stock and long rows).

    One simulation per call either way."""

    def __init__(self, problem, lam: float, known: list, *, confirm: str = "class", rule: ClassConfirm = CONFIRM):
        if confirm not in ("class", "rule"):
            raise ValueError(f"confirm: {confirm!r}")
        self.problem, self.lam, self.known, self.confirm, self.rule = problem, lam, known, confirm, rule
        self.ends: list = []          # (trap rule status, class id or why not) per replay
        self.witness = None           # the start, assessment and class of the replay that passed

    def __call__(self, u):
        if self.confirm == "rule":
            a = self.problem.replay(self.lam, u)
            self.ends.append((a.status, None))
            if a.status == "trapped":
                self.witness = {"lambda": self.lam, "u": [float(x) for x in u], "replay": a.to_dict(), "class": None}
            return a
        a, path = self.problem.replay_path(self.lam, u, self.rule.samples)
        v = self._verdict(a, path)
        self.ends.append((a.status, v.class_id if v.confirmed else v.reason[:160]))
        if not v.confirmed:
            return replace(a, status="undecided") if a.status == "trapped" else a
        got = ClassConfirmed(a, v)
        self.witness = {"lambda": self.lam, "u": [float(x) for x in u], "replay": got.to_dict(), "class": v.class_id}
        return got

    def _verdict(self, a, path) -> ClassVerdict:
        if path is None or a.status in ("converged", "failed"):
            return ClassVerdict(False, f"the replay is {a.status}")
        p = self.problem
        args = (p.n, p.field, self.lam, p.batch.base.d_nom)
        conv = p.rule.conv_tol
        v = confirm_by_class(path, *args, self.known, self.rule, conv_tol=conv)
        if v.confirmed:
            return v
        n_known = len(self.known)
        n_members = sum(len(kc.members) for kc in self.known)
        self.known.extend(discover(path.Z[:, -1:], *args, self.known))    # the replay's own end, polished
        if len(self.known) == n_known and sum(len(kc.members) for kc in self.known) == n_members:
            return v
        return confirm_by_class(path, *args, self.known, self.rule, conv_tol=conv)

    def hit_at_class(self) -> bool | None:
        """Did a replay pass (None: none replayed; under the class rule a pass is at a class by construction)?"""
        if not self.ends:
            return None
        return self.witness is not None


def uniform(problem, lam, rng, budget, replay, *, batch: int = 16, max_replays: int = 6):
    """:func:`~proofs_numeric.searches.targeted.uniform_search` (the same draws) with the benchmark's decider."""
    hits = FirstHit(problem, lam, replay, max_replays)
    while hits.n_sims < budget and hits.found is None:
        hits(rng.uniform(size=(min(batch, budget - hits.n_sims), problem.dim)))
    return hits.result()


def cost(res, budget: int, extra: int = 0) -> tuple[bool, int]:
    """(hit?, simulations to the first hit: screened starts + replays + extra; the budget on a miss)."""
    if res.sims_to_hit is None:
        return False, budget
    return True, min(budget, extra + res.sims_to_hit + res.n_replays)


def discovered(problem, lam, offset, rng, budget, ce, replay=None):
    disc = discover_classes(problem, lam - offset, rng, budget=budget // 2, witnesses=3, alive_at=lam)
    if disc.simulations >= budget:
        return False, budget, disc
    rest = class_search(problem, lam, list(disc.classes), rng,
                        ClassSearch(**{**ce.__dict__, "budget": max(budget - disc.simulations, ce.population)}),
                        replay=replay)
    return (*cost(rest, budget, disc.simulations), disc)


RULES = {"stock": TRAP, "long": replace(TRAP, horizon_factor=100.0, replay_factor=300.0)}


def seeded(problem, lam, seed_offset, rng, budget, sp, replay=None):
    """(charged run, free run): a uniform search at lam - seed_offset to one witness, splitting from its start."""
    disc = uniform_search(problem, lam - seed_offset, rng, budget, max_replays=sp.max_replays)
    spent = disc.n_sims + disc.n_replays
    if disc.witness_u is None:
        return (False, budget), (False, budget)
    res = splitting_search(problem, lam, rng, sp, seeds=[disc.witness_u], replay=replay)
    return cost(res, budget, spent), cost(res, budget)


def summary(runs, budget, at_class=None) -> dict:
    c = np.array([r[1] for r in runs], float)
    hits = sum(r[0] for r in runs)
    out = {"hits": hits, "costs": c.tolist(), "median": float(np.median(c)), "mean": float(c.mean()),
           "per_hit": float(c.sum() / hits) if hits else float("inf")}
    if at_class is not None:     # hits whose replay ended at a class attracting at lambda
        out["at_class"] = sum(bool(a) for r, a in zip(runs, at_class) if r[0])
    return out


def paid(problem, lam, lam_discover, rng, ce, dsc, replay):
    """(hit, simulations to it, discovery's simulations): :func:`~proofs_numeric.searches.class_discovery.
    paid_class_search`, everything charged (the discovery's screened starts, the search's starts and replays)."""
    got = paid_class_search(problem, lam, rng, ce, lam_discover=lam_discover, discovery=dsc, replay=replay)
    hit = got.sims_to_hit
    return (hit is not None, min(ce.budget, hit) if hit is not None else ce.budget, got.discovery.simulations)


def row(n, lam, k, budget, offset, seed, entries, *, adapt=True, rule="stock", methods=("discovered",),
        seed_offset=0.003, max_replays=32, confirm="rule", shape=(), random_from=(), discovery=DISCOVERY,
        discover_at=None, with_random=True):
    """One band point: random and every method in ``methods``, K seeds each, with one :class:`Decider` per seed
    (``entries``: class dicts of this N, or None; ``shape``: (scale_lo, scale_hi, jitter) of the class-shaped
    starts; ``random_from``: rows of an earlier run whose random column, for the same seeds, budget and rule, is
    reused instead of rerun: the uniform draws are the same, number for number; ``discovery``, ``discover_at``:
    the ``paid`` method's discovery settings and lambda, default lam - offset)."""
    problem = StaticProblem(n, "quadratic", Horizon(60.0, 121), rule=RULES[rule])
    shape = dict(zip(("scale_lo", "scale_hi", "jitter"), shape))
    ce = ClassSearch(budget=budget, adapt=adapt, max_replays=max_replays, **shape)
    sp = Splitting(budget=budget, max_replays=max_replays)
    classes = None if entries is None else [ClassSeed.from_ledger(c) for c in entries]
    fresh = None if classes is None else class_sampler(problem, lam, classes, **shape)
    out = {"n": n, "lambda": lam, "k": k, "budget": budget, "offset": offset, "rule": rule, "confirm": confirm,
           "seed": seed, "max_replays": max_replays, "shape": shape, "adapt": adapt, "seconds": {}}
    lam_d = lam - offset if discover_at is None else float(discover_at)
    if "paid" in methods:
        out["paid_settings"] = {"lambda_discover": lam_d, **discovery.__dict__}
    old = next((r for r in random_from if all(r.get(key) == out[key] for key in SAME_DRAWS)), None)
    if old is not None:
        out.update(random=old["random"], random_hit_rate=old["random_hit_rate"], random_sims=old["random_sims"])
        out["witnesses"] = {"random": old["witnesses"]["random"]}
        out["seconds"]["random"] = {**old["seconds"]["random"], "reused": True}
    # method -> (rng stream, run(rng, replay) -> (hit, cost)); "split-seed" also yields its seed-free twin
    table = {
        "random": (0, lambda g, rp: cost(uniform(problem, lam, g, budget, rp, max_replays=max_replays), budget)),
        "discovered": (1, lambda g, rp: discovered(problem, lam, offset, g, budget, ce, rp)[:2]),
        "ledger": (2, lambda g, rp: cost(class_search(problem, lam, classes, g, ce, replay=rp), budget)),
        "split": (3, lambda g, rp: cost(splitting_search(problem, lam, g, sp, replay=rp), budget)),
        "split-class": (4, lambda g, rp: cost(splitting_search(problem, lam, g, sp, fresh=fresh, replay=rp), budget)),
        "split-seed": (5, lambda g, rp: seeded(problem, lam, seed_offset, g, budget, sp, rp)),
        "paid": (6, lambda g, rp: paid(problem, lam, lam_d, g, ce, discovery, rp)),
    }
    known: list = []          # the decider's classes (polished from replays' ends): one cache per row
    for name in ([] if old or not with_random else ["random"]) + [m for m in methods if m in table]:
        stream, run = table[name]
        if classes is None and name in ("ledger", "split-class"):
            continue
        t0, c0 = time.perf_counter(), time.process_time()
        got, where, wits, cpus = [], [], [], []
        for j in range(k):
            dec = Decider(problem, lam, known, confirm=confirm)
            c1 = time.process_time()
            got.append(run(np.random.default_rng([seed, n, j] + ([stream] if stream else [])), dec))
            cpus.append(round(time.process_time() - c1, 2))
            where.append(dec.hit_at_class())
            wits.append(dec.witness)
        out["seconds"][name] = {"wall": round(time.perf_counter() - t0, 1), "cpu": round(time.process_time() - c0, 1),
                                "cpu_per_seed": cpus}
        if name == "split-seed":
            out["split-seed"] = summary([g[0] for g in got], budget, where)
            out["seed-free"] = summary([g[1] for g in got], budget, where)
        elif name == "paid":
            out[name] = summary([g[:2] for g in got], budget, where)
            out[name]["discovery_sims"] = [g[2] for g in got]
        else:
            out[name] = summary(got, budget, where)
        out.setdefault("witnesses", {})[name] = wits    # replayable: StaticProblem(n, ...).replay(lam, u)
        if name == "random":
            out["random_hit_rate"] = out["random"]["hits"] / sum(out["random"]["costs"])
            out["random_sims"] = int(sum(out["random"]["costs"]))
    return ratios(out) if "random" in out else out


def ratios(out: dict) -> dict:
    """Random / method of the median and the mean, per method of the row ``out`` (in place; returns it)."""
    r = out["random"]
    for m in ALL_METHODS:
        if m in out:
            out[m]["ratio_median"] = r["median"] / out[m]["median"]
            out[m]["ratio_mean"] = r["mean"] / out[m]["mean"]
    return out


SAME_DRAWS = ("n", "lambda", "k", "budget", "rule", "confirm", "seed", "max_replays")


def merged(rows) -> list:
    """Rows of separate runs of the same band point and seeds (``SAME_DRAWS``) joined into one (methods, seconds
    and witnesses united, ratios against the one random column), in first-seen order."""
    out: dict = {}
    for r in rows:
        key = tuple(json.dumps(r.get(k)) for k in SAME_DRAWS)
        g = out.setdefault(key, {k: v for k, v in r.items() if k not in ("seconds", "witnesses")}
                           | {"seconds": {}, "witnesses": {}})
        for m in ("random", *ALL_METHODS):
            if m in r:
                g[m] = r[m]
        for k in ("random_hit_rate", "random_sims", "paid_settings"):
            if k in r:
                g[k] = r[k]
        g["seconds"].update(r.get("seconds", {}))
        g["witnesses"].update(r.get("witnesses", {}))
    return [ratios(g) if "random" in g else g for g in out.values()]


ALL_METHODS = ("discovered", "ledger", "paid", "split", "split-class", "split-seed", "seed-free")


def rate(n: int, lam: float, count: int, seed: int, entries, *, rule: str = "long") -> dict:
    """Random's hit rate measured directly: ``count`` uniform starts screened in one batch, every screen-trapped one
    replayed by the :class:`Decider` with ``--confirm class``; the confirmed hits, their classes, the rate and its
    one-sided 95 % Clopper-Pearson upper bound (:func:`~proofs_numeric.searches.thresholds.failure_bound`)."""
    from collections import Counter

    from proofs_numeric.searches.thresholds import failure_bound

    problem = StaticProblem(n, "quadratic", Horizon(60.0, 121), rule=RULES[rule])
    c0 = time.process_time()
    U = np.random.default_rng([seed, n, 11]).uniform(size=(count, problem.dim))
    _scores, status = problem.evaluate(lam, U)
    dec = Decider(problem, lam, [], confirm="class")
    hits = [k for k in range(count) if status[k] == "trapped" and dec(U[k]).status == "trapped"]
    return {"n": n, "lambda": lam, "rule": rule, "starts": count, "seed": seed, "screen": dict(Counter(status)),
            "replays": [[st, w] for st, w in dec.ends], "hits": len(hits), "rate": len(hits) / count,
            "bound95": failure_bound(len(hits), count), "cpu": round(time.process_time() - c0, 1)}


def pooled(rows) -> list:
    """Rows of several runs (seed sets) pooled per (N, lambda, rule, confirm, shape): per method the K's, hits,
    median and mean over all seeds and the cost per hit (all simulations / hits: the geometric maximum
    likelihood of 1 / hit rate), and the ratios random / method of all three."""
    groups: dict = {}
    for r in rows:
        key = (r["n"], r["lambda"], r["rule"], r.get("confirm"), json.dumps(r.get("shape", {}), sort_keys=True),
               r.get("adapt", True))
        groups.setdefault(key, []).append(r)
    out = []
    for key, rs in groups.items():
        if len({r.get("seed") for r in rs}) < len(rs):
            raise SystemExit(f"--pool: two runs of the same seed set for {key}")
        g = {"n": key[0], "lambda": key[1], "rule": key[2], "confirm": key[3], "shape": json.loads(key[4]),
             "adapt": key[5], "seeds": [r.get("seed") for r in rs]}
        for m in ("random", *ALL_METHODS):
            if all(m in r for r in rs):
                c = np.array([x for r in rs for x in r[m]["costs"]], float)
                hits = sum(r[m]["hits"] for r in rs)
                g[m] = {"k": len(c), "hits": hits, "median": float(np.median(c)), "mean": float(c.mean()),
                        "per_hit": float(c.sum() / hits) if hits else float("inf")}
        for m in ALL_METHODS:
            if m in g:
                g[m].update({f"ratio_{q}": g["random"][q] / g[m][q] for q in ("median", "mean", "per_hit")})
        out.append(g)
    return out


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
    ap.add_argument("--shape", default=None, help="scale_lo,scale_hi,jitter of the class-shaped starts (ledger, split-class)")
    ap.add_argument("--random-from", default=None, help="JSON of an earlier run: reuse its random column (same seeds)")
    ap.add_argument("--confirm", choices=("rule", "class"), default="rule",
                    help="a hit: the trap rule's replay (rule), and its end at a class attracting at lambda (class)")
    ap.add_argument("--discover-at", type=float, default=None, help="lambda of the paid method's discovery (default: lambda - offset)")
    ap.add_argument("--discovery", default=None, help="batch,polish of the paid method's discovery (its budget: the "
                    "whole --budget, the class search getting what it leaves)")
    ap.add_argument("--rate", type=int, default=0, help="measure random's hit rate on this many uniform starts per band point, run nothing else")
    ap.add_argument("--no-random", action="store_true", help="run the methods only (join with a random run by --merge)")
    ap.add_argument("--merge", default=None, help="JSON files of runs of the same band points and seeds: write them "
                    "joined (--json), run nothing")
    ap.add_argument("--pool", default=None, help="JSON files of earlier runs (other seeds): print them pooled, run nothing")
    a = ap.parse_args()
    if a.merge:
        rows = merged([r for path in a.merge.split(",") for r in read_json(path)])
        if a.json:
            write_json(a.json, rows)
        for r in rows:
            print(f"N = {r['n']}, lambda = {r['lambda']}, seed {r['seed']}: "
                  + "; ".join(f"{m} {r[m]['hits']}/{r['k']} med {r[m]['median']:.1f} mean {r[m]['mean']:.1f}"
                              + (f" ratio {r[m]['ratio_median']:.2f} / {r[m]['ratio_mean']:.2f}" if m != "random" and
                                 "ratio_median" in r[m] else "") for m in ("random", *ALL_METHODS) if m in r))
        return
    if a.pool:
        rows = [r for path in a.pool.split(",") for r in read_json(path)]
        for g in pooled(rows):
            line = (f"N = {g['n']}, lambda = {g['lambda']}, {g['rule']}/{g['confirm']}, shape {g['shape'] or 'default'}"
                    f"{'' if g['adapt'] else ', no adapt'}, seeds {g['seeds']}:")
            for m in ("random", *ALL_METHODS):
                if m in g:
                    x = g[m]
                    line += f"\n  {m:>11}: K {x['k']}, hits {x['hits']}, med {x['median']:.1f}, mean {x['mean']:.1f}, per hit {x['per_hit']:.1f}"
                    if m != "random":
                        line += f"; ratios {x['ratio_median']:.2f} / {x['ratio_mean']:.2f} / {x['ratio_per_hit']:.2f}"
            print(line)
        return
    if a.rate:
        entries = load_classes(a.ledger.split(",")) if a.ledger else []
        got = []
        for item in a.band.split(","):
            n, lam = item.split(":")
            r = rate(int(n), float(lam), a.rate, a.seed, [c for c in entries if int(c["n"]) == int(n)], rule=a.rule)
            got.append(r)
            print(f"N = {r['n']}, lambda = {r['lambda']}, rule {r['rule']} (+ end at an attracting class): "
                  f"{r['hits']} confirmed hits in {r['starts']} uniform starts (rate {r['rate']:.4%}, <= "
                  f"{r['bound95']:.4%} at 95 %); screen {r['screen']}; replays {r['replays']}; {r['cpu']} CPU s",
                  flush=True)
        if a.json:
            write_json(a.json, got)
        return
    wanted = tuple(m.strip() for m in a.methods.split(","))
    if not set(wanted) <= set(ALL_METHODS):
        ap.error(f"--methods: unknown {sorted(set(wanted) - set(ALL_METHODS))}")
    classes = load_classes(a.ledger.split(",")) if a.ledger else None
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
                None if classes is None else [c for c in classes if int(c["n"]) == int(n)], adapt=not a.no_adapt,
                rule=a.rule, methods=tuple(methods), seed_offset=a.seed_offset, max_replays=a.max_replays,
                confirm=a.confirm, shape=tuple(float(v) for v in a.shape.split(",")) if a.shape else (),
                random_from=read_json(a.random_from) if a.random_from else (), discover_at=a.discover_at,
                discovery=Discovery(**dict(zip(("batch", "polish"), map(int, a.discovery.split(",")))), budget=a.budget)
                if a.discovery else replace(DISCOVERY, budget=a.budget), with_random=not a.no_random)
        rows.append(r)
        x = r.get("random", {"hits": 0, "median": math.nan, "mean": math.nan})
        line = (f"{r['n']:>2} {r['lambda']:>7.4f} {r.get('random_hit_rate', math.nan):>9.5f} {x['hits']:>5}/{a.k:<2} "
                f"{x['median']:>6.1f} {x['mean']:>6.1f}")
        for m in (m for m in methods if m in r):
            y = r[m]
            line += (f" | {y['hits']:>5}/{a.k:<2}@{y.get('at_class', '-')!s:<2} {y['median']:>6.1f} {y['mean']:>6.1f}"
                     f" {y.get('ratio_median', math.nan):>9.2f} {y.get('ratio_mean', math.nan):>6.2f}")
        print(line, flush=True)
    print("cost to the first hit: screened starts + replays (+ discovery: uniform starts at lambda - offset, their "
          "replays, one reference run per witness), a miss counted at the budget; med/mean over K seeds; ratio = "
          "random / method (random's mean is a lower bound when it misses); rand rate: random's hits / simulations; "
          "@k: hits whose replay ended at a class attracting at lambda")
    for r in rows:
        print(f"N = {r['n']}, lambda = {r['lambda']}: CPU s " + ", ".join(f"{m} {v['cpu']}" for m, v in r["seconds"].items()))
    if a.json:
        write_json(a.json, rows)


if __name__ == "__main__":
    main()
