"""``flexflock golden --out DIR``: write the versioned golden-vector suite (see flexflock_ref.oracle.golden)."""
from __future__ import annotations

from .golden import GOLDEN_VERSION, write_suite


def add_arguments(parser) -> None:
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")


def run(args) -> int:
    files = write_suite(args.out)
    print(f"golden suite version {GOLDEN_VERSION}: {len(files)} files in {args.out}")
    return 0
