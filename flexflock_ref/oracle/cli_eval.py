"""``flexflock eval --scenario SCENARIO --state STATE.json [-o OUT.json]``: the point oracle.

Prints (or writes) every agent's v, omega, xdot, ydot, thetadot and every edge's mu, s, D*, e, d-dot,
with V and dV/dt (closed form, and CasADi AD as a cross-check), as JSON (format in docs/oracle.md).
"""
from __future__ import annotations

import json

from flexflock_base.atomic import write_text
from flexflock_base.errors import InputError

from .pointoracle import PointOracle, load_view, read_state, values_to_json


def add_arguments(parser) -> None:
    parser.add_argument("--scenario", required=True, help="built-in scenario name or scenario TOML file")
    parser.add_argument("--state", required=True, help="STATE.json (x, y, theta; optional edges and d)")
    parser.add_argument("-o", "--output", help="write the JSON here instead of stdout")


def run(args) -> int:
    view = load_view(args.scenario)
    state = read_state(args.state)
    if state.n != view.n:
        raise InputError(f"state has {state.n} agents, scenario {view.name!r} has {view.n}", source=args.state,
                         field="x")
    pv = PointOracle(view).evaluate(state)
    text = json.dumps(values_to_json(view, state, pv), indent=2, sort_keys=True, allow_nan=False) + "\n"
    if args.output:
        write_text(args.output, text)
    else:
        print(text, end="")
    return 0
