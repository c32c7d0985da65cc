"""Attribution and theorem-level verdicts: planted witnesses of both kinds, tiers, step verdicts."""
from proofs_numeric.assessment.assessment import assess
from proofs_numeric.assessment.attribution import attribute, facts_of
from proofs_numeric.equilibria.root_causes import barrier_limits
from proofs_numeric.proofs.implicit import implicit_hypotheses


def _verdict(claim, witness, params, checker="planted", kind="FALSIFIED"):
    return {"claim_id": claim, "params": params, "kind": kind, "checker": checker,
            "evidence": {"method": "planted", "summary": "planted", "samples": 1, "domain": "", "tolerances": {},
                         "witness": witness, "reason": "", "details": {}}}


T1_PARAMS = {"field": "quadratic", "potential": "quadratic", "policy": "asp", "graph": "complete", "n": 5,
             "lambda": 1.0}


def test_escaping_witness_falsifies_the_boundedness_premise_not_the_invariant_set_step():
    # a stationary point with s_ij at its bound: d_ij = +-inf, not a finite state
    w = {"point": {"modes": [1, 0, -1], "e": [0.3, 0.0, -0.2]}}
    att = attribute(facts_of("thm1_invariant_set_only_e0", _verdict("thm1_invariant_set_only_e0", w, T1_PARAMS)))
    assert [(a.theorem, a.step) for a in att] == [("theorem1", "T1.3")]
    assert "escapes to infinity" in att[0].reason


def test_drifting_trajectory_falsifies_boundedness():
    w = {"confirmation": {"steady_drift": True, "bounded_away": True, "worst_edge": [0, 1],
                          "d_rate_second_half": 0.12}, "scenario_toml": "x"}
    att = attribute(facts_of("thm1_convergence", _verdict("thm1_convergence", w, {"profile": "quick"})))
    assert [(a.theorem, a.step) for a in att] == [("theorem1", "T1.3")]


def test_finite_witness_falsifies_the_step_whose_premises_it_satisfies():
    # a finite rest point with e != 0 (all edges at rest, d finite): it satisfies T1.5's premise "finite state"
    w = {"point": {"modes": [0, 0, 0], "e": [0.3, 0.0, -0.2]}}
    att = attribute(facts_of("thm1_invariant_set_only_e0", _verdict("thm1_invariant_set_only_e0", w, T1_PARAMS)))
    assert [(a.theorem, a.step) for a in att] == [("theorem1", "T1.5")]


def test_witness_outside_the_hypotheses_falsifies_no_step():
    w = {"point": {"modes": [0, 0, 0]}}
    params = dict(T1_PARAMS, policy="fixed")
    assert attribute(facts_of("thm1_invariant_set_only_e0", _verdict("thm1_invariant_set_only_e0", w, params))) == []


def _claims(extra_results):
    """A minimal ledger claims list: the certificates T1.5 needs, and the planted results."""
    proved = {"verdict": "PROVED", "summary": "", "params": {"potential": "quadratic"},
              "verdicts": [_verdict("x", {}, {"potential": "quadratic"}, kind="PROVED") | {
                  "evidence": {"method": "arb", "summary": "", "samples": 0, "domain": "", "tolerances": {},
                               "witness": {}, "reason": "", "details": {}}}]}
    out = [{"id": cid, "group": "bounds", "location": "", "results": [proved]}
           for cid in ("K_ij_positive", "H_ij_nonneg", "dPde_zero_iff_e_zero")]
    for cid, group, results in extra_results:
        out.append({"id": cid, "group": group, "location": "", "results": results})
    return out


def _result(cid, witness, params, kind="FALSIFIED"):
    return {"verdict": kind, "summary": "", "params": params, "verdicts": [_verdict(cid, witness, params, kind=kind)]}


def _assess(claims):
    return assess(claims, [h.to_dict() for h in implicit_hypotheses()], barrier_limits(), {})


def test_assessment_moves_escaping_witnesses_and_keeps_finite_ones():
    esc = _result("thm1_invariant_set_only_e0", {"point": {"modes": [1, -1]}}, T1_PARAMS)
    out = _assess(_claims([("thm1_invariant_set_only_e0", "theorem1", [esc]),
                           ("thm1_full_state_bounded", "theorem1", [])]))
    steps = {s["step"]: s for s in out["theorems"][0]["steps"]}
    assert steps["T1.5"]["verdict"] == "valid" and steps["T1.3"]["verdict"] == "invalid"
    cv = out["claim_verdicts"]
    assert cv["thm1_invariant_set_only_e0"]["verdict"] == "PROVED"
    assert cv["thm1_full_state_bounded"]["verdict"] == "FALSIFIED"
    assert cv["thm1_full_state_bounded"]["tier"] == "proof gap"
    fin = _result("thm1_invariant_set_only_e0", {"point": {"modes": [0, 0]}}, T1_PARAMS)
    out = _assess(_claims([("thm1_invariant_set_only_e0", "theorem1", [fin])]))
    steps = {s["step"]: s for s in out["theorems"][0]["steps"]}
    assert steps["T1.5"]["verdict"] == "invalid"
    assert out["claim_verdicts"]["thm1_invariant_set_only_e0"]["verdict"] == "FALSIFIED"


def test_tiers_fatal_gap_slip():
    claims = _claims([
        ("thm1_convergence", "theorem1", [_result("thm1_convergence", {"check": "final max|e| ... drifting"},
                                                  {"profile": "quick"})]),
        ("thm1_z_bounded", "theorem1", [_result("thm1_z_bounded", {}, T1_PARAMS, kind="SUPPORTED")]),
        ("eq:beta", "equations", [_result("eq:beta", {"point": 1}, {"edge_sum": "n/a"})]),
    ])
    cv = _assess(claims)["claim_verdicts"]
    assert cv["thm1_convergence"]["tier"] == "fatal"
    # the conclusion is observed but the step (V non-increasing => z bounded) is invalid: a proof gap
    assert cv["thm1_z_bounded"]["tier"] == "proof gap" and cv["thm1_z_bounded"]["verdict"] == "SUPPORTED"
    assert cv["eq:beta"]["tier"] == "slip"


def test_a_planted_false_repair_is_falsified_by_the_same_campaign():
    """A plausible but false repair of Theorem 1 (lambda > lambda*_N / 2 instead of lambda > lambda*_N)."""
    from dataclasses import replace

    from proofs_numeric.core.profiles import PROFILES
    from proofs_numeric.core.verdict import Kind
    from proofs_numeric.equilibria.feasibility import reference_lambda
    from proofs_numeric.model.claims import Claim, ClaimSearch, register_claim
    from proofs_numeric.model.spaces import static_space
    from proofs_numeric.searches.campaign import run_campaign, verdicts_of

    def half_floor(h):
        sp = static_space(h, lam=(0.01, 0.3))
        return replace(sp, lam_above=tuple((n, 0.5 * reference_lambda(n)) for n in (4, 5)))

    planted = Claim("planted_repair_half_threshold", "test", "lambda > lambda*_N / 2: every e_ij -> 0", (), "theorem1",
                    ("campaigns",), ClaimSearch("planted", "convergence", "convergence", "planted_half",
                                                horizon="static"))
    register_claim(planted, half_floor)
    res = run_campaign([planted.id], profile=PROFILES["quick"], seed=3, budget=8, reps=1, methods=("random",), serial=True,
                       progress=False)
    (v,) = verdicts_of(res)
    assert v.kind is Kind.FALSIFIED
    assert v.evidence.witness["confirmation"]["status"] == "non_convergent"


def test_root_causes_name_the_invalid_steps_they_explain():
    """A root cause names only invalid steps resting on its hypothesis, within its theorem."""
    from proofs_numeric.assessment.theorem_ledger import root_cause_steps

    def step(name, verdict, implicit):
        return {"step": name, "verdict": verdict, "implicit": implicit}

    theorems = [{"id": "theorem1", "steps": [step("T1.3", "invalid", ["d_bounded"]), step("T1.5", "valid", [])]},
                {"id": "theorem2", "steps": [step("T2.2", "invalid", ["join_potential_finite"]),
                                             step("T2.7", "valid", ["d_bounded"])]}]
    causes = {"feasibility": [], "join_potential": {}, "log_barrier_critical_points": [], "unknown": {}}
    got = root_cause_steps(theorems, causes)
    assert got["feasibility"] == [{"step": "theorem1:T1.3", "hypothesis": "d_bounded"}]   # T2.7 is valid here
    assert got["join_potential"] == [{"step": "theorem2:T2.2", "hypothesis": "join_potential_finite"}]
    assert got["log_barrier_critical_points"] == [] and got["unknown"] == []   # theorem2 only; no table entry
