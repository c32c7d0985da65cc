"""``flexflock check TRACE --scenario SCENARIO [--json REPORT] [--rtol R --atol A]``.

Exit codes: 0 the trace matches the reference, 1 it diverges (the first divergence and a diagnosis
are printed), 2 the trace or scenario is malformed (one line naming file and row / column).
"""
from __future__ import annotations

from flexflock_base.atomic import write_json

from .checker import CheckTolerances, check
from .pointoracle import load_view
from .trace import read_trace

_DEFAULT = CheckTolerances()


def add_arguments(parser) -> None:
    parser.add_argument("trace", help="trace file: wide CSV (t, x_i, y_i, theta_i[, d_i_j]) or NPZ")
    parser.add_argument("--scenario", required=True, help="built-in scenario name or scenario TOML file")
    parser.add_argument("--json", metavar="REPORT", help="also write the report as JSON")
    parser.add_argument("--rtol", type=float, default=_DEFAULT.rtol,
                        help=f"relative tolerance of the comparison (default {_DEFAULT.rtol:g})")
    parser.add_argument("--atol", type=float, default=_DEFAULT.atol,
                        help=f"absolute tolerance, in units of the scenario's scales (default {_DEFAULT.atol:g})")


def run(args) -> int:
    from flexflock_base.errors import InputError
    for name in ("rtol", "atol"):
        v = getattr(args, name)
        if not (v >= 0 and v < 1):  # also rejects nan
            raise InputError(f"must be in [0, 1), got {v!r}", source="<command line>", field=f"--{name}")
    view = load_view(args.scenario)
    trace = read_trace(args.trace, view.n, view.pairs, nan_d_allowed=view.graph_kind == "radius")
    if trace.t[0] < 0:  # the reference starts at t = 0
        raise InputError(f"first time {float(trace.t[0])!r} is before the scenario's start t = 0", source=args.trace,
                         field="sample 0, column t")
    tol = CheckTolerances(rtol=args.rtol, atol=args.atol)
    report = check(view, trace, tol)
    print("\n".join(report.lines()))
    if args.json:
        write_json(args.json, report.to_json())
    return 0 if report.matches else 1
