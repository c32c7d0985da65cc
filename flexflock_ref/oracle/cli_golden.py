"""``flexflock golden --out DIR``: write the versioned golden-vector suite (see flexflock_ref.oracle.golden).

The folder is checked before any work (a folder or a new name in a writable place); the suite's files
appear all together or not at all (MANIFEST.json last).
"""
from __future__ import annotations

from flexflock_base.commandline import out_dir


def add_arguments(parser) -> None:
    parser.add_argument("-o", "--out", dest="out", required=True, metavar="DIR", help="output directory")


def run(args) -> int:
    out = out_dir("--out", args.out)
    from .golden import GOLDEN_VERSION, write_suite  # the numeric part, after the folder is valid
    files = write_suite(out)
    print(f"golden suite version {GOLDEN_VERSION}: {len(files)} files in {args.out}")
    return 0
