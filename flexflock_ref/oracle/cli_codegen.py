"""``flexflock codegen --c DIR [--scenario SCENARIO]``: C sources of the controller and closed loop."""
from __future__ import annotations

from .ccodegen import generate_c
from .pointoracle import load_view


def add_arguments(parser) -> None:
    parser.add_argument("-o", "--out", "--c", dest="c", required=True, metavar="DIR", help="output directory for the C sources")
    parser.add_argument("--scenario", default="paper_static_asp_cubic",
                        help="scenario whose model and graph are generated (default paper_static_asp_cubic)")


def run(args) -> int:
    res = generate_c(load_view(args.scenario), args.c)
    print(f"wrote {len(res.files)} files to {res.directory} (N = {res.n}, M = {len(res.edges)}; functions "
          f"{', '.join(res.functions)}); build with: make -C {res.directory}")
    return 0
