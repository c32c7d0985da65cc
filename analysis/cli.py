"""``flexflock derive``: the derived expressions and the printed-equation checks."""
from __future__ import annotations

import json
import sys

import sympy as sp

from flexflock_base.atomic import write_text
from flexflock_base.commandline import add_json, json_target
from flexflock_base.errors import InputError

from .checks import bound_checks, equation_verdicts
from .model import build_model
from .potential import POTENTIALS


def add_arguments(p) -> None:
    p.add_argument("--field", default="cubic", help='quadratic | cubic | "EXPR" in x and y')
    p.add_argument("--potential", default="quadratic", choices=list(POTENTIALS))  # every registered potential
    p.add_argument("--policy", default="asp", choices=["asp", "fixed"])
    p.add_argument("--format", default="text", choices=["text", "latex", "json"])
    add_json(p, "the --format json output")
    p.add_argument("--no-cache", action="store_true", help="recompute the checks (results are cached by content hash)")


def _latex_exprs(model) -> dict[str, str]:
    ed, ag = model.edge, model.agent
    gx, gy = model.field.grad
    named = {"J": model.field.J, "X_x": gx, "X_y": gy, "mu_ij": ed.mu, "s_ij": ed.s, "D^*_ij": ed.Dstar,
             "e_ij": ed.e, r"\dot d_ij": ed.ddot, "p_ij": ed.p, "K_ij": model.simplified["K_ij = ds/dd"], "H_ij": ed.H,
             "v_i": ag.v, r"\omega_i": ag.omega, "E_i": ag.E}
    return {k: sp.latex(v) for k, v in named.items()}


def _json_target(args):
    """--json [PATH] is --format json sent to PATH (checked before the derivation) or to stdout."""
    if args.json is None:
        return None
    if args.format not in ("text", "json"):
        raise InputError(f"--json gives JSON; it cannot be combined with --format {args.format}",
                         source="command line", field="--json")
    return json_target(args.json)


def _progress():
    """A one-line progress counter on a terminal (stderr), nothing otherwise."""
    if not sys.stderr.isatty():
        return None, lambda: None

    def step(done, total, label, pot):
        print(f"\r  checking printed equations: {done}/{total}  {label} [{pot}]\033[K", end="", file=sys.stderr,
              flush=True)

    return step, lambda: print("\r\033[K", end="", file=sys.stderr, flush=True)


def run(args) -> int:
    target = _json_target(args)
    if target is not None:
        args.format = "json"
    try:
        model = build_model(args.field, args.policy, args.potential)
    except InputError as exc:  # the expression came from the command line: name the flag
        raise InputError(exc.problem, source="command line", field="--field") from None
    if args.format != "json":  # the derivations first, at once; the checks follow
        exprs = _latex_exprs(model) if args.format == "latex" else model.describe()
        print(f"model {model.name}  (key {model.key})")
        for k, v in exprs.items():
            print(f"  {k:14s} = {v}")
        sys.stdout.flush()
    step, finish = _progress()
    # equations checked only under Theorem 1's quadratic potential are shown whatever --potential says
    eqs = equation_verdicts(use_cache=not args.no_cache, progress=step, potential=args.potential)
    finish()
    bounds = bound_checks(use_cache=not args.no_cache)
    if args.format == "json":
        out = {"model": model.name, "model_key": model.key, "expressions": model.describe(),
               "latex": _latex_exprs(model), "equations": [v.to_dict() for v in eqs],
               "bounds": [b.to_dict() for b in bounds],
               "edge_counting": "V = sum_i P_i: every undirected edge counted twice; paper sums over (i,j) in E "
                                "read as ordered pairs (convention 'ordered'), 'unordered' also reported"}
        text = json.dumps(out, indent=2, default=str) + "\n"
        if target is None or target == "-":
            sys.stdout.write(text)
        else:
            write_text(target, text)
        return 0
    print("\nprinted-equation checks (generic field; by structure on a generic edge = any graph, else on the "
          "instances path P3, triangle K3)")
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
