"""``flexflock falsify [CLAIM ...] [--budget N] [--seed S] [--scheduler ADDRESS] [-o/--out DIR] [--serial] [--json [PATH]]``.

Runs the falsification campaigns (optimiser vs uniform random search, same budget) on Dask, prints the
statistics and one verdict per claim, and writes witnesses (scenario TOML + JSON) and
``campaign_PROFILE.json`` to ``--out``.
"""
from __future__ import annotations

import math

from flexflock_base.commandline import SRC, STDOUT, add_json, emit_json, integer, json_target, out_dir
from flexflock_base.errors import InputError
from flexflock_base.limits import LIMITS
from proofs_numeric.cli.args import claim_list, scheduler_address, seed
from proofs_numeric.core.profiles import PROFILES, profile_named
from proofs_numeric.core.searchers import METHODS
from proofs_numeric.model.claims import SEARCHABLE, claim_named
from proofs_numeric.searches.campaign import campaign_summary, run_campaign, verdicts_of


def add_arguments(parser) -> None:
    parser.add_argument("claims", nargs="*", metavar="CLAIM", help=f"claim ids (default all: {', '.join(SEARCHABLE)})")
    parser.add_argument("--profile", choices=tuple(PROFILES), default="quick")
    parser.add_argument("--budget", type=int, help="simulations per search run (default from the profile)")
    parser.add_argument("--reps", type=int, help="replicates K per method (default from the profile)")
    parser.add_argument("--seed", type=int, help="campaign seed (default from the profile)")
    parser.add_argument("--optimizer", choices=tuple(m for m in METHODS if m != "random"), default="nelder-mead")
    parser.add_argument("--scheduler", help="address of an existing Dask scheduler (default: a LocalCluster)")
    parser.add_argument("--serial", action="store_true", help="run in this process, no Dask")
    parser.add_argument("-o", "--out", help="directory for witnesses and the campaign summary")
    add_json(parser, "the campaign summary")


def _simulations(args) -> int:
    """Search simulations the campaign will run: claims x methods x replicates x budget (profile defaults)."""
    prof = profile_named(args.profile).campaigns
    reps = args.reps or prof.reps
    return sum((args.budget or prof.budget(claim_named(c).search.profile_family)) * reps * 2
               for c in (args.claims or SEARCHABLE))


def _check(args):
    """Every flag, before any work; returns the checked --out directory and --json target."""
    if args.claims:
        claim_list("CLAIM", args.claims, SEARCHABLE)
    for name in ("budget", "reps"):
        v = getattr(args, name)
        if v is not None:
            integer(f"--{name}", v, 1, LIMITS.max_budget, why="limit max_budget")
    seed("--seed", args.seed)
    scheduler_address("--scheduler", args.scheduler)
    if args.serial and args.scheduler:
        raise InputError("give either --serial or --scheduler", source=SRC, field="--scheduler")
    total = _simulations(args)
    if total > LIMITS.max_budget:
        flag = "--budget" if args.budget else "--reps" if args.reps else "CLAIM"
        raise InputError(f"{total} simulations (claims x 2 methods x replicates x budget) exceed the limit "
                         f"max_budget = {LIMITS.max_budget}", source=SRC, field=flag)
    return out_dir("--out", args.out), json_target(args.json)


def _fmt(v) -> str:
    return "-" if v is None else (f"{v:g}" if isinstance(v, float) and math.isfinite(v) else str(v))


def run(args) -> int:
    out, target = _check(args)
    res = run_campaign(args.claims or None, profile=profile_named(args.profile), seed=args.seed, budget=args.budget, reps=args.reps,
                       methods=(args.optimizer, "random"), scheduler=args.scheduler, serial=args.serial,
                       out_dir=out, progress=True)
    verdicts = verdicts_of(res)
    emit_json(campaign_summary(res), target)
    if target == STDOUT:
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
