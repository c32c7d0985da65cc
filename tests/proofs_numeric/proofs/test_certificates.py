"""Certificates of the proofs' scalar facts: all proved on their domains, and planted errors are caught."""
import json

import pytest
import sympy as sp

from analysis import model as M
from analysis.potential import POTENTIALS
from flexflock_base.errors import InvalidArgument
from proofs_numeric.core.interval import Status, prove
from proofs_numeric.core.profiles import PROFILES, profile_named
from proofs_numeric.core.verdict import Kind
from proofs_numeric.proofs import certificates as C

QUICK = PROFILES["quick"].certificates


@pytest.fixture(scope="module")
def verdicts(quick_certificate_verdicts):
    return quick_certificate_verdicts


def test_all_certificates_proved(verdicts):
    ids = {v.claim_id for v in verdicts}
    assert {"K_ij_positive", "H_ij_nonneg", "sij_range", "d_dot_range", "Dstar_range", "lambda_condition",
            "dPde_zero_iff_e_zero", "p_strictly_convex_in_e"} <= ids
    for v in verdicts:
        assert v.kind is Kind.PROVED, (v.claim_id, v.params, v.evidence)
        assert v.evidence.samples > 0 and v.evidence.domain
        assert v.evidence.tolerances["prec_bits"] == QUICK.options.prec_bits
        json.dumps(v.to_dict())


def test_both_potentials_and_both_K(verdicts):
    H = [v for v in verdicts if v.claim_id == "H_ij_nonneg"]
    assert {v.params["potential"] for v in H} == set(POTENTIALS)  # every registered potential, the repair too
    K = [v for v in verdicts if v.claim_id == "K_ij_positive"]
    assert len(K) == 2
    # the printed K_ij differs from ds/dd by the factor s^2 (symbolic check recorded in the evidence)
    assert all(v.evidence.details["K / K_printed == s^2 (symbolic)"] is True for v in K)


def test_wrong_sign_K_is_falsified():
    K = M.build_model("cubic", "asp", "quadratic").edge.K
    res, _ = C._K_positive(-K, QUICK)
    assert res.status is Status.REFUTED
    v = C._verdict("K_ij_positive", {}, res, "planted")
    assert v.kind is Kind.FALSIFIED and v.evidence.witness


def test_wrong_potential_is_falsified():
    res, _ = C.dpde_sign(M.E_ARG**3 / 3, QUICK)  # dp/de = e^2: zero only at 0 but sign(e^2) != sign(e)
    assert res.status is Status.REFUTED


def test_lambda_beyond_condition_is_refuted():
    # lambda = theta ln(r/d_nom) with theta in [1, 1.1]: d_nom e^lambda > r for theta > 1
    r, dn, th = M.R, M.D_NOM, C.THETA
    gap = r - dn * sp.exp(th * sp.log(r / dn))
    res = prove(gap, {r: QUICK.r_box, dn: QUICK.d_nom_box, th: (1.0, 1.1)}, ">= 0", QUICK.options)
    assert res.status is Status.REFUTED and res.witness["theta"] > 1


def test_unknown_profile():
    with pytest.raises(InvalidArgument):
        profile_named("bogus")
