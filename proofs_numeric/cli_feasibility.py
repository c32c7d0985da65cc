"""``flexflock feasibility``: multi-start upper bound on the smallest lambda admitting e = 0."""
from __future__ import annotations

import json
import math

from flexflock_base.errors import InputError

from .feasibility import (
    REFERENCES,
    DriftConfig,
    FeasibilityConfig,
    drift_simulation,
    min_lambda,
    reference_lambda,
)


def _edges(text: str, n: int):
    """``"0-1,1-2"`` -> ((0, 1), (1, 2)); integers only, never evaluated."""
    out = []
    for item in text.split(","):
        a, sep, b = item.strip().partition("-")
        if not sep or not a.strip().isdigit() or not b.strip().isdigit():
            raise InputError(f"bad edge {item.strip()!r} (expected i-j)", source="<command line>", field="--edges")
        i, j = int(a), int(b)
        if i == j or not (0 <= i < n and 0 <= j < n):
            raise InputError(f"edge {i}-{j} invalid for {n} agents", source="<command line>", field="--edges")
        out.append((i, j))
    return out


def add_arguments(parser) -> None:
    parser.add_argument("--graph", choices=("complete", "edges"), default="complete")
    parser.add_argument("--edges", default="", help="with --graph edges: e.g. 0-1,1-2,2-0")
    parser.add_argument("--n", type=int, default=5)
    parser.add_argument("--field", default="quadratic", help="quadratic, cubic or an expression in x, y")
    parser.add_argument("--starts", type=int, default=FeasibilityConfig.n_starts)
    parser.add_argument("--seed", type=int, default=FeasibilityConfig.seed)
    parser.add_argument("--d-nom", type=float, default=FeasibilityConfig.d_nom)
    parser.add_argument("--simulate", action="store_true",
                        help="also simulate the complete graph at lambda = 0.5 * ln(rho_N)/2 (N = 4..8)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")


def run(args) -> int:
    if args.n < 2:
        raise InputError("need at least 2 agents", source="<command line>", field="--n")
    if args.starts < 1:
        raise InputError("need at least one start", source="<command line>", field="--starts")
    if not (args.d_nom > 0 and math.isfinite(args.d_nom)):
        raise InputError("must be a positive number", source="<command line>", field="--d-nom")
    edges = _edges(args.edges, args.n) if args.graph == "edges" else None
    cfg = FeasibilityConfig(n_starts=args.starts, seed=args.seed, d_nom=args.d_nom)
    res = min_lambda(args.field, args.n, edges, config=cfg)
    out = res.to_dict()
    out["note"] = "lam_best is an upper bound on lambda* (best multi-start witness), not a lower bound"
    if edges is None and args.n in REFERENCES:
        out["reference_lambda"] = reference_lambda(args.n)
        out["reference"] = REFERENCES[args.n].__dict__
    if args.simulate and edges is None and args.n in REFERENCES and args.n >= 4:
        out["drift_simulation"] = drift_simulation(args.field, args.n, args.d_nom, DriftConfig())
    if args.json:
        print(json.dumps(out, indent=2, default=str))
    else:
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
