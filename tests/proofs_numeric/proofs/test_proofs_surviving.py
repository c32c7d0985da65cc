"""Toolkit proposals (issue 22 item 4): the short proofs compose only from PROVED parts; the closed forms."""
import math

import numpy as np

from proofs_numeric.core.verdict import Evidence, Kind, Verdict
from proofs_numeric.equilibria.root_causes import critical_points
from proofs_numeric.model.claims import CLAIMS, PROPOSALS
from proofs_numeric.proofs.barrier_region import _q_of_t, safe_lambdas, spurious_sets
from proofs_numeric.proofs.surviving import K_of_s, compose_proposals, join_with_e0


def _v(cid, kind=Kind.PROVED, **params):
    return Verdict(cid, params, kind, Evidence("test", "planted"), "test")


def _facts(drop=()):
    out = []
    for pot in ("quadratic", "log_barrier", "rational_barrier"):
        out.append(_v("eq:V_dot_final~agent_sum", potential=pot, edge_sum="ordered"))
        out.append(_v("H_ij_nonneg", potential=pot))
    out.append(_v("d_dot_range", e="R"))
    return [v for v in out if (v.claim_id, v.params.get("potential")) not in drop]


def test_proposals_are_marked_not_the_papers():
    for pid in PROPOSALS:
        assert CLAIMS[pid].location.startswith("toolkit proposal, not the paper's claim")


def test_K_of_s_vanishes_only_at_the_bounds():
    assert K_of_s()["ok"]


def test_composition_needs_every_part():
    full = {(v.claim_id, tuple(sorted(v.params.items()))): v.kind for v in compose_proposals(_facts())}
    assert set(full.values()) == {Kind.PROVED}
    weak = compose_proposals(_facts(drop={("H_ij_nonneg", "quadratic")}))
    d = next(v for v in weak if v.claim_id == "proposal_thm1_dichotomy")
    assert d.kind is Kind.INCONCLUSIVE and "H_ij_nonneg" in d.evidence.reason
    falsified = _facts()
    falsified[0] = _v("eq:V_dot_final~agent_sum", Kind.FALSIFIED, potential="quadratic", edge_sum="ordered")
    assert next(v for v in compose_proposals(falsified) if v.claim_id == "proposal_thm1_dichotomy").kind \
        is Kind.INCONCLUSIVE


def test_join_with_e0_window():
    vs = join_with_e0(r=10.0, d_nom=2.0, margin=0.001)
    assert [v.kind for v in vs] == [Kind.FALSIFIED, Kind.PROVED]
    lam_e0 = math.log(9.99 / 2.0)
    assert vs[0].evidence.details["lambda_e0"] == lam_e0
    w = vs[0].evidence.witness
    assert w["sup_D_star"] < w["mu_join"]


def test_every_curve_point_is_a_spurious_critical_point():
    r = 10.0
    for t in (0.6, 0.7, 0.3, 0.15):
        q, B = _q_of_t(np.array([t]), r)
        q = float(q[0])
        if not 0 < q < 1:
            continue
        cps = critical_points(q * r, r)
        near = [c for c in cps.spurious if c.lo - 1e-6 <= t * r <= c.hi + 1e-6]
        assert near and near[0].certified and (near[0].e > 0) == (B[0] < 0)


def test_paper_numbers_have_a_safe_window_near_ln5():
    ans = safe_lambdas(10.0, 2.0)
    assert ans["any_safe"]
    lo, hi = ans["safe_intervals"][0]
    assert 1.54 < lo < 1.56 and abs(hi - math.log(5)) < 1e-12
    assert ans["unsafe_intervals"][0][1] < lo
    assert spurious_sets(10.0)["upper"] and spurious_sets(10.0)["lower"]
