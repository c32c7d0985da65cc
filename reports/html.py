"""HTML rendering of a :class:`reports.content.Report`: one self-contained file.

No network access of any kind: CSS inline, figures inline SVG, mathematics as MathML; a
Content-Security-Policy forbids every fetch (``default-src 'none'``). Claim text is HTML-escaped by
jinja2's autoescaping; only our own MathML and SVG are inserted raw.
"""
from __future__ import annotations

from importlib import resources

import jinja2

from .content import PROPOSAL_NAMES, Report, fmt_value
from .notation import refs_html, symbols_html


def _env() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.PackageLoader("reports", "templates"),
                              autoescape=True, undefined=jinja2.StrictUndefined,
                              trim_blocks=False, lstrip_blocks=False)


def render_html(report: Report) -> str:
    css = resources.files("reports").joinpath("templates/report.css").read_text(encoding="utf-8")
    return _env().get_template("report.html.j2").render(r=report, css=css, fmt=fmt_value,
                                                         proposal_names=PROPOSAL_NAMES, sym=symbols_html,
                                                         ref=refs_html)
