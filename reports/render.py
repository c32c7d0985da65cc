"""Build the report: ledger + saved artifacts -> :class:`~reports.content.Report` -> figures -> report.html,
report.tex/.pdf (the main report, at most about 30 pages) and appendix.tex/.pdf (the per-result detail).

No simulation runs here: the paper's figures and the witness figures are drawn from the trajectories the
ledger run saved beside the ledger (:mod:`proofs_numeric.artifacts`); a missing or altered artifact is a
note in the report naming the file and how to re-create it.

Outputs are staged in a temporary directory beside ``out`` and each file is then renamed into place
(``os.replace``), so a reader never sees a half-written file; report.html is renamed last.
"""
from __future__ import annotations

import json
import os
import traceback
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from flexflock_base.atomic import new_staging_folder, remove_staging_folder
from flexflock_base.errors import InputError
from flexflock_base.settings import settings_type
from proofs_numeric.artifacts import load_trajectory

from . import figures as F
from .content import Report, build_report
from .drawing import DrawingOptions, FigureQueue
from .ledger import Ledger, load_ledger
from .paperfigs import FIG1, FIG2, fig1, fig2
from .scale import build_scale, load_bench, scale_figure
from .theory import checker_words
from .trapfigs import trap_caption, trap_figure, trap_figure_name, trap_view
from .truth import phase_data, phase_figure
from .witnessfigs import WitnessView, witness_figure


@settings_type("render")
@dataclass(frozen=True)
class RenderOptions:
    """What to build.

    Attributes
    ----------
    claim_figures : bool
        Figures of numeric detail series and of witness trajectories (from the ledger's artifacts).
    paper_figures : bool
        Fig. 1 and Fig. 2 from the trajectories the ledger run saved (the report simulates nothing).
    pdf : bool
        Run pdflatex when it is installed (main report and appendix).
    drawing : DrawingOptions
        Worker processes for the figures.
    bench : Path or None
        The benchmark table whose baseline curve the scale section draws (validated as data).
    screenshots : bool
        Also photograph the HTML in headless Chromium (``screenshot.png``, ``screenshot-phone.png``), while
        pdflatex runs: the two wait on different programs.
    """

    claim_figures: bool = True
    paper_figures: bool = True
    pdf: bool = True
    drawing: DrawingOptions = field(default_factory=DrawingOptions)
    bench: Path | None = None    #: benchmark table (bench_simulate.py --json) for the scale section's baseline
    screenshots: bool = False


@dataclass(frozen=True)
class RenderResult:
    html: Path
    tex: Path
    pdf: Path | None
    figures: tuple
    notes: tuple = field(default_factory=tuple)   #: what was left out and why
    latex_problems: tuple = ()                     #: undefined references etc. (empty when clean)
    appendix_tex: Path | None = None
    appendix_pdf: Path | None = None
    screenshots: tuple = ()                        #: the PNGs written (RenderOptions.screenshots)


def _why(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}".splitlines()[0][:300]


_NO_ARTIFACTS = ("the ledger has no saved trajectories (its 'artifacts' object is written by "
                 "`flexflock verify --json LEDGER`): {what} not drawn")


def _load(ref) -> object:
    return load_trajectory(ref.path, ref.sha256)


def _append_drawn(target: list):
    """place(): append a drawn figure to ``target`` (a builder's None -- nothing to draw -- is dropped)."""
    return lambda fig: target.append(fig) if fig is not None else None


def attach_series_figures(report: Report, queue: FigureQueue) -> None:
    """Each checker's numeric detail series, queued for its result's ``figures``."""
    for c in report.claims:
        for res in c.results:
            for k, ch in enumerate(res.checkers):
                if ch.series:
                    queue.add(F.series_figure, f"{res.anchor}-{k}-series",
                              f"{c.id} ({res.params}): {ch.checker} detail series.", ch.series,
                              place=_append_drawn(res.figures))


def _witness_context(report: Report, ref):
    """(claim section, result view, checker view) the witness artifact belongs to, or None."""
    for c in report.claims:
        if c.id != ref.claim_id:
            continue
        for res in c.results:
            if res.raw_params != ref.params:
                continue
            for ch in res.checkers:
                if ch.checker == ref.checker:
                    return c, res, ch
    return None


def attach_witness_figures(report: Report, ledger: Ledger, queue: FigureQueue) -> list[str]:
    """One figure per saved witness trajectory, queued for its claim's ``figures`` (most informative first)."""
    idx = ledger.artifacts
    if not idx.present:
        note = _NO_ARTIFACTS.format(what="witness figures")
        report.figure_notes.append(note)
        return [note]
    notes = []
    standard = {(r.claim_id, json.dumps(r.params, sort_keys=True), r.checker): r for r in idx.witnesses
                if r.role == "standard"}
    seen = set()
    for k, ref in enumerate(r for r in idx.witnesses if r.role != "standard"):
        ctx = _witness_context(report, ref)
        if ctx is None:
            notes.append(f"{ref.claim_id}: witness artifact {ref.path.name} matches no result of the ledger")
            continue
        c, res, ch = ctx
        if (c.id, ref.path) in seen:
            continue
        seen.add((c.id, ref.path))
        try:
            traj = _load(ref)
            comp = standard.get((ref.claim_id, json.dumps(ref.params, sort_keys=True), ref.checker))
            w = WitnessView(c.id, traj, ch.tolerance_values, _load(comp) if comp is not None else None)
            head = f"{c.id}, witness of the {checker_words(ch.checker)} ({res.params}): scenario {ref.scenario}."
            queue.add(witness_figure, f"{res.anchor}-w{k}", w, head, place=_append_drawn(c.figures))
        except InputError as exc:
            c.notes.append(f"witness figure not drawn: {exc.one_line()}")
            notes.append(f"{c.id}: {exc.one_line()}")
    return notes


def attach_paper_figures(report: Report, ledger: Ledger, queue: FigureQueue) -> list[str]:
    """The paper's Fig. 1 and Fig. 2 from the saved trajectories, queued for ``report.paper_figures``; the
    notes of a figure that cannot be drawn are added when the queue is drawn."""
    idx = ledger.artifacts
    if not idx.present:
        notes = [_NO_ARTIFACTS.format(what="the paper's Fig. 1 and Fig. 2")]
        report.figure_notes.extend(notes)
        return notes
    notes = []
    for name, build, roles in (("Fig. 1", fig1, tuple(FIG1.values())), ("Fig. 2", fig2, (FIG2,))):
        missing = [r for r in roles if r not in idx.figures]
        if missing:
            notes.append(f"{name} not reproduced: the ledger's artifacts have no {', '.join(missing)}")
            continue
        try:
            trajs = {r: _load(idx.figures[r]) for r in roles}
        except InputError as exc:
            notes.append(f"{name} not reproduced: {exc.one_line()}")
            continue
        queue.add(build, trajs, place=report.paper_figures.append,
                  on_error=lambda exc, name=name: _drawing_failed(report, f"{name} not reproduced", exc))
    report.figure_notes.extend(notes)
    return notes


def _drawing_failed(report: Report, what: str, exc: BaseException) -> None:
    """A drawing bug is said in the report (and in the command's notes), not a crash."""
    if os.environ.get("FLEXFLOCK_DEBUG"):
        traceback.print_exception(exc)
    report.figure_notes.append(f"{what}: {_why(exc)}")


def attach_scale(report: Report, ledger: Ledger, bench: Path | None, queue: FigureQueue) -> None:
    """The scale section (verdicts against N, run time against N) when the ledger has results at scale; its
    run-time figure is queued with the others."""
    report.scale = build_scale(ledger, {c.id: c.anchor for c in report.claims},
                               load_bench(bench) if bench is not None else None)
    if report.scale is not None:
        scale = report.scale
        queue.add(scale_figure, scale, place=lambda fig: setattr(scale, "figure", fig),
                  on_error=lambda exc: _scale_figure_failed(scale, exc))


def _scale_figure_failed(scale, exc: BaseException) -> None:
    """A drawing bug is said in the scale section, not a crash."""
    if os.environ.get("FLEXFLOCK_DEBUG"):
        traceback.print_exception(exc)
    scale.notes.append(f"run-time figure not drawn: {_why(exc)}")


def attach_phase(report: Report, ledger: Ledger, queue: FigureQueue) -> None:
    """The phase diagram of the ``thresholds`` key, queued with the other figures (nothing when absent)."""
    data = phase_data(ledger)
    if data:
        queue.add(phase_figure, data, place=lambda fig: setattr(report, "phase_figure", fig),
                  on_error=lambda exc: report.figure_notes.append(f"phase diagram not drawn: {_why(exc)}"))


def attach_trapping(report: Report, ledger: Ledger, queue: FigureQueue) -> None:
    """One picture per class of the ``trapping_classes`` key, queued in the ledger's order (from the ledger's
    numbers: no simulation); a class without a critical point is listed in the table only."""
    for k, row in enumerate(ledger.theory.get("trapping_classes") or []):
        try:
            v = trap_view(row, f"trapping_classes[{k}]", ledger.source)
        except InputError as exc:
            report.figure_notes.append(f"trapping class picture not drawn: {exc.one_line()}")
            continue
        if v is not None:
            queue.add(trap_figure, trap_figure_name(v.id), v, trap_caption(v), place=report.trapping_figures.append,
                      on_error=lambda exc, i=v.id: report.figure_notes.append(
                          f"trapping class {i}: picture not drawn: {_why(exc)}"))


def all_figures(report: Report) -> list:
    figs = [f for c in report.claims for r in c.results for f in r.figures]
    if report.phase_figure is not None:
        figs.append(report.phase_figure)
    figs += report.trapping_figures
    if report.scale is not None and report.scale.figure is not None:
        figs.append(report.scale.figure)
    figs += [f for c in report.claims for f in c.figures]
    return figs + [f for g in report.paper_figures for f in g.figures]


def render_report(ledger_path, out_dir, opts: RenderOptions = RenderOptions()) -> RenderResult:
    """Write ``out_dir``/report.html, report.tex, appendix.tex, figures/*.pdf and (with pdflatex) the PDFs."""
    from .html import render_html
    from .latex import compile_pdf, pdflatex_available, render_latex

    ledger = load_ledger(ledger_path)
    queue = FigureQueue(opts.drawing)
    arts = ledger.artifacts
    if (opts.claim_figures * len(arts.witnesses) + opts.paper_figures * len(arts.figures)) >= queue.opts.min_jobs:
        # the trajectory figures alone fill the workers: start them while the report is built (their imports
        # overlap the typesetting)
        queue.warm()
    try:
        report = build_report(ledger)
        notes = list(report.artifact_notes)
        attach_scale(report, ledger, opts.bench, queue)
        attach_phase(report, ledger, queue)
        attach_trapping(report, ledger, queue)
        if opts.claim_figures:
            attach_series_figures(report, queue)
            notes += attach_witness_figures(report, ledger, queue)
        if opts.paper_figures:
            notes += attach_paper_figures(report, ledger, queue)
        else:
            report.figure_notes.append("the paper's figures were not requested for this report (--no-paper-figures)")
        before = len(report.figure_notes)
        queue.draw()
    finally:
        queue.close()   # the workers started early, when something failed before draw()
    notes += report.figure_notes[before:]   # figures whose drawing failed
    figs = all_figures(report)
    out = Path(out_dir)
    stage = new_staging_folder(out, prefix=".report-")  # removed by an interrupt too
    docs = ("report", "appendix")
    try:
        (stage / "figures").mkdir()
        for f in figs:
            (stage / "figures" / f"{f.name}.pdf").write_bytes(f.pdf)
        for doc in docs:
            (stage / f"{doc}.tex").write_text(render_latex(report, document=doc), encoding="utf-8")
        (stage / "report.html").write_text(render_html(report), encoding="utf-8")
        pdfs, problems, shots = {}, [], []
        want_pdf = opts.pdf and pdflatex_available()
        if opts.pdf and not want_pdf:
            notes.append("pdflatex not installed: report.pdf and appendix.pdf not built")
        # the two documents are independent pdflatex processes, and the screenshots a browser: all side by side
        with ThreadPoolExecutor(max_workers=len(docs) + 1) as pool:
            shooting = pool.submit(_screenshots, stage, notes) if opts.screenshots else None
            built = dict(zip(docs, pool.map(lambda doc: compile_pdf(stage / f"{doc}.tex"), docs))) if want_pdf else {}
            if shooting is not None:
                shots = shooting.result()
        for doc in built:
            pdfs[doc], probs = built[doc]
            problems += [f"{doc}.tex: {p}" for p in probs]
        (out / "figures").mkdir(exist_ok=True)
        for f in figs:
            os.replace(stage / "figures" / f"{f.name}.pdf", out / "figures" / f"{f.name}.pdf")
        for doc in docs:
            os.replace(stage / f"{doc}.tex", out / f"{doc}.tex")
            if doc in pdfs:
                os.replace(pdfs[doc], out / f"{doc}.pdf")
        os.replace(stage / "report.html", out / "report.html")
        for shot in shots:
            os.replace(shot, out / shot.name)
    finally:
        remove_staging_folder(stage)
    return RenderResult(out / "report.html", out / "report.tex", out / "report.pdf" if "report" in pdfs else None,
                        tuple(f.name for f in figs), tuple(notes), tuple(problems), out / "appendix.tex",
                        out / "appendix.pdf" if "appendix" in pdfs else None, tuple(out / p.name for p in shots))


def _screenshots(stage: Path, notes: list) -> list[Path]:
    """The screenshots of ``stage``/report.html, written in ``stage`` (moved into place with the rest)."""
    from .browser import chromium_path, screenshots  # Playwright is needed only for this option
    if chromium_path() is None:  # the report itself is complete; only its photographs need a browser
        notes.append("chromium is not installed: no screenshots (apt-get install chromium)")
        return []
    return screenshots(stage / "report.html", stage)
