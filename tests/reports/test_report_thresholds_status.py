"""The thresholds table says when a bracket is inconclusive, and the phase diagram skips an infinite end."""
from __future__ import annotations

import json
import math

from reports.ledger import parse_ledger
from reports.truth import phase_data, thresholds
from tests.paths import SYNTHETIC_LEDGER as DATA

ROW = {"claim": "repair_thm1_feasible", "graph": "complete", "n": 5, "field": "quadratic", "potential": "quadratic",
       "lambda_star": 0.2406, "lambda_c_lo": 0.2909, "lambda_c_hi": 0.3233, "simulations": 1364, "failure_bound": 0.03,
       "confidence": 0.95, "sampling": "uniform", "rule": "rule", "status": "inconclusive",
       "reason": "undecided lambdas between the witness and the clear end: 0.3197"}


def _ledger(rows):
    led = json.loads(DATA.read_text())
    led["thresholds"] = rows
    return parse_ledger(led, "fixture.json")


def test_an_inconclusive_bracket_is_marked():
    (row,) = thresholds(_ledger([ROW]))
    assert row.evidence.startswith("inconclusive: undecided lambdas")
    (ok,) = thresholds(_ledger([dict(ROW, status="bracketed", reason="")]))
    assert "inconclusive" not in ok.evidence


def test_an_infinite_upper_end_is_not_drawn():
    data = phase_data(_ledger([dict(ROW, lambda_c_hi=math.inf)]))
    assert not any(lab.startswith("lambda_c hi") for lab, _n, _v in data)
    assert any(lab.startswith("lambda_c lo") for lab, _n, _v in data)
