"""``flexflock falsify [CLAIM ...] [--budget N] [--seed S] [--scheduler ADDRESS] [--out DIR] [--serial]``.

Runs the falsification campaigns (optimiser vs uniform random search, same budget) on Dask, prints the
statistics and one verdict per claim, and writes witnesses (scenario TOML + JSON) and
``campaign_PROFILE.json`` to ``--out``.
"""
from __future__ import annotations

import json
import math

from flexflock_base.errors import InputError

from .campaign import campaign_summary, run_campaign, verdicts_of
from .claims import SEARCHABLE
from .profiles import PROFILES
from .searchers import METHODS


def add_arguments(parser) -> None:
    parser.add_argument("claims", nargs="*", metavar="CLAIM", help=f"claim ids (default all: {', '.join(SEARCHABLE)})")
    parser.add_argument("--profile", choices=tuple(PROFILES), default="quick")
    parser.add_argument("--budget", type=int, help="simulations per search run (default from the profile)")
    parser.add_argument("--reps", type=int, help="replicates K per method (default from the profile)")
    parser.add_argument("--seed", type=int, help="campaign seed (default from the profile)")
    parser.add_argument("--optimizer", choices=tuple(m for m in METHODS if m != "random"), default="nelder-mead")
    parser.add_argument("--scheduler", help="address of an existing Dask scheduler (default: a LocalCluster)")
    parser.add_argument("--serial", action="store_true", help="run in this process, no Dask")
    parser.add_argument("--out", help="directory for witnesses and the campaign summary")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def _check(args) -> None:
    src = "<command line>"
    for c in args.claims:
        if c not in SEARCHABLE:
            raise InputError(f"unknown claim {c!r} (known: {', '.join(SEARCHABLE)})", source=src, field="CLAIM")
    for name in ("budget", "reps"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise InputError("must be a positive integer", source=src, field=f"--{name}")
    if args.seed is not None and args.seed < 0:
        raise InputError("must be a non-negative integer", source=src, field="--seed")
    if args.serial and args.scheduler:
        raise InputError("give either --serial or --scheduler", source=src, field="--scheduler")


def _fmt(v) -> str:
    return "-" if v is None else (f"{v:g}" if isinstance(v, float) and math.isfinite(v) else str(v))


def run(args) -> int:
    _check(args)
    res = run_campaign(args.claims or None, profile=args.profile, seed=args.seed, budget=args.budget, reps=args.reps,
                       methods=(args.optimizer, "random"), scheduler=args.scheduler, serial=args.serial,
                       out_dir=args.out, progress=True)
    verdicts = verdicts_of(res)
    if args.json:
        print(json.dumps(campaign_summary(res), indent=2, default=str))
        return 0
    print(f"campaign profile {res.profile}, seed {res.seed}")
    print(f"{'claim':30s} {'method':12s} {'falsified':>9s} {'median sims':>11s} {'sims':>5s} {'slow':>4s} {'best':>10s}")
    for cid, by_m in res.stats.items():
        for meth, s in by_m.items():
            print(f"{cid:30s} {meth:12s} {s['falsified']:>4d}/{s['K']:<4d} {_fmt(s['median_sims_to_falsify']):>11s} "
                  f"{s['sims']:>5d} {s['slow_candidates']:>4d} {s['best_robustness']:>10.4g}")
    for v in verdicts:
        print(f"{v.kind.value:12s} {v.claim_id}: {v.evidence.summary}")
        w = v.evidence.witness
        if w.get("scenario_path"):
            print(f"{'':12s} witness {w['scenario_path']}  (rerun: {w['rerun']})")
    return 0
