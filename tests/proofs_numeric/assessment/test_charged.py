"""What a claim's verdict is charged with (issue 27 item 3) and where a claim comes from (item 1)."""
from __future__ import annotations

from proofs_numeric.assessment.assessment import _claim_level, not_charged
from proofs_numeric.core.verdict import claim_origin


def test_readings_the_paper_fixes_and_theorem_scope():
    assert "exclude" in not_charged("eq:V_dot", "printed", {"potential": "quadratic", "edge_sum": "unordered"})
    assert not_charged("eq:V_dot", "printed", {"potential": "quadratic", "edge_sum": "ordered"}) == ""
    # Theorem 1's H3 takes P_i a function of e_ij: the log barrier is outside the theorem that prints dPdX
    assert "Theorem 1" in not_charged("eq:dPdX", "printed", {"potential": "log_barrier", "edge_sum": "n/a"})
    assert not_charged("eq:dPdX", "printed", {"potential": "quadratic", "edge_sum": "n/a"}) == ""
    # eq. (V_dot_conn) is printed in Theorem 2's proof: there the log barrier is in scope
    assert not_charged("eq:V_dot_conn", "printed", {"potential": "log_barrier", "edge_sum": "ordered"}) == ""
    assert not_charged("thm1_convergence", "statement", {"potential": "log_barrier"}) == ""   # only equations


def _claim(cid, group, verdicts, params=None):
    return {"id": cid, "group": group, "results": [
        {"params": dict(params or {}, k=k), "verdict": v, "verdicts": []} for k, v in enumerate(verdicts)]}


def test_uncharged_results_are_kept_as_evidence_not_folded():
    c = _claim("eq:V_dot", "equations", ["PROVED"], {"potential": "quadratic", "edge_sum": "ordered"})
    c["results"].append({"params": {"potential": "quadratic", "edge_sum": "unordered"}, "verdict": "FALSIFIED",
                         "verdicts": []})
    cv = _claim_level(c, "printed", [], {}, {})
    assert (cv["verdict"], cv["tier"], cv["n_not_charged"]) == ("PROVED", "none", 1)
    assert cv["counts"]["FALSIFIED"] == 1 and cv["charged_counts"]["FALSIFIED"] == 0


def test_simulation_claims_on_our_set_up_are_not_reproduced_not_fatal():
    cv = _claim_level(_claim("sim_switching_converges", "simulation", ["FALSIFIED"]), "statement", [], {}, {})
    assert (cv["verdict"], cv["tier"]) == ("FALSIFIED", "not reproduced")
    cv = _claim_level(_claim("thm2_convergence", "theorem2", ["FALSIFIED"]), "statement", [], {}, {})
    assert cv["tier"] == "fatal"


def test_origins():
    assert claim_origin("thm1_convergence", "theorem1") == "paper"
    assert claim_origin("repair_thm1_feasible", "theorem1") == "repair"
    assert claim_origin("proposal_thm1_dichotomy", "theorem1") == "proposal"
    assert claim_origin("eq:E_i~summed", "equations") == "reading"
    assert claim_origin("extra:standard_law_invariant_set", "extra") == "extra"
    cv = _claim_level(_claim("eq:E_i~summed", "equations", ["FALSIFIED"]), "printed", [], {}, {})
    assert (cv["origin"], cv["tier"]) == ("reading", "n/a")     # a re-reading is evidence, not a slip
