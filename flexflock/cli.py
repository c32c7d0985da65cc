"""The ``flexflock`` command: a table of subcommands, each living in the package that owns it.

Every subcommand module exposes ``add_arguments(parser)`` and ``run(args) -> int``. Only the chosen
subcommand's module is imported (``flexflock --help`` imports none), so the command line starts fast and
the application layer is the only place that knows every package. Errors of kind
:class:`flexflock_base.errors.InputError` become one line on stderr and exit code 2, never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import os
import re
import sys

from flexflock_base.errors import FlexflockError, InputError, InvalidArgument
from flexflock_base.interrupts import handling

#: subcommand -> (module, one-line help, example shown at the end of its --help); the module belongs to the
#: layer that owns the work
COMMANDS: dict[str, tuple[str, str, str]] = {
    "derive": ("analysis.cli", "print the derived expressions and the printed-equation checks",
               "flexflock derive --field cubic --potential log_barrier --json derive.json"),
    "simulate": ("flexflock_ref.cli_simulate", "simulate a scenario (TOML file or built-in name)",
                 "flexflock simulate paper_static_asp_cubic -o out/run.npz --csv out/run.csv"),
    "scenarios": ("flexflock_ref.cli_scenarios", "list the built-in scenarios",
                  "flexflock scenarios --toml paper_static_asp_cubic"),
    "check": ("flexflock_ref.oracle.cli_check", "check another implementation's trace against the reference",
              "flexflock check trace.csv --scenario paper_static_asp_cubic --json check.json"),
    "eval": ("flexflock_ref.oracle.cli_eval", "point oracle: every quantity at one state, as JSON",
             "flexflock eval --scenario paper_static_asp_cubic --state state.json -o quantities.json"),
    "golden": ("flexflock_ref.oracle.cli_golden", "write the golden-vector suite",
               "flexflock golden --out out/golden"),
    "codegen": ("flexflock_ref.oracle.cli_codegen", "emit C sources of the controller and closed loop",
                "flexflock codegen -o out/c --scenario paper_static_asp_cubic"),
    "verify": ("proofs_numeric.cli.verify", "run the claims ledger and print the verdicts",
               "flexflock verify --profile quick --json out/ledger.json -o out"),
    "feasibility": ("proofs_numeric.cli.feasibility", "smallest lambda for which e = 0 is reachable",
                    "flexflock feasibility --n 5 --field cubic --starts 40 --json"),
    "stationary": ("proofs_numeric.cli.stationary", "search for spurious equilibria (invariance-set argument)",
                   "flexflock stationary --n 4 5 --lambda 0.5 -o out/stationary"),
    "falsify": ("proofs_numeric.cli.falsify", "falsification campaigns against the claims",
                "flexflock falsify --profile quick --serial -o out/campaign"),
    "thresholds": ("proofs_numeric.cli.thresholds", "bracket lambda_c(N) of the repaired Theorems 1 and 2 (the ledger's thresholds)",
                   "flexflock thresholds --profile full --workers 2 --json out/thresholds_full.json"),
    "replay": ("proofs_numeric.cli.replay", "re-run one witness and say whether its violation is confirmed",
               "flexflock replay out/witnesses/NAME.json --json"),
    "report": ("reports.cli", "build the HTML and LaTeX reports from a ledger",
               "flexflock report out/ledger.json -o out/report --no-pdf"),
    "cache": ("flexflock_base.cli_cache", "show or clear the per-user cache", "flexflock cache --clear ledger"),
}

DESCRIPTION = ("flexflock: computed verdicts (proved, supported, falsified, inconclusive) on every claim of "
               "Li & Jayawardhana, 'Flexible Distributed Flocking Control for Multi-agent Unicycle Systems', "
               "and a reference simulator and oracle for implementations of its controller.")


class _VersionAction(argparse.Action):
    """``--version``: the installed version, looked up only when asked (importlib.metadata is slow to import)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0,
                         help=help or "show the program's version number and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        parser.exit(message=f"flexflock {_version()}\n")


def _version() -> str:
    from importlib import metadata
    try:
        return metadata.version("flexflock")
    except metadata.PackageNotFoundError:
        return "unknown"


# argparse takes "-1e-3" for an option (its negative-number pattern has no exponent); every parser of the
# command line gets a pattern that knows scientific notation, so `--x0 -1e-3` is a value as in TOML.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$")


class _Parser(argparse.ArgumentParser):
    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):  # one line naming the flag, exit 2 (argparse would print the usage first)
        self.exit(2, _line(f"{self.prog}: {message} (see {self.prog} --help)") + "\n")


def _line(text) -> str:
    """A message as exactly one line: control characters from user text (a file name or value holding a
    newline) are shown escaped instead of breaking the line."""
    return "".join(c if c.isprintable() or c == " " else repr(c)[1:-1] for c in str(text))


def _chosen(argv) -> str | None:
    """The subcommand named in ``argv`` (its first word that is not an option), if any."""
    for a in argv:
        if not a.startswith("-"):
            return a if a in COMMANDS else None
    return None


def build_parser(argv=()) -> argparse.ArgumentParser:
    """The parser; only the subcommand chosen in ``argv`` gets its arguments (and its module imported)."""
    parser = _Parser(prog="flexflock", description=DESCRIPTION)
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    chosen = _chosen(argv)
    for name, (mod, helptext, example) in COMMANDS.items():
        p = sub.add_parser(name, help=helptext, description=helptext, epilog=f"example: {example}")
        p.set_defaults(_module=mod)
        if name == chosen:
            importlib.import_module(mod).add_arguments(p)
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    # SIGINT/SIGTERM from the first line on (the subcommand's imports included): one line, exit 130/143, nothing
    # written, no child left (flexflock_base.interrupts; only on the main thread, the previous handlers restored
    # for in-process callers)
    with handling(" ".join(w for w in ("flexflock", _chosen(argv)) if w)):
        return _main(argv)


def _main(argv: list) -> int:
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        code = int(importlib.import_module(args._module).run(args) or 0)
        sys.stdout.flush()  # a reader that went away shows here, inside the handlers below
        return code
    except BrokenPipeError:  # `flexflock ... | head`: the reader went away; not an error of ours (before OSError,
        devnull = os.open(os.devnull, os.O_WRONLY)  # its base class); later writes go nowhere
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except InputError as exc:
        print(_line(f"flexflock {args.command}: {exc.one_line()}"), file=sys.stderr)
        return 2
    except InvalidArgument as exc:
        print(_line(f"flexflock {args.command}: {exc}"), file=sys.stderr)
        return 2
    except FlexflockError as exc:
        print(_line(f"flexflock {args.command}: {exc}"), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except (PermissionError, IsADirectoryError, NotADirectoryError, FileNotFoundError) as exc:
        where = exc.filename or "output"
        print(_line(f"flexflock {args.command}: {where}: {exc.strerror or exc}"), file=sys.stderr)
        return 2
    except OSError as exc:  # disk full, I/O error: the run failed, its staged outputs were removed
        print(_line(f"flexflock {args.command}: {exc.filename or 'I/O'}: {exc.strerror or exc}"), file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
