"""``flexflock codegen --c DIR [--scenario SCENARIO]``: C sources of the controller and closed loop.

The folder is checked before any work; the sources appear all together or not at all.
"""
from __future__ import annotations

from flexflock_base.commandline import out_dir


def add_arguments(parser) -> None:
    parser.add_argument("-o", "--out", "--c", dest="c", required=True, metavar="DIR", help="output directory for the C sources")
    parser.add_argument("--scenario", default="paper_static_asp_cubic",
                        help="scenario whose model and graph are generated (default paper_static_asp_cubic)")


def run(args) -> int:
    out = out_dir("--c", args.c)
    from .ccodegen import generate_c  # the numeric part, after the folder is valid
    from .view import load_view
    res = generate_c(load_view(args.scenario), out)
    print(f"wrote {len(res.files)} files to {res.directory} (N = {res.n}, M = {len(res.edges)}; functions "
          f"{', '.join(res.functions)}); build with: make -C {res.directory}")
    return 0
