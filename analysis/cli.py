"""``flexflock derive``: the derived expressions and the printed-equation checks."""
from __future__ import annotations

import json
import sys

import sympy as sp

from flexflock_base.errors import InputError

from .checks import bound_checks, equation_verdicts
from .model import build_model
from .potential import POTENTIALS
from .printed import EQUATIONS


def add_arguments(p) -> None:
    p.add_argument("--field", default="cubic", help='quadratic | cubic | "EXPR" in x and y')
    p.add_argument("--potential", default="quadratic", choices=list(POTENTIALS))  # every registered potential
    p.add_argument("--policy", default="asp", choices=["asp", "fixed"])
    p.add_argument("--format", default="text", choices=["text", "latex", "json"])
    p.add_argument("--no-cache", action="store_true", help="recompute the checks (results are cached by content hash)")


def _latex_exprs(model) -> dict[str, str]:
    ed, ag = model.edge, model.agent
    gx, gy = model.field.grad
    named = {"J": model.field.J, "X_x": gx, "X_y": gy, "mu_ij": ed.mu, "s_ij": ed.s, "D^*_ij": ed.Dstar,
             "e_ij": ed.e, r"\dot d_ij": ed.ddot, "p_ij": ed.p, "K_ij": sp.simplify(ed.K), "H_ij": ed.H,
             "v_i": ag.v, r"\omega_i": ag.omega, "E_i": ag.E}
    return {k: sp.latex(v) for k, v in named.items()}


def run(args) -> int:
    try:
        model = build_model(args.field, args.policy, args.potential)
    except InputError as exc:  # the expression came from the command line: name the flag
        raise InputError(exc.problem, source="command line", field="--field") from None
    progress = (lambda lab, pot: print(f"  checked {lab} [{pot}]", file=sys.stderr)) if sys.stderr.isatty() else None
    # equations checked only under Theorem 1's quadratic potential are shown whatever --potential says
    pots = {e.label: e.potentials for e in EQUATIONS}
    eqs = [v for v in equation_verdicts(use_cache=not args.no_cache, progress=progress)
           if v.potential == args.potential or args.potential not in pots[v.label]]
    bounds = bound_checks()
    if args.format == "json":
        out = {"model": model.name, "model_key": model.key, "expressions": model.describe(),
               "latex": _latex_exprs(model), "equations": [v.to_dict() for v in eqs],
               "bounds": [b.to_dict() for b in bounds],
               "edge_counting": "V = sum_i P_i: every undirected edge counted twice; paper sums over (i,j) in E "
                                "read as ordered pairs (convention 'ordered'), 'unordered' also reported"}
        json.dump(out, sys.stdout, indent=2, default=str)
        print()
        return 0
    exprs = _latex_exprs(model) if args.format == "latex" else model.describe()
    print(f"model {model.name}  (key {model.key})")
    for k, v in exprs.items():
        print(f"  {k:14s} = {v}")
    print("\nprinted-equation checks (generic field; instances: path P3, triangle K3)")
    print(f"  {'equation':28s} {'potential':12s} {'sum over':10s} {'verdict':10s} method / first difference")
    for v in eqs:
        extra = v.method
        if v.failing:
            c = v.failing[0]
            extra = f"{c.instance}: {c.link}; ratio at witness {c.comparison.ratio_at_witness}"
        print(f"  {v.label:28s} {v.potential:12s} {v.convention:10s} {v.verdict:10s} {extra}")
    for b in bounds:
        print(f"  {b.label:28s} {'-':12s} {'n/a':10s} {b.verdict:10s} {b.method}: {b.detail}")
    return 0
