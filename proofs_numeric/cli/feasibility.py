"""``flexflock feasibility``: multi-start upper bound on the smallest lambda admitting e = 0."""
from __future__ import annotations

from flexflock_base.commandline import SRC, STDOUT, add_json, emit_json, integer, json_target
from flexflock_base.errors import InputError
from flexflock_base.limits import LIMITS
from proofs_numeric.cli.args import field_expr, search_agents, seed, toml_rule
from proofs_numeric.equilibria.feasibility import (
    REFERENCES,
    FeasibilityDriftOptions,
    FeasibilityOptions,
    drift_simulation,
    min_lambda,
    reference_lambda,
)


def _edges(text: str, n: int):
    """``"0-1,1-2"`` -> ((0, 1), (1, 2)); integers only, never evaluated (the rules of ``graph.edges``)."""
    out, seen = [], set()
    items = [item.strip() for item in text.split(",")]
    if not any(items):
        raise InputError("empty edge list (expected e.g. 0-1,1-2)", source=SRC, field="--edges")
    if len(items) > n * (n - 1) // 2:
        raise InputError(f"{len(items)} edges, more than the {n * (n - 1) // 2} pairs of {n} agents", source=SRC,
                         field="--edges")
    for item in items:
        a, sep, b = item.partition("-")
        a, b = a.strip(), b.strip()
        if not sep or not (a.isascii() and a.isdigit()) or not (b.isascii() and b.isdigit()) \
                or len(a) > 6 or len(b) > 6:
            raise InputError(f"bad edge {item!r} (expected i-j)", source=SRC, field="--edges")
        i, j = int(a), int(b)
        if i == j or not (0 <= i < n and 0 <= j < n):
            raise InputError(f"edge {i}-{j} invalid for {n} agents (indices 0..{n - 1}, i != j)", source=SRC,
                             field="--edges")
        pair = (min(i, j), max(i, j))
        if pair in seen:
            raise InputError(f"duplicate edge {i}-{j}", source=SRC, field="--edges")
        seen.add(pair)
        out.append((i, j))
    return out


def add_arguments(parser) -> None:
    parser.add_argument("--graph", choices=("complete", "edges"), default="complete")
    parser.add_argument("--edges", default=None, help="with --graph edges: e.g. 0-1,1-2,2-0")
    parser.add_argument("--n", type=int, default=5, help=f"agents, 2..{LIMITS.max_search_agents} (default 5)")
    parser.add_argument("--field", default="cubic", help="cubic (default), quadratic or an expression in x, y")
    parser.add_argument("--starts", type=int, default=FeasibilityOptions.n_starts,
                        help=f"multistart starts, 1..{LIMITS.max_starts} (default {FeasibilityOptions.n_starts})")
    parser.add_argument("--seed", type=int, default=FeasibilityOptions.seed)
    parser.add_argument("--d-nom", type=float, default=FeasibilityOptions.d_nom)
    parser.add_argument("--simulate", action="store_true",
                        help="also simulate the complete graph at lambda = 0.5 * ln(rho_N)/2 (N = 4..8)")
    add_json(parser, "the result")


def _check(args):
    """Every flag, before any work (the TOML rules where a flag has a scenario counterpart)."""
    search_agents("--n", args.n)
    integer("--starts", args.starts, 1, LIMITS.max_starts, why="limit max_starts")
    seed("--seed", args.seed)
    toml_rule("--d-nom", "model.d_nom", args.d_nom)
    field_expr("--field", args.field)
    if args.graph == "edges" and args.edges is None:
        raise InputError("--graph edges needs --edges (e.g. 0-1,1-2,2-0)", source=SRC, field="--edges")
    if args.graph != "edges" and args.edges is not None:
        raise InputError(f"only allowed with --graph edges (the graph is {args.graph!r})", source=SRC,
                         field="--edges")
    if args.simulate and not (args.graph == "complete" and args.n in REFERENCES and args.n >= 4):
        raise InputError(f"needs --graph complete and --n in {sorted(k for k in REFERENCES if k >= 4)}",
                         source=SRC, field="--simulate")
    edges = _edges(args.edges, args.n) if args.graph == "edges" else None
    return edges, json_target(args.json)


def run(args) -> int:
    edges, target = _check(args)
    cfg = FeasibilityOptions(n_starts=args.starts, seed=args.seed, d_nom=args.d_nom)
    res = min_lambda(args.field, args.n, edges, config=cfg)
    out = res.to_dict()
    out["note"] = "lam_best is an upper bound on lambda* (best multi-start witness), not a lower bound"
    if edges is None and args.n in REFERENCES:
        out["reference_lambda"] = reference_lambda(args.n)
        out["reference"] = REFERENCES[args.n].__dict__
    if args.simulate and edges is None and args.n in REFERENCES and args.n >= 4:
        out["drift_simulation"] = drift_simulation(args.field, args.n, args.d_nom, FeasibilityDriftOptions())
    emit_json(out, target)
    if target != STDOUT:
        print(f"field {res.field}, N = {res.n}, {len(res.edges)} edges, d_nom = {res.d_nom}")
        print(f"lambda* <= {res.lam_best:.12g}  (best of {res.n_accepted} re-checked witnesses, "
              f"{res.n_success}/{res.n_starts} IPOPT successes, seed {res.seed})")
        if "reference_lambda" in out:
            print(f"reference ln(rho_N)/2 = {out['reference_lambda']:.12g}  ({REFERENCES[args.n].optimum}; "
                  f"{REFERENCES[args.n].status})")
        for i, (x, y) in enumerate(res.positions):
            print(f"  agent {i}: x = {x:+.9f}  y = {y:+.9f}")
        if "drift_simulation" in out:
            sim = out["drift_simulation"]
            print(f"simulation at lambda = {sim['lambda']:.6f}: max|e| over horizons >= "
                  f"{sim['max_abs_e_min_over_horizons']:.4f} (rigorous bound {sim['error_lower_bound']:.4f}), "
                  f"steady d drift: {sim['steady_drift']}")
    return 0
