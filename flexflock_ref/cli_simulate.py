"""``flexflock simulate SCENARIO -o OUT.npz [--csv OUT.csv] [--bag OUT]``: run a scenario, write NPZ + JSON (+ CSV,
+ a ROS 2 bag folder, :mod:`.bagout`).

The outputs appear together or not at all (staged beside their targets, renamed at the end, the JSON
metadata last). Command-line overrides are validated by the same rules as the TOML keys they replace.
"""
from __future__ import annotations

import sys
from contextlib import nullcontext
from pathlib import Path

from flexflock_base.atomic import staged
from flexflock_base.commandline import distinct_outputs, out_file
from flexflock_base.errors import InputError
from flexflock_base.provenance import rerun_command

from .bagout import check_bag_output, staged_bag, write_bag
from .scenario import load_scenario

#: command-line flag -> the scenario field it overrides (validated as that TOML key)
OVERRIDES = {"--t-end": "t_end", "--samples": "samples", "--rtol": "rtol", "--atol": "atol"}


def add_arguments(parser) -> None:
    parser.add_argument("scenario", help="built-in scenario name (see `flexflock scenarios`) or a TOML file")
    parser.add_argument("-o", "--out", "--output", dest="output", required=True, help="output NPZ path; metadata goes to the same stem .json")
    parser.add_argument("--csv", help="also write the wide CSV (t, x_i, y_i, theta_i) for the trace checker")
    parser.add_argument("--bag", metavar="OUT", help="also write the run as a ROS 2 bag folder (MCAP): "
                                                     "nav_msgs/Odometry on /robot_{i}/odom, the graph's edges as "
                                                     "a MarkerArray on /flexflock/edges")
    parser.add_argument("--t-end", type=float, help="override run.t_end")
    parser.add_argument("--samples", type=int, help="override run.samples")
    parser.add_argument("--rtol", type=float, help="override run.rtol")
    parser.add_argument("--atol", type=float, help="override run.atol")
    parser.add_argument("--no-progress", action="store_true", help="never show a progress bar")


def _with_flags(sc, args):
    for flag, key in OVERRIDES.items():
        value = getattr(args, flag[2:].replace("-", "_"))
        if value is None:
            continue
        try:
            sc = sc.with_overrides(**{key: value})
        except InputError as exc:  # same rule as the TOML key, named as the flag
            raise InputError(exc.problem, source="command line", field=flag) from None
    return sc


def run(args) -> int:
    inputs = {"SCENARIO": args.scenario}
    out = out_file("-o", args.output, suffix=".npz", inputs=inputs)
    meta_path = out_file("-o", out.with_suffix(".json"), inputs=inputs)  # the metadata beside the NPZ: an output too
    paths = [out]
    if args.csv:
        csv = out_file("--csv", args.csv, suffix=".csv", inputs=inputs)
        paths.append(csv)
    bag = check_bag_output(args.bag) if args.bag else None
    distinct_outputs({"-o": out, "-o (its metadata JSON)": meta_path, "--csv": paths[1] if args.csv else None,
                      "--bag": bag})
    sc = _with_flags(load_scenario(args.scenario), args)
    from .output import write_csv, write_json_meta, write_npz  # the run's parts, after the input is valid
    from .simulate import simulate
    traj = simulate(sc, progress=not args.no_progress)
    failed = traj.status == "failed"
    if failed:
        traj.meta["partial"] = True  # what a failed run still writes is marked as such
    with staged(*paths, meta_path) as tmps, (staged_bag(bag) if bag else nullcontext()) as bag_tmp:
        if bag is not None:  # renamed onto --bag before the files above (their metadata JSON last)
            from .oracle.view import view_of
            write_bag(bag_tmp, traj, view_of(sc))
        write_npz(tmps[0], traj)
        if args.csv:
            write_csv(tmps[1], traj)
        write_json_meta(tmps[-1], traj, rerun=rerun_command(sys.argv[1:]) if sys.argv[1:] else None)
    line = (f"{sc.name}: status {traj.status} ({traj.message}); {len(traj.t)} samples, {len(traj.events)} events; "
            f"final V = {traj.V[-1]:.6g}, E = {traj.E[-1]:.6g}, E_asp = {traj.E_asp[-1]:.6g} -> {Path(out)}")
    if failed:
        print(f"flexflock simulate: run failed: {traj.message} (partial output written to {out})", file=sys.stderr)
        return 1
    print(line)
    return 0
