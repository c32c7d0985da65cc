"""``flexflock check [TRACE ...] --scenario SCENARIO [--scheme S [--dt DT]] [--advise-dt TOL] [--json [REPORT]]``.

TRACE is a wide CSV, an NPZ, or a ROS 2 bag (``--topic '/robot_{i}/odom'`` or ``--topic-map FILE``; read by
:mod:`.bag`, whose trace is replayed on its logged periods under ``--scheme``).

Exit codes (docs/oracle.md): 0 the trace matches the reference (under ``--scheme``: it is the reference's
fixed-step map), 1 it diverges (the first divergence and a diagnosis are printed), 2 the trace, scenario,
an option or an output path is malformed (one line naming file or flag and the field; checked before any
work), 3 (``--scheme`` only) it is a known mistake's fixed-step map, 4 incomplete: no divergence in the
samples compared, but the reference run ended before the trace's last sample (never reported as a match).
``--advise-dt TOL`` without a trace prints step-size advice and exits 0 (1 if no tried dt meets TOL).

Many traces in one call (files, bags, folders, glob patterns: :mod:`.batch`): every trace is read and validated
first, then each is checked in turn by :func:`check_loaded` (one loaded :class:`.trace.Trace`, whatever
file format it came from); one verdict line per trace and a summary table are printed, ``--json`` gives one
record per trace, and the exit code is the worst outcome (:data:`.batch.SEVERITY`). One trace prints its
full report and its ``--json`` is that report, as before.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from flexflock_base.commandline import Range, add_json, check_ranges, emit_json, json_target, refuse
from flexflock_base.limits import LIMITS

from .report import DEFAULT_TOLERANCES, CheckOptions
from .tableaus import SCHEMES

_DEFAULT = DEFAULT_TOLERANCES


def add_arguments(parser) -> None:
    parser.add_argument("trace", nargs="*", metavar="TRACE",
                        help="trace files: wide CSV (t, x_i, y_i, theta_i[, d_i_j]) or NPZ, folders of them or glob "
                             "patterns (none with --advise-dt alone)")
    parser.add_argument("--scenario", required=True, help="built-in scenario name or scenario TOML file")
    add_json(parser, "the report (one record per trace)", metavar="REPORT")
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


#: every numeric flag of ``check`` and its range. The comparison bands are fractions of each quantity's scale
#: (a band of a whole scale accepts anything); the tightest are the simulator's (run.rtol / run.atol); times and
#: steps are bounded as run.t_end is
FLAG_RULES = {
    "--rtol": Range(LIMITS.min_rtol, 1.0, hi_closed=False),
    "--atol": Range(LIMITS.min_atol, 1.0, hi_closed=False),
    "--replay-tol": Range(LIMITS.min_rtol, 1.0, hi_closed=False),
    "--dt": Range(0.0, LIMITS.max_t_end, lo_closed=False),
    "--advise-dt": Range(0.0, 1.0, lo_closed=False),
    "--horizon": Range(0.0, LIMITS.max_t_end, lo_closed=False),
}


def _validate_flags(args) -> None:
    check_ranges(args, FLAG_RULES)
    if args.dt is not None and args.scheme is None:
        raise refuse("--dt", "needs --scheme (the step of a fixed-step scheme)")
    if args.horizon is not None and args.advise_dt is None:
        raise refuse("--horizon", "needs --advise-dt (the horizon of the step-size advice)")
    if args.logged_periods and args.scheme is None:
        raise refuse("--logged-periods", "needs --scheme (the replay's periods)")
    if not args.trace and args.advise_dt is None:
        raise refuse("TRACE", "a trace file is required (or --advise-dt TOL for step-size advice only)")


@dataclass(frozen=True)
class LoadedTrace:
    """One trace as read (any format), with what its reader adds to the report and how it is replayed."""

    trace: object            #: :class:`.trace.Trace`
    logged: bool = False     #: ``--scheme`` replays it on its logged periods (a bag, or ``--logged-periods``)
    source_info: object = None  #: a bag's :class:`.bag.BagTrace` (topics, types, periods), else None


def load_traces(paths, view, args, tol: CheckOptions) -> list[LoadedTrace]:
    """Every trace, read and validated (for ``--scheme`` also its step grid) before any is checked."""
    from .bag import is_bag, read_bag_source
    from .replay import step_grid
    from .trace import read_trace
    out = []
    for path in paths:
        if is_bag(path) or args.topic is not None or args.topic_map is not None:
            bag = read_bag_source(path, view.n, topic=args.topic, topic_map=args.topic_map)
            one = LoadedTrace(bag.trace, True, bag)
        else:
            trace = read_trace(path, view.n, view.pairs, nan_d_allowed=view.graph_kind == "radius")
            one = LoadedTrace(trace, bool(args.logged_periods))
        if args.scheme is not None:
            step_grid(one.trace, args.dt, tol, logged=one.logged)
        out.append(one)
    return out


def check_loaded(view, loaded: LoadedTrace, tol: CheckOptions, *, scheme: str | None = None,
                 dt: float | None = None, advice: tuple = ()):
    """The report on one loaded trace (the per-trace work of the call, whatever format the trace came from)."""
    from .checker import check
    report = check(view, loaded.trace, tol, scheme=scheme, dt=dt, logged=loaded.logged,
                   source_info=loaded.source_info)
    return replace(report, advice=advice) if advice else report


def run(args) -> int:
    from .batch import expand_traces
    _validate_flags(args)
    paths = expand_traces(args.trace)
    report_path = json_target(args.json, inputs={"TRACE": paths, "--scenario": args.scenario,
                                                 "--topic-map": args.topic_map})
    from .view import load_view  # the numeric part, after every flag and path is valid
    view = load_view(args.scenario)
    tol = CheckOptions(rtol=args.rtol, atol=args.atol, replay_tol=args.replay_tol)
    traces = load_traces(paths, view, args, tol)
    advice = ()
    if args.advise_dt is not None:
        from .advise import advise_dt
        schemes = [args.scheme] if args.scheme else sorted(SCHEMES, key=lambda s: SCHEMES[s].order)
        advice = tuple(advise_dt(view, s, args.advise_dt, args.horizon, tol) for s in schemes)
    if not traces:
        print("\n".join(f"step-size advice: {a.line()}" for a in advice))
        emit_json({"format": "flexflock-advice", "version": 1, "scenario": view.name,
                   "advice": [a.to_json() for a in advice]}, report_path)
        return 0 if all(a.dt is not None for a in advice) else 1
    reports = [check_loaded(view, tr, tol, scheme=args.scheme, dt=args.dt, advice=advice) for tr in traces]
    if len(reports) == 1:
        lines, record, code = reports[0].lines(), reports[0].to_json(), reports[0].exit_code
    else:
        from .batch import BatchResult
        batch = BatchResult(view.name, tuple(reports))
        lines, record, code = batch.lines(), batch.to_json(), batch.exit_code
    if report_path != "-":  # JSON on stdout replaces the text
        print("\n".join(lines))
    emit_json(record, report_path)
    return code
