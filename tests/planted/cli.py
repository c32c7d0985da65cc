"""Running ``flexflock check`` in process for the oracle tests (one helper for test_checker and test_fixedstep)."""
from __future__ import annotations

import contextlib
import io
import json

from flexflock.cli import main


def run_check(trace, scenario, tmp_path, *extra):
    """``flexflock check TRACE --scenario S --json REPORT [extra]``: (exit code, stdout, stderr, report or None).

    Fails on a traceback; the report is None when the command wrote none (a refused input)."""
    report = tmp_path / "report.json"
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["check", str(trace), "--scenario", str(scenario), "--json", str(report), *extra])
    assert "Traceback" not in err.getvalue()
    rep = json.loads(report.read_text()) if report.exists() else None
    return rc, out.getvalue(), err.getvalue(), rep
