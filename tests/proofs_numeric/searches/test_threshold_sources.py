"""The full profile's thresholds: Theorem 2's case list, a saved run merged with its provenance, a stale one
refused (:mod:`proofs_numeric.searches.threshold_sources`, :mod:`.threshold_provenance`). Cheap: nothing is
simulated (the runner is a planted one)."""
import json
from typing import ClassVar

import pytest

from flexflock_base.errors import InvalidArgument
from proofs_numeric.core.profiles import PROFILES
from proofs_numeric.searches.section import THRESHOLD_PROFILES
from proofs_numeric.searches.switching_section import SWITCHING_PROFILES
from proofs_numeric.searches.threshold_provenance import (
    assess_saved_run,
    imported_sources,
    thresholds_code_hash,
)
from proofs_numeric.searches.threshold_run import plan_thresholds
from proofs_numeric.searches.threshold_sources import sourced_thresholds

FULL = THRESHOLD_PROFILES["full"]


def test_theorem2_full_case_list():
    tasks = plan_thresholds(PROFILES["full"], FULL, theorems=(2,))
    assert [(t.theorem, t.n, t.field) for t in tasks] == [(2, 4, "quadratic"), (2, 5, "quadratic"), (2, 6, "quadratic"),
        (2, 7, "quadratic")]
    sw = FULL.switching
    assert sw is SWITCHING_PROFILES["full"] and sw.rule.rel_width == 0.005
    # the full profile classifies undecided switching runs (switching_end_states); the quick one does not
    assert sw.rule.undecided is not None and SWITCHING_PROFILES["quick"].rule_of(4).undecided is None
    assert sw.screening_horizon(PROFILES["full"]).t_end == FULL.screening_horizon(PROFILES["full"]).t_end == 60.0
    both = plan_thresholds(PROFILES["full"], FULL, theorems=(1, 2))
    assert len(both) == len(FULL.cases) + 4 and [t.theorem for t in both][-4:] == [2, 2, 2, 2]
    with pytest.raises(InvalidArgument):
        plan_thresholds(PROFILES["full"], FULL, theorems=(3,))


def test_code_hash_covers_the_run_code():
    names = {p.name for p in imported_sources()}
    assert {"threshold_run.py", "switching_section.py", "switching_batch.py", "thresholds.py", "simulate.py"} <= names
    assert "report.py" not in names and "ledger.py" not in names  # the ledger and the reports do not run it


def _entry(claim, n, field="quadratic", lo=0.3, hi=0.31):
    return {"claim": claim, "graph": "g", "n": n, "field": field, "potential": "p", "lambda_c_lo": lo,
            "lambda_c_hi": hi, "status": "bracketed", "simulations": 10}


def _planted_run(calls):
    def run(tasks, **_kw):
        calls.append([(t.theorem, t.n, t.field) for t in tasks])
        return [_entry("computed", t.n, t.field) for t in tasks]
    return run


def _saved(tmp_path, name, entries, **over):
    obj = {"profile": "full", "settings": json.loads(json.dumps(FULL.to_dict(), default=str)),
           "code_hash": thresholds_code_hash(), "commit": "abc1234", "finished": len(entries), "cases": 3,
           "thresholds": entries, **over}
    path = tmp_path / name
    path.write_text(json.dumps(obj))
    return path


def test_saved_run_merged_with_its_provenance(tmp_path):
    saved = _saved(tmp_path, "thresholds_full_thm2.json",
                   [_entry("repair_thm2_rational_feasible", 4), _entry("repair_thm2_rational_feasible", 5)])
    calls = []
    got = sourced_thresholds(PROFILES["full"], FULL, theorems=(2,), files=[saved], run=_planted_run(calls))
    assert calls == [[(2, 6, "quadratic"), (2, 7, "quadratic")]]                       # only the case the saved run lacks is run
    assert [e["n"] for e in got.entries] == [4, 5, 6, 7]
    prov = [e["provenance"] for e in got.entries]
    assert prov[0]["source"] == "saved run" and prov[0]["commit"] == "abc1234"
    assert prov[0]["code_hash"] == thresholds_code_hash() and prov[0]["path"].endswith("thresholds_full_thm2.json")
    assert prov[2]["source"] == "computed in this run"
    (src,) = got.sources
    assert src["status"] == "current" and len(src["used_cases"]) == 2


@pytest.mark.parametrize(("over", "status"), [({"code_hash": "0" * 16}, "stale"), ({"code_hash": None}, "unknown"),
                                              ({"profile": "quick"}, "stale"), ({"settings": {}}, "stale")])
def test_stale_saved_run_is_refused_and_labelled(tmp_path, over, status):
    saved = _saved(tmp_path, "thresholds_full_x.json", [_entry("repair_thm2_rational_feasible", 4, lo=9.0)], **over)
    calls = []
    got = sourced_thresholds(PROFILES["full"], FULL, theorems=(2,), files=[saved], run=_planted_run(calls))
    assert calls == [[(2, 4, "quadratic"), (2, 5, "quadratic"), (2, 6, "quadratic"),
        (2, 7, "quadratic")]]  # all recomputed
    assert all(e["lambda_c_lo"] != 9.0 and e["provenance"]["source"] == "computed in this run" for e in got.entries)
    (src,) = got.sources
    assert src["status"] == status and src["used_cases"] == [] and src["reason"]
    off = sourced_thresholds(PROFILES["full"], FULL, theorems=(2,), files=[saved], compute=False,
                             run=_planted_run(calls))
    assert off.entries == [] and off.sources[-1]["status"] == "missing"   # never the stale numbers


def test_assess_names_the_difference():
    obj = {"profile": "full", "code_hash": "f" * 16, "settings": {}, "finished": 1, "cases": 3}
    s = assess_saved_run(obj, path="x.json", profile="full", settings={})
    assert not s.current and "code hash" in s.reason and s.provenance()["expected_code_hash"] == thresholds_code_hash()


def test_report_states_where_each_threshold_came_from():
    from reports.truth import phase_data, thresholds

    class L:
        theory: ClassVar[dict] = {"thresholds": [
            {**_entry("repair_thm1_feasible", 4), "lambda_star": 0.17,
             "provenance": {"source": "saved run", "path": "docs/results/a.json", "commit": "abc", "code_hash": "h"}},
            {**_entry("repair_thm2_rational_feasible", 4), "lambda_star": 0.17,
             "provenance": {"source": "computed in this run"}}]}
    rows = thresholds(L)
    assert rows[0].evidence.startswith("from the saved run docs/results/a.json (commit abc")
    assert rows[1].evidence.startswith("computed in this run; ")
    labels = [lab for lab, *_ in phase_data(L)]
    assert sum(lab.startswith("lambda* ") for lab in labels) == 1      # one lambda*(N), the same for both
    assert any("Theorem 1" in lab for lab in labels) and any("Theorem 2" in lab for lab in labels)


def test_full_ledger_takes_its_thresholds_from_the_sources(monkeypatch):
    """The ledger's full-profile section goes through sourced_thresholds (no in-process bisection) and keeps its
    sources; the quick one does not."""
    from proofs_numeric import ledger
    from proofs_numeric.checkers import RunContext
    from proofs_numeric.searches import section, threshold_sources

    got = threshold_sources.ThresholdSources([{"n": 4, "provenance": {"source": "saved run"}}],
                                             [{"source": "docs/results/x.json", "status": "current"}])
    monkeypatch.setattr(threshold_sources, "sourced_thresholds", lambda *a, **k: got)
    monkeypatch.setattr(section, "threshold_section", lambda *a: [{"n": 99}])
    sources: list = []
    assert ledger._thresholds(RunContext.named("full"), sources) == got.entries and sources == got.sources
    sources = []
    assert ledger._thresholds(RunContext.named("quick"), sources) == [{"n": 99}] and sources == []


def test_full_only_cases_name_the_command_that_runs_them():
    from proofs_numeric.searches.section import full_only_cases
    rows = full_only_cases(THRESHOLD_PROFILES["quick"])
    assert {r["command"].endswith("--theorem 2") for r in rows
            if r["claim"] == "repair_thm2_rational_feasible"} == {True}
    assert all("--theorem" not in r["command"] for r in rows if r["claim"] == "repair_thm1_feasible")
