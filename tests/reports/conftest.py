"""Reports rendered once per test run and read by several modules (tests/conftest.py's ``shared_once``).

* ``synthetic_report``: the synthetic fixture ledger rendered whole (figures and, with pdflatex, the PDFs), which
  test_report.py, test_report_browser.py and test_report_latex.py each rendered again before (their HTML and
  LaTeX do not depend on whether the PDF is built: ``render_report`` writes them before pdflatex runs).
* ``real_report``: the real quick ledger ``out/ledger.json`` rendered whole, or ``None`` when it is missing (each
  module decides whether that skips or fails).

Both are read-only: a test that changes a file works on a copy.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from tests.conftest import shared_once
from tests.paths import ROOT, SYNTHETIC_LEDGER

REAL_LEDGER = ROOT / "out" / "ledger.json"
_PATHS = ("html", "tex", "pdf", "appendix_tex", "appendix_pdf")


def _to_json(res) -> dict:
    d = dataclasses.asdict(res)
    return {k: (str(v) if isinstance(v, Path) else [str(x) for x in v] if isinstance(v, tuple) else v)
            for k, v in d.items()}


def _from_json(d: dict):
    from reports.render import RenderResult
    kw = {k: (Path(v) if k in _PATHS and v is not None else v) for k, v in d.items()}
    kw["screenshots"] = tuple(Path(p) for p in kw["screenshots"])
    return RenderResult(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in kw.items()})


def rendered_once(name: str, ledger: Path, **options):
    """``render_report(ledger, <shared folder>, RenderOptions(**options))``, once per test run."""
    from reports.render import RenderOptions, render_report
    return _from_json(shared_once(name, lambda folder: _to_json(render_report(ledger, folder,
                                                                              RenderOptions(**options)))))


@pytest.fixture(scope="session")
def synthetic_report():
    """The synthetic ledger's whole report (``RenderOptions()``: figures, PDFs when pdflatex is here)."""
    return rendered_once("synthetic-report", SYNTHETIC_LEDGER)


@pytest.fixture(scope="session")
def real_report():
    """The real quick ledger's whole report, or None without ``out/ledger.json``."""
    if not REAL_LEDGER.exists():
        return None
    return rendered_once("real-report", REAL_LEDGER)
