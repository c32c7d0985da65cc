"""The combined statements "convergence for lambda >= lambda_c(N)" (issue 22 item 4): toolkit proposals whose
verdicts and bounds follow the computed brackets; the trapping classes related to each bracket."""
import copy

import pytest

from proofs_numeric.core.verdict import Kind
from proofs_numeric.model.claims import CLAIMS, PROPOSALS
from proofs_numeric.proofs.threshold_claims import THRESHOLD_CLAIMS, relate_classes, threshold_verdicts
from proofs_numeric.searches.shrink import ShrinkOptions
from proofs_numeric.searches.thresholds import failure_bound


def _entry(**kw):
    above = {"hit": False, "lam": 0.2757, "n_uniform": 96, "n_failed": 0, "n_undecided": 0, "n_targeted": 0,
             "simulations": 100, "witness": None, "witness_u": None}
    t = {"claim": "repair_thm1_feasible", "graph": "complete", "n": 4, "field": "quadratic", "potential": "quadratic",
         "lambda_star": 0.1733, "lambda_c_lo": 0.2714, "lambda_c_hi": 0.2757, "lo_source": "witness",
         "status": "bracketed", "confidence": 0.95, "failure_bound": failure_bound(0, 96), "simulations": 1371,
         "sampling": "x, y uniform", "rule": "r", "above": above,
         "steps": [{"lam": 0.6, "hit": False}, {"lam": 0.2714, "hit": True, "witness_u": [0.5] * 12,
                                                  "witness": {"status": "trapped", "limit_bound": 0.2}}]}
    t.update(kw)
    return t


def _by_claim(vs):
    return {v.claim_id: v for v in vs}


def test_the_combined_claims_are_toolkit_proposals():
    for pair in THRESHOLD_CLAIMS.values():
        for cid in pair:
            assert cid in PROPOSALS and CLAIMS[cid].location.startswith("toolkit proposal, not the paper's claim")


def test_the_combined_verdict_comes_from_the_bracket():
    v = _by_claim(threshold_verdicts([_entry()]))
    up, low = v["proposal_thm1_threshold"], v["proposal_thm1_threshold_lowered"]
    assert up.kind is Kind.SUPPORTED and up.evidence.samples == 96           # never PROVED: sampling
    assert up.evidence.details["failure_bound"] == pytest.approx(1 - 0.05 ** (1 / 96))
    assert "0.2757" in up.params["lambda"] and "0.6" in up.params["lambda"]
    assert low.kind is Kind.FALSIFIED and low.evidence.witness["lambda"] == 0.2714
    # a smaller final sample, or undecided starts in it: a weaker bound
    t = _entry()
    t["above"] = dict(t["above"], n_uniform=48, n_undecided=2)
    t["failure_bound"] = failure_bound(2, 48)
    up2 = _by_claim(threshold_verdicts([t]))["proposal_thm1_threshold"]
    assert up2.kind is Kind.SUPPORTED and up2.evidence.details["failure_bound"] > up.evidence.details["failure_bound"]
    # a witness above the bracket falsifies the statement at lambda_c_hi
    t = _entry(lo_source="witness above the bracket", status="inconclusive", lambda_c_lo=0.31)
    t["above"] = dict(t["above"], hit=True, lam=0.31, witness_u=[0.1] * 12, witness={"status": "trapped"})
    v3 = _by_claim(threshold_verdicts([t]))
    assert v3["proposal_thm1_threshold"].kind is Kind.FALSIFIED
    assert v3["proposal_thm1_threshold_lowered"].evidence.witness["lambda"] == 0.31
    # no witness above lambda*: the lowered statement is not decided here
    t = _entry(lo_source="feasibility theorem", lambda_c_lo=0.1733)
    assert _by_claim(threshold_verdicts([t]))["proposal_thm1_threshold_lowered"].kind is Kind.INCONCLUSIVE
    # Theorem 2's entries feed Theorem 2's claims
    t = _entry(claim="repair_thm2_rational_feasible", potential="rational_barrier", n=5)
    assert set(_by_claim(threshold_verdicts([t]))) == set(THRESHOLD_CLAIMS["repair_thm2_rational_feasible"])


def test_the_classes_are_related_to_each_bracket():
    t = [_entry(), _entry(n=5)]
    classes = [{"id": "tri", "n": 4, "field": ["quadratic"], "potential": "quadratic",
                "lambda_vanish": {"lambda_vanish_hi": 0.27465}, "certificate": {"lambda": 0.17}},
               {"id": "sq", "n": 4, "field": ["quadratic"], "potential": "quadratic",
                "lambda_vanish": {"lambda_vanish_hi": 0.1733}},
               {"id": "other", "n": 4, "field": ["quadratic"], "potential": "rational_barrier",
                "lambda_vanish": {"lambda_vanish_hi": 0.27}}]
    relate_classes(t, copy.deepcopy(classes))
    rel = {c["id"]: c["relation"] for c in t[0]["classes"]}
    assert set(rel) == {"tri", "sq"} and "explains" in rel["tri"] and "below" in rel["sq"]
    assert t[1]["classes"] == []


@pytest.mark.slow
def test_the_ledger_carries_theorem_2_thresholds_and_the_combined_claims(monkeypatch):
    """run_ledger with the campaigns stubbed and tiny planted profiles: a Theorem 2 entry (switching) with the
    agreed keys, its shrunk witness slot, and the combined claims' verdicts computed from it."""
    from proofs_numeric import ledger
    from proofs_numeric.checkers import Checker, RunContext
    from proofs_numeric.searches import section, switching_section
    from proofs_numeric.searches.thresholds import DecisionRule

    tiny = DecisionRule(n_uniform=4, n_above=4, rel_width=0.5, targeted=None, max_replays=1)
    from proofs_numeric.core.profiles import PROFILES

    tiny_switching = switching_section.SwitchingThresholdProfile(((4, "quadratic"),), tiny,
                                                                 shrink=ShrinkOptions(max_checks=1))
    monkeypatch.setattr(ledger, "needed_checkers", lambda ids: ["campaigns"])
    monkeypatch.setitem(ledger.CHECKERS, "campaigns", Checker("campaigns", lambda ctx: [], background=True))
    ctx = RunContext(PROFILES["quick"], section.ThresholdProfile((), tiny, switching=tiny_switching))
    out = ledger.run_ledger(ctx, ["proposal_thm2_threshold", "proposal_thm2_threshold_lowered"], command="test")
    (entry,) = out["thresholds"]
    assert entry["claim"] == "repair_thm2_rational_feasible" and entry["potential"] == "rational_barrier"
    assert "switching" in entry["graph"] and "connected" in entry["sampling"] and "witness_shrunk" in entry
    verdicts = {c["id"]: c["results"][0] for c in out["claims"]}
    up = verdicts["proposal_thm2_threshold"]
    assert up["verdict"] == threshold_verdicts([entry])[0].kind.value
    assert up["params"]["n"] == 4 and up["verdict"] in ("SUPPORTED", "FALSIFIED", "INCONCLUSIVE")
    assert out["witnesses_shrunk"] == []                   # the stubbed campaigns found no repair witness


def test_a_witness_confirmed_by_its_class_says_so():
    t = _entry()
    t["steps"][1]["witness"] = {"status": "trapped", "limit_bound": float("-inf"), "confirmed_by": "class",
                                "class_id": "trap-N4-x", "class_evidence": {"certificate": {"margins": {
                                    "sat_e_max_lower": 0.0014}}}}
    low = _by_claim(threshold_verdicts([t]))["proposal_thm1_threshold_lowered"]
    assert low.kind is Kind.FALSIFIED
    assert "trap-N4-x" in low.evidence.summary and "0.0014" in low.evidence.summary and "-inf" not in low.evidence.summary
    assert "certified attracting trapping class" in low.evidence.method
    assert "limit bound 0.2" in _by_claim(threshold_verdicts([_entry()]))["proposal_thm1_threshold_lowered"].evidence.summary
