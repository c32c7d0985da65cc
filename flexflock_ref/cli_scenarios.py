"""``flexflock scenarios``: list the built-in scenarios (``--toml NAME`` prints one)."""
from __future__ import annotations

from .scenario import BUILTIN_SCENARIOS, load_scenario, scenario_to_toml


def add_arguments(parser) -> None:
    parser.add_argument("--toml", metavar="NAME", help="print the resolved TOML of one scenario")


def run(args) -> int:
    if args.toml:
        print(scenario_to_toml(load_scenario(args.toml)), end="")
        return 0
    for name in BUILTIN_SCENARIOS:
        sc = load_scenario(name)
        print(f"{name:32s} N={sc.n} {sc.graph:8s} {sc.field}/{sc.policy}/{sc.potential}  {sc.description}")
    return 0
