"""``flexflock stationary``: search for spurious (e != 0) stationary points and test their attraction."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from flexflock_base.atomic import write_json
from flexflock_base.errors import InputError

from .stationary import (
    AnalysisConfig,
    SearchConfig,
    analyse_problem,
    make_problem,
    radius_edges,
    stationary_verdicts,
    verdict_from_analysis,
)


def add_arguments(parser) -> None:
    parser.add_argument("--field", default="quadratic")
    parser.add_argument("--potential", default="quadratic", choices=("quadratic", "log_barrier"))
    parser.add_argument("--policy", default="asp", choices=("asp", "fixed"))
    parser.add_argument("--n", type=int, nargs="+", default=[5])
    parser.add_argument("--graph", choices=("complete", "radius"), default="complete")
    parser.add_argument("--radius", type=float, default=2.5, help="radius graph of seeded random positions")
    parser.add_argument("--lambda", dest="lam", type=float, default=1.0)
    parser.add_argument("--d-nom", type=float, default=2.0)
    parser.add_argument("--k-f", type=float, default=1.0)
    parser.add_argument("--r", type=float, default=10.0)
    parser.add_argument("--starts", type=int, default=SearchConfig.n_starts)
    parser.add_argument("--seed", type=int, default=SearchConfig.seed)
    parser.add_argument("--delta", type=float, default=SearchConfig.delta)
    parser.add_argument("--max-points", type=int, default=6)
    parser.add_argument("--profile", choices=("quick", "full"), help="run the verdict profile instead")
    parser.add_argument("--out", help="directory for one JSON file per problem")
    parser.add_argument("--json", action="store_true")


def _check(args):
    for name in ("lam", "d_nom", "k_f", "r", "delta", "radius"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            raise InputError("must be a positive number", source="<command line>",
                             field="--" + {"lam": "lambda"}.get(name, name).replace("_", "-"))
    if any(n < 2 for n in args.n):
        raise InputError("need at least 2 agents", source="<command line>", field="--n")
    if args.starts < 1:
        raise InputError("need at least one start", source="<command line>", field="--starts")


def run(args) -> int:
    if args.profile:
        verdicts = [v.to_dict() for v in stationary_verdicts(args.profile)]
        if args.out:
            write_json(Path(args.out) / f"stationary_verdicts_{args.profile}.json", verdicts)
        print(json.dumps(verdicts, indent=2, default=str) if args.json else
              "\n".join(f"{v['kind']:12s} {v['params']}  {v['evidence']['summary']}" for v in verdicts))
        return 0
    _check(args)
    scfg = SearchConfig(n_starts=args.starts, seed=args.seed, delta=args.delta)
    acfg = AnalysisConfig()
    results = []
    for n in args.n:
        edges = None
        if args.graph == "radius":
            pos = np.random.default_rng(args.seed).uniform(-2.0, 2.0, (n, 2))
            edges = radius_edges(pos, args.radius)
            if not edges:
                raise InputError("radius graph has no edge", source="<command line>", field="--radius")
        prob = make_problem(args.field, args.policy, args.potential, n, edges, lam=args.lam, d_nom=args.d_nom,
                            k_f=args.k_f, r=args.r, graph=args.graph)
        analysis = analyse_problem(prob, scfg, acfg, args.max_points)
        an = analysis.to_dict() | {"verdict": verdict_from_analysis(analysis, scfg).to_dict()}
        results.append(an)
        if args.out:
            lab = an["problem"]
            name = (f"stationary_{lab['field']}_{lab['potential']}_{lab['policy']}_{lab['graph']}_n{n}"
                    f"_lam{lab['lambda']:.6g}.json").replace("/", "_")
            write_json(Path(args.out) / name, an)
    if args.json:
        print(json.dumps(results, indent=2, default=str))
    else:
        for an in results:
            v = an["verdict"]
            print(f"{v['kind']:12s} {an['problem']}  {v['evidence']['summary']}")
            for p in an["points"]:
                pt = p["point"]
                print(f"    max|e| = {pt['max_abs_e']:.5f}  residual = {pt['residual']:.1e}  "
                      f"attracting = {p['attracting_verified']}  {p['character']['character']}")
    return 0
