"""The ``flexflock`` command: a dispatch table of subcommands, each living in its own module.

Every subcommand module exposes ``add_arguments(parser)`` and ``run(args) -> int``. Errors of kind
:class:`analysis.errors.InputError` become one line on stderr and exit code 2, never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

from analysis.errors import FlexflockError, InputError, InvalidArgument

#: subcommand -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "derive": ("analysis.cli", "print the derived expressions and the printed-equation checks"),
    "simulate": ("flexflock_ref.cli_simulate", "simulate a scenario (TOML file or built-in name)"),
    "scenarios": ("flexflock_ref.cli_scenarios", "list the built-in scenarios"),
    "verify": ("proofs_numeric.cli_verify", "run the claims ledger and print the verdicts"),
    "feasibility": ("proofs_numeric.cli_feasibility", "smallest lambda for which e = 0 is reachable"),
    "stationary": ("proofs_numeric.cli_stationary", "search for spurious equilibria (invariance-set argument)"),
    "falsify": ("proofs_numeric.cli_falsify", "falsification campaigns against the claims"),
    "check": ("flexflock_ref.cli_check", "check another implementation's trace against the reference"),
    "eval": ("flexflock_ref.cli_eval", "point oracle: every quantity at one state, as JSON"),
    "golden": ("flexflock_ref.cli_golden", "write the golden-vector suite"),
    "codegen": ("flexflock_ref.cli_codegen", "emit C sources of the controller and closed loop"),
    "report": ("reports.cli", "build the HTML and LaTeX reports from a ledger"),
}


def _available():
    out = {}
    for name, (mod, helptext) in COMMANDS.items():
        try:
            spec = importlib.util.find_spec(mod)
        except ModuleNotFoundError:
            spec = None
        if spec is not None:
            out[name] = (mod, helptext)
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="flexflock", description="flexflock: computed verdicts on every claim of "
                                     "Li & Jayawardhana, Flexible Distributed Flocking Control (see README.md)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (mod, helptext) in _available().items():
        p = sub.add_parser(name, help=helptext, description=helptext)
        p.set_defaults(_module=mod)
        importlib.import_module(mod).add_arguments(p)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        return int(importlib.import_module(args._module).run(args) or 0)
    except InputError as exc:
        print(f"flexflock {args.command}: {exc.one_line()}", file=sys.stderr)
        return 2
    except InvalidArgument as exc:
        print(f"flexflock {args.command}: {exc}", file=sys.stderr)
        return 2
    except FlexflockError as exc:
        print(f"flexflock {args.command}: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `flexflock ... | head`: the reader went away; not an error of ours
        import os
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
