"""Feasibility threshold of the spacing policy against the reference library of known answers."""
import math

import mpmath
import numpy as np
import pytest

from analysis.model import build_model
from proofs_numeric.core.verdict import Kind
from proofs_numeric.equilibria.feasibility import (
    REFERENCES,
    FeasibilityDriftOptions,
    FeasibilityOptions,
    _mp_mu,
    drift_simulation,
    error_lower_bound,
    min_lambda,
    reference_lambda,
    threshold_verdict,
)

CFG = FeasibilityOptions(n_starts=8)


def _ratio(points):
    d = [np.linalg.norm(p - q) for i, p in enumerate(points) for q in points[i + 1:]]
    return max(d) / min(d)


def _polygon(k, centre=False):
    pts = [np.array([math.cos(2 * math.pi * i / k), math.sin(2 * math.pi * i / k)]) for i in range(k)]
    return pts + ([np.zeros(2)] if centre else [])


@pytest.mark.parametrize("n, pts", [(4, _polygon(4)), (5, _polygon(5)), (6, _polygon(5, True)),
                                    (7, _polygon(6, True)), (8, _polygon(7, True))])
def test_reference_configurations_attain_the_library_ratio(n, pts):
    assert len(pts) == n
    assert _ratio(pts) == pytest.approx(REFERENCES[n].ratio, rel=1e-12)


@pytest.mark.parametrize("n", [3, 4, 5, 6, 8])
def test_quadratic_field_multistart_reaches_the_known_optimum(n):
    res = min_lambda("quadratic", n, config=CFG)
    ref = reference_lambda(n)
    assert res.n_accepted > 0
    # an upper bound that never undercuts the theorem, and close to it
    assert res.lam_best >= ref - 1e-12
    assert res.lam_best <= ref + 1e-6
    assert threshold_verdict(res, CFG).kind is Kind.SUPPORTED


def test_witness_rechecked_in_mpmath():
    res = min_lambda("quadratic", 5, config=CFG)
    mu = _mp_mu(build_model("quadratic"), np.asarray(res.positions), res.edges, 50)
    with mpmath.workdps(50):
        lam = max(abs(mpmath.log(m / CFG.d_nom)) for m in mu)
    assert float(lam) == pytest.approx(res.lam_best, abs=1e-14)
    # mu = 2 * physical distance in the quadratic field
    P = np.asarray(res.positions)
    d = [2 * np.linalg.norm(P[j] - P[i]) for i, j in res.edges]
    assert np.allclose(d, res.mu, rtol=1e-12)


def test_cubic_field_has_the_same_threshold():
    # the gradient image {X_y <= -2} contains a translate of every bounded planar set
    res = min_lambda("cubic", 4, config=CFG)
    assert res.lam_best == pytest.approx(reference_lambda(4), abs=1e-6)


def test_threshold_verdict_flags_a_missed_optimum():
    res = min_lambda("quadratic", 5, config=FeasibilityOptions(n_starts=1, max_iter=1))
    v = threshold_verdict(res, CFG)
    assert v.kind is Kind.INCONCLUSIVE  # one IPOPT iteration cannot reach the optimum


def test_error_lower_bound_sign():
    rho = REFERENCES[5].ratio
    lam_star = reference_lambda(5)
    assert error_lower_bound(rho, 0.5 * lam_star, 2.0) > 0
    assert error_lower_bound(rho, lam_star, 2.0) == pytest.approx(0.0, abs=1e-12)
    assert error_lower_bound(rho, 1.5 * lam_star, 2.0) < 0


def test_below_threshold_d_drifts_and_e_stays_away_from_zero():
    sim = drift_simulation("quadratic", 4, 2.0, FeasibilityDriftOptions(horizons=(60.0, 120.0, 180.0)))
    assert sim["steady_drift"]
    assert sim["max_abs_e_min_over_horizons"] >= sim["error_lower_bound"] > 0
    # s saturates at its bounds
    lo, hi = sim["s_bounds"]
    s = np.asarray(sim["rows"][-1]["s"])
    assert np.all(np.minimum(np.abs(s - lo), np.abs(s - hi)) < 1e-2)


def test_bad_arguments():
    from flexflock_base.errors import InvalidArgument
    with pytest.raises(InvalidArgument):
        min_lambda("quadratic", 1)
