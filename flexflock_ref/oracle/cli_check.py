"""``flexflock check [TRACE] --scenario SCENARIO [--scheme S [--dt DT]] [--advise-dt TOL] [--json REPORT]``.

TRACE is a wide CSV, an NPZ, or a ROS 2 bag (``--topic '/robot_{i}/odom'`` or ``--topic-map FILE``; read by
:mod:`.bag`, whose trace is replayed on its logged periods under ``--scheme``).

Exit codes (docs/oracle.md): 0 the trace matches the reference (under ``--scheme``: it is the reference's
fixed-step map), 1 it diverges (the first divergence and a diagnosis are printed), 2 the trace, scenario,
an option or an output path is malformed (one line naming file or flag and the field; checked before any
work), 3 (``--scheme`` only) it is a known mistake's fixed-step map, 4 incomplete: no divergence in the
samples compared, but the reference run ended before the trace's last sample (never reported as a match).
``--advise-dt TOL`` without a trace prints step-size advice and exits 0 (1 if no tried dt meets TOL).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

from flexflock_base.atomic import write_json
from flexflock_base.errors import InputError
from flexflock_base.inputs import check_output
from flexflock_base.limits import LIMITS

from .advise import advise_dt
from .bag import is_bag, read_bag_source
from .checker import check
from .replay import step_grid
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
    parser.add_argument("--topic", help="TRACE is a ROS 2 bag (folder, .mcap or .db3): agent i's topic, {i} the "
                                        "0-based index, e.g. '/robot_{i}/odom'")
    parser.add_argument("--topic-map", metavar="FILE", help="TRACE is a ROS 2 bag: a TOML/JSON file with "
                                                            "topics = [one topic per agent] (and optionally t0)")
    parser.add_argument("--logged-periods", action="store_true",
                        help="--scheme: replay each sample interval as one period with dt = its length (implied "
                             "for a bag)")


@dataclass(frozen=True)
class FlagRule:
    """A numeric flag's valid range: ``lo < v`` (``lo <= v`` if ``lo_closed``) and ``v <= hi`` (``<`` if not
    ``hi_closed``); nan and inf never pass."""

    lo: float
    hi: float
    lo_closed: bool = True
    hi_closed: bool = True

    def text(self) -> str:
        return f"{'[' if self.lo_closed else '('}{self.lo:g}, {self.hi:g}{']' if self.hi_closed else ')'}"

    def ok(self, v: float) -> bool:
        return (math.isfinite(v) and (v >= self.lo if self.lo_closed else v > self.lo)
                and (v <= self.hi if self.hi_closed else v < self.hi))


#: every numeric flag of ``check`` and its range. The comparison bands are fractions of each quantity's scale
#: (a band of a whole scale accepts anything); the tightest are the simulator's (run.rtol / run.atol); times and
#: steps are bounded as run.t_end is
FLAG_RULES = {
    "--rtol": FlagRule(LIMITS.min_rtol, 1.0, hi_closed=False),
    "--atol": FlagRule(LIMITS.min_atol, 1.0, hi_closed=False),
    "--replay-tol": FlagRule(LIMITS.min_rtol, 1.0, hi_closed=False),
    "--dt": FlagRule(0.0, LIMITS.max_t_end, lo_closed=False),
    "--advise-dt": FlagRule(0.0, 1.0, lo_closed=False),
    "--horizon": FlagRule(0.0, LIMITS.max_t_end, lo_closed=False),
}


def _validate_flags(args) -> None:
    for flag, rule in FLAG_RULES.items():
        v = getattr(args, flag[2:].replace("-", "_"))
        if v is not None and not rule.ok(v):
            raise InputError(f"must lie in {rule.text()}, got {v!r}", source="command line", field=flag)
    if args.dt is not None and args.scheme is None:
        raise InputError("needs --scheme (the step of a fixed-step scheme)", source="command line", field="--dt")
    if args.horizon is not None and args.advise_dt is None:
        raise InputError("needs --advise-dt (the horizon of the step-size advice)", source="command line",
                         field="--horizon")
    if args.logged_periods and args.scheme is None:
        raise InputError("needs --scheme (the replay's periods)", source="command line", field="--logged-periods")
    if args.trace is None and args.advise_dt is None:
        raise InputError("a trace file is required (or --advise-dt TOL for step-size advice only)",
                         source="command line", field="TRACE")


def _report_path(args):
    """``--json``: a .json file in a writable folder, not one of the inputs (checked before the check runs)."""
    if not args.json:
        return None
    out = check_output(args.json, flag="--json", suffix=".json")
    for flag, other in (("TRACE", args.trace), ("--scenario", args.scenario), ("--topic-map", args.topic_map)):
        if other and Path(other).exists() and Path(other).resolve() == out.resolve():
            raise InputError(f"is the {flag} input itself; give another name", source=args.json, field="--json")
    return out


def run(args) -> int:
    _validate_flags(args)
    report_path = _report_path(args)
    view = load_view(args.scenario)
    tol = CheckTolerances(rtol=args.rtol, atol=args.atol, replay_tol=args.replay_tol)
    trace = bag = None
    if args.trace is not None:  # read and validated before any work (advice, reference run, replay)
        if is_bag(args.trace) or args.topic is not None or args.topic_map is not None:
            bag = read_bag_source(args.trace, view.n, topic=args.topic, topic_map=args.topic_map)
            trace = bag.trace
        else:
            trace = read_trace(args.trace, view.n, view.pairs, nan_d_allowed=view.graph_kind == "radius")
        if args.scheme is not None:
            step_grid(trace, args.dt, tol, logged=bag is not None or args.logged_periods)
    advice = ()
    if args.advise_dt is not None:
        schemes = [args.scheme] if args.scheme else sorted(SCHEMES, key=lambda s: SCHEMES[s].order)
        advice = tuple(advise_dt(view, s, args.advise_dt, args.horizon, tol) for s in schemes)
    if trace is None:
        print("\n".join(f"step-size advice: {a.line()}" for a in advice))
        if report_path is not None:
            write_json(report_path, {"format": "flexflock-advice", "version": 1, "scenario": view.name,
                                     "advice": [a.to_json() for a in advice]})
        return 0 if all(a.dt is not None for a in advice) else 1
    report = check(view, trace, tol, scheme=args.scheme, dt=args.dt, logged=bag is not None or args.logged_periods,
                   source_info=bag)
    if advice:
        report = replace(report, advice=advice)
    print("\n".join(report.lines()))
    if report_path is not None:
        write_json(report_path, report.to_json())
    return report.exit_code
