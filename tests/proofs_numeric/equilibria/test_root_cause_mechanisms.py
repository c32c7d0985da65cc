"""A step's root cause is the mechanism its witnesses exhibit (issue 27 item 2): one planted witness per
mechanism, each classified on its own numbers, and the step's cause chosen by the witnesses charged to it."""
from __future__ import annotations

import math

import pytest

from proofs_numeric.assessment.assessment import _mechanisms, _witnesses
from proofs_numeric.assessment.attribution import Attribution
from proofs_numeric.equilibria.root_causes import MECHANISMS, critical_points, witness_mechanism

TOML = """[model]
field = "quadratic"
policy = "asp"
potential = "{pot}"
d_nom = 2.0
lambda = {lam}
r = 10.0
[graph]
kind = "{graph}"
[initial]
x = {x}
y = {x}
theta = {x}
"""


def _toml(pot, lam, graph, n):
    return TOML.format(pot=pot, lam=lam, graph=graph, x=[0.1 * k for k in range(n)])


def _spurious_e(lam=1.0, sign=1):
    pts = critical_points(2.0 * math.exp(sign * lam), 10.0).spurious
    return max(abs(p.e) for p in pts if p.certified)


PLANTED = {
    # lambda = 0.1 < lambda*_5 = ln(rho_5)/2 on the complete graph
    "infeasible_lambda": ({"n": 5, "lambda": 0.1, "graph": "complete", "potential": "quadratic"},
                          {"confirmation": {"max_abs_e_at_end": 0.3, "steady_drift": True}}),
    # the log barrier at a certified spurious root with s at its upper bound
    "spurious_critical_point": ({"n": 5, "lambda": 1.0, "graph": "radius r=10", "potential": "log_barrier"},
                                {"scenario_toml": _toml("log_barrier", 1.0, "radius", 5),
                                 "confirmation": {"max_abs_e_at_end": _spurious_e(), "steady_drift": True}}),
    # quadratic potential, lambda above the threshold, s saturated with d drifting
    "saturation_drift": ({"n": 3, "lambda": 0.5, "graph": "radius r=10", "potential": "quadratic"},
                         {"check": "final max|e| >= conv_tol with d drifting at a steady rate",
                          "result": "final max|e| = 0.42"}),
    "finite_state": ({"n": 5, "lambda": 1.0, "graph": "radius r=10", "potential": "log_barrier"},
                     {"check": "V(t+) - V(t-) > 0 at a join", "values": {"jump": 3.0}}),
}


@pytest.mark.parametrize("name", list(MECHANISMS))
def test_each_planted_witness_shows_its_mechanism(name):
    params, witness = PLANTED[name]
    got = witness_mechanism(params, witness, escapes=name != "finite_state")
    assert got.name == name, got


def test_a_log_barrier_witness_off_every_spurious_root_is_only_saturation():
    params, witness = PLANTED["spurious_critical_point"]
    off = {**witness, "confirmation": {"max_abs_e_at_end": 0.8 * _spurious_e(), "steady_drift": True}}
    assert witness_mechanism(params, off, escapes=True).name == "saturation_drift"


def test_the_lower_bound_root_is_found_from_the_scenario():
    params, witness = PLANTED["spurious_critical_point"]
    low = {**witness, "confirmation": {"max_abs_e_at_end": _spurious_e(sign=-1), "steady_drift": True}}
    m = witness_mechanism(params, low, escapes=True)
    assert m.name == "spurious_critical_point" and "lower bound" in m.detail


def test_the_step_cause_is_the_mechanism_most_of_its_witnesses_exhibit():
    """Two spurious-root witnesses and one below lambda*: the cause is the spurious roots (as for T2.7 in the
    quick ledger, where the first screen used to name lambda < lambda*)."""
    claims, charged = {}, []
    for k, name in enumerate(("spurious_critical_point", "spurious_critical_point", "infeasible_lambda")):
        params, witness = PLANTED[name]
        params = {**params, "seed": k}
        cid = f"c{k}"
        claims[cid] = {"results": [{"params": params, "verdicts": [
            {"kind": "FALSIFIED", "checker": "x", "evidence": {"witness": witness}}]}]}
        charged.append(Attribution("theorem2", "T2.7", cid, "x", params, "the witness escapes to infinity (...)"))
    mech = _mechanisms(charged, _witnesses(claims))
    assert [(m[0], m[1]) for m in mech] == [("spurious_critical_point", 2), ("infeasible_lambda", 1)]
