"""``flexflock check [TRACE] --scenario SCENARIO [--scheme S [--dt DT]] [--advise-dt TOL] [--json REPORT]``.

Exit codes: 0 the trace matches the reference (under ``--scheme``: it is the reference's fixed-step
map), 1 it diverges (the first divergence and a diagnosis are printed), 3 (``--scheme`` only) it is a
known mistake's fixed-step map, 2 the trace, scenario or an option is malformed (one line naming
file and row / column). ``--advise-dt TOL`` without a trace prints step-size advice and exits 0 (1 if no tried dt meets TOL).
"""
from __future__ import annotations

import math
from dataclasses import replace

from flexflock_base.atomic import write_json
from flexflock_base.errors import InputError

from .advise import advise_dt
from .checker import check
from .report import DEFAULT_TOLERANCES, CheckTolerances
from .schemes import SCHEMES
from .trace import read_trace
from .view import load_view

_DEFAULT = DEFAULT_TOLERANCES


def add_arguments(parser) -> None:
    parser.add_argument("trace", nargs="?", help="trace file: wide CSV (t, x_i, y_i, theta_i[, d_i_j]) or NPZ "
                                                 "(optional with --advise-dt)")
    parser.add_argument("--scenario", required=True, help="built-in scenario name or scenario TOML file")
    parser.add_argument("--json", metavar="REPORT", help="also write the report as JSON")
    parser.add_argument("--rtol", type=float, default=_DEFAULT.rtol,
                        help=f"relative tolerance of the comparison (default {_DEFAULT.rtol:g})")
    parser.add_argument("--atol", type=float, default=_DEFAULT.atol,
                        help=f"absolute tolerance, in units of the scenario's scales (default {_DEFAULT.atol:g})")
    parser.add_argument("--scheme", choices=sorted(SCHEMES),
                        help="the trace comes from a fixed-step implementation: replay it under this scheme's "
                             "discrete map (reference and known mistakes)")
    parser.add_argument("--dt", type=float, help="step of --scheme (default: the trace's uniform sample interval; "
                                                 "every interval must be a whole number of steps)")
    parser.add_argument("--replay-tol", type=float, default=_DEFAULT.replay_tol,
                        help=f"--scheme: one-step agreement, fraction of each quantity's scale "
                             f"(default {_DEFAULT.replay_tol:g})")
    parser.add_argument("--advise-dt", type=float, metavar="TOL",
                        help="print the largest dt at which --scheme (default: every scheme) stays within TOL "
                             "(fraction of each quantity's scale) of the continuous reference over the horizon")
    parser.add_argument("--horizon", type=float, help="--advise-dt: horizon (default the scenario's t_end)")


def _fraction(args, name: str, upper: float = 1.0) -> None:
    v = getattr(args, name)
    if not (v >= 0 and v < upper):  # also rejects nan
        raise InputError(f"must be in [0, {upper:g}), got {v!r}", source="<command line>",
                         field=f"--{name.replace('_', '-')}")


def _positive(args, name: str) -> None:
    v = getattr(args, name)
    if v is not None and not (v > 0 and math.isfinite(v)):
        raise InputError(f"must be a positive number, got {v!r}", source="<command line>",
                         field=f"--{name.replace('_', '-')}")


def run(args) -> int:
    for name in ("rtol", "atol", "replay_tol"):
        _fraction(args, name)
    for name in ("dt", "advise_dt", "horizon"):
        _positive(args, name)
    if args.dt is not None and args.scheme is None:
        raise InputError("needs --scheme (the step of a fixed-step scheme)", source="<command line>", field="--dt")
    if args.trace is None and args.advise_dt is None:
        raise InputError("a trace file is required (or --advise-dt TOL for step-size advice only)",
                         source="<command line>", field="TRACE")
    view = load_view(args.scenario)
    tol = CheckTolerances(rtol=args.rtol, atol=args.atol, replay_tol=args.replay_tol)
    advice = ()
    if args.advise_dt is not None:
        schemes = [args.scheme] if args.scheme else sorted(SCHEMES, key=lambda s: SCHEMES[s].order)
        advice = tuple(advise_dt(view, s, args.advise_dt, args.horizon, tol) for s in schemes)
    if args.trace is None:
        print("\n".join(f"step-size advice: {a.line()}" for a in advice))
        if args.json:
            write_json(args.json, {"format": "flexflock-advice", "version": 1, "scenario": view.name,
                                   "advice": [a.to_json() for a in advice]})
        return 0 if all(a.dt is not None for a in advice) else 1
    trace = read_trace(args.trace, view.n, view.pairs, nan_d_allowed=view.graph_kind == "radius")
    if trace.t[0] < 0:  # the reference starts at t = 0
        raise InputError(f"first time {float(trace.t[0])!r} is before the scenario's start t = 0", source=args.trace,
                         field="sample 0, column t")
    report = check(view, trace, tol, scheme=args.scheme, dt=args.dt)
    if advice:
        report = replace(report, advice=advice)
    print("\n".join(report.lines()))
    if args.json:
        write_json(args.json, report.to_json())
    return report.exit_code
