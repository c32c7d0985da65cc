"""``flexflock report LEDGER.json --out DIR``: the HTML and LaTeX/PDF reports from a claims ledger."""
from __future__ import annotations

import sys
from pathlib import Path

from .render import RenderOptions, render_report


def add_arguments(parser) -> None:
    parser.add_argument("ledger", help="ledger JSON written by `flexflock verify --json`")
    parser.add_argument("--out", default="out/report", help="output directory (default: out/report)")
    parser.add_argument("--no-pdf", action="store_true", help="write report.tex but do not run pdflatex")
    parser.add_argument("--no-paper-figures", action="store_true",
                        help="skip the simulations that reproduce the paper's Fig. 1 and Fig. 2")
    parser.add_argument("--no-claim-figures", action="store_true",
                        help="skip figures of detail series and witness scenarios")
    parser.add_argument("--cache", default=str(Path(".flexflock_cache") / "report"),
                        help="simulation cache directory (content-hashed)")


def run(args) -> int:
    opts = RenderOptions(claim_figures=not args.no_claim_figures, paper_figures=not args.no_paper_figures,
                         pdf=not args.no_pdf, cache_dir=Path(args.cache))
    res = render_report(args.ledger, args.out, opts)
    for note in res.notes:
        print(f"note: {note}", file=sys.stderr)
    for p in res.latex_problems:
        print(f"latex: {p}", file=sys.stderr)
    print(res.html)
    print(res.tex)
    if res.pdf:
        print(res.pdf)
    return 1 if res.latex_problems else 0
