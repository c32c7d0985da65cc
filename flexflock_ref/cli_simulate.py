"""``flexflock simulate SCENARIO -o OUT.npz [--csv OUT.csv]``: run a scenario, write NPZ + JSON (+ CSV)."""
from __future__ import annotations

import shlex
import sys
from pathlib import Path

from .output import write_csv, write_json_meta, write_npz
from .scenario import load_scenario
from .simulate import simulate


def add_arguments(parser) -> None:
    parser.add_argument("scenario", help="built-in scenario name (see `flexflock scenarios`) or a TOML file")
    parser.add_argument("-o", "--output", required=True, help="output NPZ path; metadata goes to the same stem .json")
    parser.add_argument("--csv", help="also write the wide CSV (t, x_i, y_i, theta_i) for the trace checker")
    parser.add_argument("--t-end", type=float, help="override run.t_end")
    parser.add_argument("--samples", type=int, help="override run.samples")
    parser.add_argument("--rtol", type=float, help="override run.rtol")
    parser.add_argument("--atol", type=float, help="override run.atol")
    parser.add_argument("--no-progress", action="store_true", help="never show a progress bar")


def run(args) -> int:
    sc = load_scenario(args.scenario)
    over = {k: v for k, v in (("t_end", args.t_end), ("samples", args.samples)) if v is not None}
    if over:
        sc = sc.with_overrides(**over)
    traj = simulate(sc, rtol=args.rtol, atol=args.atol, progress=not args.no_progress)
    out = Path(args.output)
    write_npz(out, traj)
    if args.csv:
        write_csv(args.csv, traj)
    rerun = "flexflock " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:] else None
    write_json_meta(out.with_suffix(".json"), traj, rerun=rerun)
    print(f"{sc.name}: status {traj.status} ({traj.message}); {len(traj.t)} samples, {len(traj.events)} events; "
          f"final V = {traj.V[-1]:.6g}, E = {traj.E[-1]:.6g}, E_asp = {traj.E_asp[-1]:.6g} -> {out}")
    return 0 if traj.status != "failed" else 1
