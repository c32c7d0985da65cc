"""Readings of the set-up (issue 22 item 5): a claim is reading-dependent exactly when its verdicts differ."""
from proofs_numeric.assessment.readings import READINGS
from proofs_numeric.assessment.setup_readings import evaluate_setup_readings


def _sw(safe, conv, jump):
    return {"safe": safe, "converges": conv, "V_across": "FALSIFIED" if jump > 0 else "SUPPORTED",
            "V_jumps_at_joins": [jump]}


RUNS = {"faster": {"d_nom": {"verdict": "SUPPORTED"}, "0": {"verdict": "FALSIFIED"}},
        "switching": {"d_nom/d_nom": _sw("SUPPORTED", "FALSIFIED", 400.0), "0/d_nom": _sw("SUPPORTED", "FALSIFIED", 500.0),
                      "d_nom/0": _sw("FALSIFIED", "FALSIFIED", -1.0)}}


def test_dependence_follows_the_verdicts():
    claims = [{"id": "thm2_convergence", "results": [
        {"params": {"n": 5, "potential": "log_barrier", "lambda": 1.0}, "verdict": "FALSIFIED"}]}]
    out = evaluate_setup_readings(claims, RUNS)
    by = {(cid, e["reading"]): e for cid, es in out.items() for e in es}
    assert by[("sim_faster_convergence", "d_initial")]["depends_on_reading"]
    assert not by[("sim_switching_safe", "d_initial")]["depends_on_reading"]
    assert by[("sim_switching_safe", "join_d")]["depends_on_reading"]
    assert by[("thm2_V_nonincreasing_across", "join_d")]["verdicts"] == {"d_nom": "FALSIFIED", "0": "SUPPORTED"}
    pos = by[("sim_switching_converges", "initial_positions")]
    assert pos["verdicts"]["any"] == "FALSIFIED" and not pos["depends_on_reading"]


def test_without_a_witness_the_any_reading_is_inconclusive():
    out = evaluate_setup_readings([], RUNS)
    pos = next(e for e in out["sim_switching_converges"] if e["reading"] == "initial_positions")
    assert pos["verdicts"] == {"built-in": "FALSIFIED", "any": "INCONCLUSIVE"} and pos["depends_on_reading"]


def test_readings_are_listed():
    ids = {r.id for r in READINGS}
    assert {"d_initial", "join_d", "initial_positions"} <= ids
