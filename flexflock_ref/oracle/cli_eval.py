"""``flexflock eval --scenario SCENARIO --state STATE.json [-o OUT.json]``: the point oracle.

Prints (or writes) every agent's v, omega, xdot, ydot, thetadot and every edge's mu, s, D*, e, d-dot,
with V and dV/dt (closed form, and CasADi AD as a cross-check), as JSON (format in docs/oracle.md).
The output location, the state file and the state's domain (finite gradients, no coinciding agents on
an edge, log-barrier edges inside mu < r) are checked before anything is evaluated.
"""
from __future__ import annotations

import json

from flexflock_base.atomic import write_text
from flexflock_base.commandline import out_file
from flexflock_base.errors import InputError


def add_arguments(parser) -> None:
    parser.add_argument("--scenario", required=True, help="built-in scenario name or scenario TOML file")
    parser.add_argument("--state", required=True, help="STATE.json (x, y, theta; optional edges and d)")
    parser.add_argument("-o", "--out", "--output", dest="output", help="write the JSON here (a .json file) instead of stdout")


def run(args) -> int:
    out = out_file("-o", args.output, suffix=".json", inputs={"--state": args.state, "--scenario": args.scenario}) \
        if args.output else None
    from .pointoracle import PointOracle, check_state_domain, load_view, read_state, values_to_json
    state = read_state(args.state)
    view = load_view(args.scenario)
    if state.n != view.n:
        raise InputError(f"state has {state.n} agents, scenario {view.name!r} has {view.n}", source=args.state,
                         field="x")
    orc = PointOracle(view)
    check_state_domain(orc, state, args.state)
    pv = orc.evaluate(state)
    text = json.dumps(values_to_json(view, state, pv), indent=2, sort_keys=True, allow_nan=False) + "\n"
    if out is not None:
        write_text(out, text)
    else:
        print(text, end="")
    return 0

