"""Reports rendered once per test run and read by several modules (tests/conftest.py's ``shared_once``).

* ``synthetic_report``: the synthetic fixture ledger rendered whole (figures and, with pdflatex, the PDFs), which
  test_report.py, test_report_browser.py and test_report_latex.py each rendered again before (their HTML and
  LaTeX do not depend on whether the PDF is built: ``render_report`` writes them before pdflatex runs). It is
  rendered in a process of its own with every figure drawn there (one drawing worker), which then lists the
  simulator's modules it imported (``synthetic_report_imports``): the check that the report simulates nothing
  rendered the same report once more in a subprocess of its own.
* ``real_report``: the real quick ledger ``out/ledger.json`` rendered whole, or ``None`` when it is missing (each
  module decides whether that skips or fails).

Both are read-only: a test that changes a file works on a copy.
"""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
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
    """``render_report(ledger, <shared folder>, RenderOptions(**options))``, once per test run.

    The figures are drawn in this process unless ``options`` say otherwise: the same bytes as a pool's
    (test_report_drawing.py), without its two spawned interpreters importing matplotlib and unpickling the
    trajectories (~3.6 CPU s) on cores the other pytest-xdist worker uses anyway."""
    from reports.drawing import DrawingOptions
    from reports.render import RenderOptions, render_report
    options.setdefault("drawing", DrawingOptions(workers=1))
    return _from_json(shared_once(name, lambda folder: _to_json(render_report(ledger, folder,
                                                                              RenderOptions(**options)))))


#: the modules a report must never import (it runs no simulation)
SIMULATOR_MODULES = ("flexflock_ref", "casadi")
#: renders argv[1] into argv[2] with every figure drawn in this process; prints the result and the simulator's
#: modules imported (the figure code's imports included: a pool's workers would import them out of sight)
_RENDER_AND_LIST_IMPORTS = f"""
import dataclasses, json, sys
from reports.drawing import DrawingOptions
from reports.render import RenderOptions, render_report
res = render_report(sys.argv[1], sys.argv[2], RenderOptions(drawing=DrawingOptions(workers=1)))
imported = sorted(m for m in sys.modules if m.startswith({SIMULATOR_MODULES!r}))
print(json.dumps({{"result": dataclasses.asdict(res), "imported": imported}}, default=str))
"""


def _render_in_a_process(ledger: Path, folder: Path) -> dict:
    proc = subprocess.run([sys.executable, "-c", _RENDER_AND_LIST_IMPORTS, str(ledger), str(folder)],
                          capture_output=True, text=True, cwd=ROOT, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"rendering {ledger} failed: {proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="session")
def _synthetic_render() -> dict:
    return shared_once("synthetic-report", lambda folder: _render_in_a_process(SYNTHETIC_LEDGER, folder))


@pytest.fixture(scope="session")
def synthetic_report(_synthetic_render):
    """The synthetic ledger's whole report (``RenderOptions()``: figures, PDFs when pdflatex is here)."""
    return _from_json(_synthetic_render["result"])


@pytest.fixture(scope="session")
def synthetic_report_imports(_synthetic_render) -> list:
    """The modules of :data:`SIMULATOR_MODULES` the process that rendered ``synthetic_report`` had imported."""
    return _synthetic_render["imported"]


@pytest.fixture(scope="session")
def real_report():
    """The real quick ledger's whole report, or None without ``out/ledger.json``."""
    if not REAL_LEDGER.exists():
        return None
    return rendered_once("real-report", REAL_LEDGER)
