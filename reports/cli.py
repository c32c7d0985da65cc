"""``flexflock report LEDGER.json [-o/--out DIR]``: the HTML and LaTeX/PDF reports from a claims ledger and the
trajectories its run saved (no simulation). The ledger and the output folder are checked before anything is drawn.
``--screenshots`` also photographs the HTML in headless Chromium; ``--bench FILE`` adds the benchmark's baseline to
the scale section's run-time figure."""
from __future__ import annotations

import sys
from pathlib import Path

from flexflock_base.commandline import out_dir
from flexflock_base.inputs import load_json, read_text

from .ledger import parse_ledger
from .render import RenderOptions, render_report
from .scale import load_bench


def add_arguments(parser) -> None:
    parser.add_argument("ledger", help="ledger JSON written by `flexflock verify --json`")
    parser.add_argument("-o", "--out", default="out/report", help="output directory (default: out/report)")
    parser.add_argument("--no-pdf", action="store_true", help="write report.tex but do not run pdflatex")
    parser.add_argument("--no-paper-figures", action="store_true",
                        help="skip the paper's Fig. 1 and Fig. 2 (drawn from the ledger's saved trajectories)")
    parser.add_argument("--no-claim-figures", action="store_true",
                        help="skip figures of detail series and witness trajectories")
    parser.add_argument("--bench", default=None, metavar="FILE",
                        help="benchmark table (`make bench` writes out/bench.json): the scale section's numpy "
                             "baseline curve; without it the section shows flexflock's runs only")
    parser.add_argument("--screenshots", action="store_true",
                        help="write DIR/screenshot.png (top of the report) and DIR/screenshot-phone.png")


def check_ledger(path) -> None:
    """Read the ledger as data (UTF-8, size, JSON depth, no NaN) and check its schema, naming file and field."""
    src = str(path)
    parse_ledger(load_json(read_text(path, what="ledger JSON file"), src), src, base=Path(path).resolve().parent)


def run(args) -> int:
    out_dir("--out", args.out)  # before any work: a file there, or no write permission
    check_ledger(args.ledger)
    bench = None
    if args.bench is not None:
        load_bench(args.bench)   # validated as data before any work: malformed -> one line, exit 2
        bench = Path(args.bench)
    opts = RenderOptions(claim_figures=not args.no_claim_figures, paper_figures=not args.no_paper_figures,
                         pdf=not args.no_pdf, bench=bench, screenshots=args.screenshots)
    res = render_report(args.ledger, args.out, opts)
    for note in res.notes:
        print(f"note: {note}", file=sys.stderr)
    for p in res.latex_problems:
        print(f"latex: {p}", file=sys.stderr)
    for p in (res.html, res.tex, res.pdf, res.appendix_tex, res.appendix_pdf, *res.screenshots):
        if p:
            print(p)
    return 1 if res.latex_problems else 0
