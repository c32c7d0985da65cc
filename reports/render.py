"""Build the report: ledger -> :class:`~reports.content.Report` -> figures -> report.html, report.tex, report.pdf.

Outputs are staged in a temporary directory beside ``out`` and each file is then renamed into place
(``os.replace``), so a reader never sees a half-written file; report.html is renamed last.
"""
from __future__ import annotations

import os
import shutil
import tempfile
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from .content import Report, build_report
from .ledger import load_ledger


@dataclass(frozen=True)
class RenderOptions:
    """What to build.

    Attributes
    ----------
    claim_figures : bool
        Figures of numeric detail series and of witness scenarios.
    paper_figures : bool
        Fig. 1 and Fig. 2 from the built-in scenarios (needs the simulator; cached).
    pdf : bool
        Run pdflatex when it is installed.
    cache_dir : Path
    """

    claim_figures: bool = True
    paper_figures: bool = True
    pdf: bool = True
    cache_dir: Path = Path(".flexflock_cache") / "report"


@dataclass(frozen=True)
class RenderResult:
    html: Path
    tex: Path
    pdf: Path | None
    figures: tuple
    notes: tuple = field(default_factory=tuple)   #: what was left out and why
    latex_problems: tuple = ()                     #: undefined references etc. (empty when clean)


def _why(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}".splitlines()[0][:300]


def attach_claim_figures(report: Report, opts: RenderOptions) -> list[str]:
    """Series figures and witness-scenario figures, appended to each result's ``figures``."""
    from . import figures as F
    from .paperfigs import witness_figures
    notes = []
    for c in report.claims:
        for res in c.results:
            for k, ch in enumerate(res.checkers):
                stem = f"{res.anchor}-{k}"
                if ch.series:
                    fig = F.series_figure(f"{stem}-series", f"{c.id} ({res.params}): {ch.checker} detail series.",
                                          ch.series)
                    if fig is not None:
                        res.figures.append(fig)
                if ch.scenario and res.verdict == "FALSIFIED":
                    try:
                        res.figures.extend(witness_figures(stem, ch.scenario, opts.cache_dir))
                    except Exception as exc:  # noqa: BLE001  (simulator missing or scenario rejected: a note, not a crash)
                        why = f"witness scenario not simulated ({_why(exc)})"
                        res.notes.append(why)
                        notes.append(f"{c.id} ({res.params}): {why}")
    return notes


def attach_paper_figures(report: Report, opts: RenderOptions) -> list[str]:
    from .paperfigs import fig1, fig2
    notes = []
    for name, build in (("Fig. 1", fig1), ("Fig. 2", fig2)):
        try:
            report.paper_figures.append(build(opts.cache_dir))
        except Exception as exc:  # noqa: BLE001  (simulator absent or a scenario failed: said in the report)
            if os.environ.get("FLEXFLOCK_DEBUG"):
                traceback.print_exc()
            notes.append(f"{name} not reproduced: {_why(exc)}")
    report.figure_notes.extend(notes)
    return notes


def all_figures(report: Report) -> list:
    figs = [f for c in report.claims for r in c.results for f in r.figures]
    return figs + [f for g in report.paper_figures for f in g.figures]


def render_report(ledger_path, out_dir, opts: RenderOptions = RenderOptions()) -> RenderResult:
    """Write ``out_dir``/report.html, report.tex, figures/*.pdf and (with pdflatex) report.pdf."""
    from .html import render_html
    from .latex import compile_pdf, pdflatex_available, render_latex

    report = build_report(load_ledger(ledger_path))
    notes = []
    if opts.claim_figures:
        notes += attach_claim_figures(report, opts)
    if opts.paper_figures:
        notes += attach_paper_figures(report, opts)
    else:
        report.figure_notes.append("the paper's figures were not requested for this report (--no-paper-figures)")
    figs = all_figures(report)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".report-", dir=out))
    try:
        (stage / "figures").mkdir()
        for f in figs:
            (stage / "figures" / f"{f.name}.pdf").write_bytes(f.pdf)
        (stage / "report.tex").write_text(render_latex(report), encoding="utf-8")
        (stage / "report.html").write_text(render_html(report), encoding="utf-8")
        pdf, problems = None, []
        if opts.pdf and pdflatex_available():
            pdf, problems = compile_pdf(stage / "report.tex")
        elif opts.pdf:
            notes.append("pdflatex not installed: report.pdf not built")
        (out / "figures").mkdir(exist_ok=True)
        for f in figs:
            os.replace(stage / "figures" / f"{f.name}.pdf", out / "figures" / f"{f.name}.pdf")
        os.replace(stage / "report.tex", out / "report.tex")
        if pdf is not None:
            os.replace(pdf, out / "report.pdf")
        os.replace(stage / "report.html", out / "report.html")
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return RenderResult(out / "report.html", out / "report.tex", out / "report.pdf" if pdf else None,
                        tuple(f.name for f in figs), tuple(notes), tuple(problems))
