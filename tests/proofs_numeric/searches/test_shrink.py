"""Witness shrinking (issue 22 item 1): a shrunk planted witness still fails by the same check and is simpler, the
original kept; a repair witness is re-checked by the thresholds' decider before it is shrunk."""
import pytest

from proofs_numeric.core.profiles import PROFILES
from proofs_numeric.core.rules import TrapAssessment
from proofs_numeric.searches.shrink import ShrinkOptions, shrink_witness, simplicity


def _planted_check(calls):
    """Trapped iff every x_i is within 0.04 of 1.2345 and lambda < 0.3 (headings do not matter)."""
    def check(w):
        calls.append(w)
        ok = all(abs(x - 1.2345) < 0.04 for x in w["x"]) and w["lam"] < 0.3
        return TrapAssessment("trapped" if ok else "converged", 0.1, 0.1, 0.1, 0.0, 0.1, 1800.0)
    return check


def test_shrinking_keeps_a_planted_witness_failing_and_makes_it_simpler():
    w = {"x": [1.2345678912, 1.2212345678], "y": [0.123456789, -2.71828182], "theta": [2.9145897, -0.41035],
         "lam": 0.27143083225778947}
    calls = []
    out = shrink_witness(w, _planted_check(calls), lam_max=0.2757, settings=ShrinkOptions(max_checks=8))
    assert out.original == w                                   # the original is kept alongside
    s = out.shrunk
    assert _planted_check([])(s).status == "trapped"           # the same check still fails it
    assert out.simplicity_after < out.simplicity_before == simplicity(w)
    assert s["theta"] == [0.0, 0.0]                            # fewer non-zero components
    assert all(abs(v - round(v, 2)) < 1e-12 for v in s["x"] + s["y"])   # rounded coordinates
    assert w["lam"] <= s["lam"] < 0.2757 and s["lam"] == 0.272  # lambda rounded up, smallest distance, in bracket
    assert out.checks == len(calls) <= 8 and out.assessment["status"] == "trapped"


def test_shrinking_never_keeps_a_step_the_check_rejects():
    w = {"x": [1.26], "y": [0.5], "theta": [1.0], "lam": 0.2999}
    out = shrink_witness(w, _planted_check([]), lam_max=0.31)
    # rounding x to 1 decimal (1.3) leaves the basin, lambda rounded up to 0.3 too: neither is kept
    assert abs(out.shrunk["x"][0] - 1.3) > 1e-9 and out.shrunk["lam"] < 0.3
    assert all(t["status"] == "trapped" for t in out.tried if t["step"] in out.steps)


def _ledger_with_witness(cid):
    from flexflock_ref import load_scenario, scenario_to_toml
    toml = scenario_to_toml(load_scenario("paper_static_asp_quadratic").with_overrides(rtol=1e-11, atol=1e-13))
    return [{"id": cid, "results": [{"verdicts": [{"kind": "FALSIFIED", "evidence": {"witness": {"scenario_toml": toml}}}]}]}]


@pytest.mark.parametrize("status", ["trapped", "undecided"])
def test_a_repair_witness_is_rechecked_by_the_trap_rule_before_shrinking(monkeypatch, status):
    """The campaign witness is re-checked by the thresholds' decider (here planted): confirmed -> shrunk with that
    decider; not confirmed -> reported as resting on the drift rule only, not shrunk."""
    from proofs_numeric.searches import repair_witnesses as rw
    seen = []

    def planted(sc, T, rule):
        seen.append((sc.rtol, T))
        ok = status == "trapped" and all(abs(v - round(v, 1)) < 0.06 for v in sc.x)
        return TrapAssessment("trapped" if ok else status, 0.1, 0.1, 0.1, 0.0, 0.1, 30 * T)

    monkeypatch.setattr(rw, "confirm_trapped", planted)
    out = rw.shrink_repair_witnesses(_ledger_with_witness("repair_thm1_feasible"), PROFILES["quick"])
    assert len(out) == 1 and out[0]["claim"] == "repair_thm1_feasible"
    assert seen[0][0] == pytest.approx(1e-9)          # the decider gets the screening tolerances (it tightens them)
    if status == "trapped":
        s = out[0]["shrunk"]
        assert s is not None and s["simplicity_after"] <= s["simplicity_before"] and out[0]["reason"] == ""
        assert out[0]["checks"] == 1 + s["checks"]
    else:
        assert out[0]["shrunk"] is None and "drift rule" in out[0]["reason"] and out[0]["checks"] == 1


def test_a_threshold_witness_confirmed_by_its_class_is_not_shrunk_with_the_weaker_decider(monkeypatch):
    """The shrink re-checks with the trap rule on 30 T; a witness the class confirmed on the long replay is kept
    as it is (that decider would read a metastable plateau on the way), with no check spent."""
    from types import SimpleNamespace

    from proofs_numeric.searches import threshold_witness as tw

    monkeypatch.setattr(tw, "confirm_trapped", lambda *a: pytest.fail("no re-check for a class-confirmed witness"))
    sc = SimpleNamespace(x=[0.1, 0.2], y=[0.3, 0.4], theta=[0.0, 0.0])
    problem = SimpleNamespace(batch=SimpleNamespace(scenario=lambda u, lam: sc))
    th = {"lo_source": "witness", "lambda_c_lo": 0.31, "lambda_c_hi": 0.32,
          "steps": [{"lam": 0.31, "hit": True, "witness_u": [0.5] * 6,
                     "witness": {"status": "trapped", "confirmed_by": "class"}}]}
    out = tw.shrink_threshold_witness(problem, th)
    assert out["shrunk"] is None and out["checks"] == 0 and "trapping class" in out["reason"]
    assert out["original"]["lam"] == 0.31
