"""`.ci/run` builds the real quick ledger before the suite and tells the suite it must exist, so the tests of
the real report (tests/reports/test_report_real_ledger.py) run in CI instead of skipping."""
from tests.paths import ROOT


def test_ci_runs_make_verify_then_the_suite_requiring_the_real_ledger():
    lines = [ln.strip() for ln in (ROOT / ".ci" / "run").read_text().splitlines()
             if ln.strip() and not ln.lstrip().startswith("#")]
    verify = next(k for k, ln in enumerate(lines) if "make verify" in ln)
    test = next(k for k, ln in enumerate(lines) if ln.endswith("make test"))
    assert verify < test
    assert lines[test].startswith("FLEXFLOCK_REQUIRE_REAL_LEDGER=1 ")
