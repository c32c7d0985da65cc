"""LaTeX rendering of a :class:`reports.content.Report` and its compilation with pdflatex.

Every value a template prints is escaped (:func:`reports.texescape.tex_escape`) unless it is wrapped
in :class:`~reports.texescape.Tex` by the template's ``raw(...)`` (used only for our own anchors, figure
names and the math produced by sympy / analysis.printed).
"""
from __future__ import annotations

import datetime as _dt
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import jinja2

from flexflock_base.errors import InvalidArgument

from .content import PROPOSAL_NAMES, Report, fmt_value
from .notation import symbols_tex
from .texescape import Tex, tex_breakable, tex_escape, verbatim_block
from .text import shorten

#: lines of a pdflatex log that mean the document is wrong, not merely ugly
_BAD_LOG = re.compile(r"^(!|.*Reference `[^']*' on page \d+ undefined|.*There were undefined references"
                      r"|.*Citation `[^']*' on page \d+ undefined)", re.MULTILINE)


_RERUN = re.compile(r"^.*Rerun to get (cross-references|outlines) right.*$", re.MULTILINE)


@dataclass(frozen=True)
class LatexBuild:
    """Tolerances of the pdflatex run (named, as fields of the object that uses them)."""

    min_passes: int = 2        #: the second pass resolves the table of contents and \ref
    max_passes: int = 4        #: stop re-running even if LaTeX still asks for it (then it is reported)
    timeout_s: float = 120.0   #: per pass


def _env() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("reports", "templates"),
        block_start_string="<%", block_end_string="%>", variable_start_string="<<",
        variable_end_string=">>", comment_start_string="<#", comment_end_string="#>",
        autoescape=False, undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        # every printed value is escaped unless it is Tex; the paper's symbol names in it become math
        finalize=symbols_tex,
    )


#: the two LaTeX documents: the main report (summary, claims, figures, witnesses) and the per-result appendix
DOCUMENTS = {"report": "report.tex.j2", "appendix": "appendix.tex.j2"}


def render_latex(report: Report, *, document: str = "report", figdir: str = "figures",
                 date: str | None = None) -> str:
    date = date or _dt.date.today().isoformat()
    if document not in DOCUMENTS:
        raise InvalidArgument(f"unknown LaTeX document {document!r} (one of {', '.join(DOCUMENTS)})")
    tmpl = _env().get_template(DOCUMENTS[document])
    return tmpl.render(r=report, figdir=figdir, date=date, raw=Tex, brk=lambda s: Tex(tex_breakable(s)),
                       short=shorten, vd=_verdict,
                       verb=verbatim_block, fmt=fmt_value, proposal_names=PROPOSAL_NAMES)



#: verdict words with a colour in the preambles (\\definecolor{v...})
_COLOURED = frozenset(("PROVED", "SUPPORTED", "FALSIFIED", "INCONCLUSIVE"))


def _verdict(v) -> Tex:
    """``\\verdict{V}{V}`` for a verdict kind; any other word (e.g. a per-claim "none") as plain text."""
    v = str(v)
    return Tex(f"\\verdict{{{v}}}{{{v}}}") if v in _COLOURED else Tex(tex_escape(v))


def pdflatex_available() -> bool:
    return shutil.which("pdflatex") is not None


def compile_pdf(tex_path: Path, *, build: LatexBuild = LatexBuild()) -> tuple[Path, list[str]]:
    """Run pdflatex in ``tex_path``'s directory; return (pdf path, problem lines from the log).

    Raises
    ------
    RuntimeError
        When pdflatex fails (exit status non-zero or no PDF), with the first error lines of the log.
    """
    tex_path = Path(tex_path)
    cmd = ["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "-no-shell-escape", tex_path.name]
    for k in range(build.max_passes):
        proc = subprocess.run(cmd, cwd=tex_path.parent, capture_output=True, text=True, errors="replace", check=False,
                              timeout=build.timeout_s, stdin=subprocess.DEVNULL)
        log = tex_path.with_suffix(".log").read_text(errors="replace") if tex_path.with_suffix(".log").exists() else ""
        if proc.returncode != 0:
            errors = re.findall(r"^!.*$|^l\.\d+.*$", log, re.MULTILINE)[:6]  # the error and its line, first
            raise RuntimeError(f"pdflatex failed on {tex_path}: " + " | ".join(errors or [proc.stdout[-500:]]))
        if k + 1 >= build.min_passes and not _RERUN.search(log):
            break
    pdf = tex_path.with_suffix(".pdf")
    if not pdf.exists():
        raise RuntimeError(f"pdflatex produced no PDF for {tex_path}")
    problems = [m.group(0) for m in _BAD_LOG.finditer(log)] + [m.group(0) for m in _RERUN.finditer(log)]
    return pdf, problems
