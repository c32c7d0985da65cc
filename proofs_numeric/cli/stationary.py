"""``flexflock stationary``: search for spurious (e != 0) stationary points and test their attraction."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from analysis.potential import POTENTIALS
from flexflock_base.atomic import staged, write_json
from flexflock_base.commandline import (
    SRC,
    STDOUT,
    add_json,
    emit_json,
    integer,
    json_target,
    out_dir,
    positive,
)
from flexflock_base.errors import InputError
from flexflock_base.limits import LIMITS
from proofs_numeric.cli.args import field_expr, search_agents, seed, toml_rule
from proofs_numeric.core.profiles import profile_named
from proofs_numeric.equilibria.stationary import (
    StationaryAnalysisOptions,
    StationarySearchOptions,
    analyse_problem,
    make_problem,
    radius_edges,
    stationary_verdicts,
    verdict_from_analysis,
)


def add_arguments(parser) -> None:
    parser.add_argument("--field", default="cubic", help="cubic (default), quadratic or an expression in x, y")
    parser.add_argument("--potential", default="quadratic", choices=tuple(POTENTIALS))
    parser.add_argument("--policy", default="asp", choices=("asp", "fixed"))
    parser.add_argument("--n", type=int, nargs="+", default=[5],
                        help=f"agents, one search per value, each 2..{LIMITS.max_search_agents} (default 5)")
    parser.add_argument("--graph", choices=("complete", "radius"), default="complete")
    parser.add_argument("--radius", type=float, default=2.5, help="radius graph of seeded random positions")
    parser.add_argument("--lambda", dest="lam", type=float, default=1.0)
    parser.add_argument("--d-nom", type=float, default=2.0)
    parser.add_argument("--k-f", type=float, default=1.0)
    parser.add_argument("--r", type=float, default=10.0)
    parser.add_argument("--starts", type=int, default=StationarySearchOptions.n_starts,
                        help=f"multistart starts, 1..{LIMITS.max_starts} (default {StationarySearchOptions.n_starts})")
    parser.add_argument("--seed", type=int, default=StationarySearchOptions.seed)
    parser.add_argument("--delta", type=float, default=StationarySearchOptions.delta,
                        help=f"required max|e| as a fraction of d_nom, positive (default {StationarySearchOptions.delta:g})")
    parser.add_argument("--max-points", type=int, default=6, help=f"points analysed per problem, 1..{_MAX_POINTS}")
    parser.add_argument("--profile", choices=("quick", "full"),
                        help="run the verdict profile instead (its problems are fixed: no search flag applies)")
    parser.add_argument("-o", "--out", help="directory for one JSON file per problem (written together at the end)")
    add_json(parser, "the results")
    # what each search flag defaults to, so that --profile can refuse a search flag it would ignore
    parser.set_defaults(_search_defaults={flag: parser.get_default(dest) for flag, dest in _SEARCH_FLAGS.items()})


#: flag -> attribute of the flags that set up one search (the verdict profile fixes its own)
_SEARCH_FLAGS = {"--field": "field", "--potential": "potential", "--policy": "policy", "--n": "n", "--graph": "graph",
                 "--radius": "radius", "--lambda": "lam", "--d-nom": "d_nom", "--k-f": "k_f", "--r": "r",
                 "--starts": "starts", "--seed": "seed", "--delta": "delta", "--max-points": "max_points"}


#: most points a problem's analysis characterises (each costs a linearisation and a flow)
_MAX_POINTS = 1000
#: the flags that set a model parameter, checked by the rule of their scenario key
_MODEL_FLAGS = {"--lambda": ("lam", "model.lambda"), "--d-nom": ("d_nom", "model.d_nom"),
                "--k-f": ("k_f", "model.k_f"), "--r": ("r", "model.r"), "--radius": ("radius", "model.r")}


def _check(args):
    """Every flag, before any work; returns the checked --out directory and --json target."""
    out = out_dir("--out", args.out)
    target = json_target(args.json)
    if args.profile:
        defaults = getattr(args, "_search_defaults", {})
        ignored = [f for f, dest in _SEARCH_FLAGS.items() if f in defaults and getattr(args, dest) != defaults[f]]
        if ignored:
            raise InputError(f"the verdict profile fixes its own problems; {ignored[0]} would be ignored (drop it or "
                             "--profile)", source=SRC, field=ignored[0])
        return out, target
    for flag, (name, key) in _MODEL_FLAGS.items():
        toml_rule(flag, key, getattr(args, name))
    field_expr("--field", args.field)
    if len(args.n) > LIMITS.max_search_agents:
        raise InputError(f"{len(args.n)} values (at most {LIMITS.max_search_agents})", source=SRC, field="--n")
    for n in args.n:
        search_agents("--n", n)
    if len(set(args.n)) != len(args.n):
        raise InputError("a value listed twice", source=SRC, field="--n")
    integer("--starts", args.starts, 1, LIMITS.max_starts, why="limit max_starts")
    seed("--seed", args.seed)
    positive("--delta", args.delta)
    integer("--max-points", args.max_points, 1, _MAX_POINTS)
    for n in args.n:  # a radius graph without an edge is refused before the first search, not after it
        _radius_graph(args, n)
    return out, target


def _radius_graph(args, n: int):
    """The edges of --graph radius (seeded random positions, shape (n, 2)); None for the complete graph."""
    if args.graph != "radius":
        return None
    pos = np.random.default_rng(args.seed).uniform(-2.0, 2.0, (n, 2))
    edges = radius_edges(pos, args.radius)
    if not edges:
        raise InputError(f"the radius graph of {n} agents has no edge", source=SRC, field="--radius")
    return edges


def _file_name(an: dict, n: int) -> str:
    lab = an["problem"]
    return (f"stationary_{lab['field']}_{lab['potential']}_{lab['policy']}_{lab['graph']}_n{n}"
            f"_lam{lab['lambda']:.6g}.json").replace("/", "_")


def _write_all(out: Path, named: dict) -> None:
    """The files of one run appear together or not at all."""
    with staged(*(out / name for name in named)) as tmps:
        for tmp, obj in zip(tmps, named.values()):
            write_json(tmp, obj)


def run(args) -> int:
    out, target = _check(args)
    if args.profile:
        verdicts = [v.to_dict() for v in stationary_verdicts(profile_named(args.profile))]
        if out is not None:
            _write_all(out, {f"stationary_verdicts_{args.profile}.json": verdicts})
        emit_json(verdicts, target)
        if target != STDOUT:
            print("\n".join(f"{v['kind']:12s} {v['params']}  {v['evidence']['summary']}" for v in verdicts))
        return 0
    scfg = StationarySearchOptions(n_starts=args.starts, seed=args.seed, delta=args.delta)
    acfg = StationaryAnalysisOptions()
    results, named = [], {}
    for n in args.n:
        edges = _radius_graph(args, n)
        prob = make_problem(args.field, args.policy, args.potential, n, edges, lam=args.lam, d_nom=args.d_nom,
                            k_f=args.k_f, r=args.r, graph=args.graph)
        analysis = analyse_problem(prob, scfg, acfg, args.max_points)
        an = analysis.to_dict() | {"verdict": verdict_from_analysis(analysis, scfg).to_dict()}
        results.append(an)
        named[_file_name(an, n)] = an
    if out is not None:
        _write_all(out, named)
    emit_json(results, target)
    if target != STDOUT:
        for an in results:
            v = an["verdict"]
            print(f"{v['kind']:12s} {an['problem']}  {v['evidence']['summary']}")
            for p in an["points"]:
                pt = p["point"]
                print(f"    max|e| = {pt['max_abs_e']:.5f}  residual = {pt['residual']:.1e}  "
                      f"attracting = {p['attracting_verified']}  {p['character']['character']}")
    return 0
