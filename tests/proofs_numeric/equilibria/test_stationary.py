"""Stationary-point search: it must find a planted spurious equilibrium and the known mechanisms."""
import numpy as np
import pytest

from analysis.codegen import kernels
from analysis.field import get_field
from analysis.model import Model, build_model
from analysis.potential import Potential
from analysis.spacing import POLICIES
from proofs_numeric.core.verdict import Kind
from proofs_numeric.equilibria.feasibility import reference_lambda
from proofs_numeric.equilibria.stationary import (
    StationaryAnalysisOptions,
    StationaryProblem,
    StationarySearchOptions,
    analyse_problem,
    make_problem,
    s_inverse,
    s_rate_factor,
    search,
    verdict_from_analysis,
)

A_WELL = 0.5
ACFG = StationaryAnalysisOptions(horizons=(100.0, 200.0))


def _planted_problem():
    """Toy double-well potential p = (e^2 - a^2)^2/4: stable equilibria at e = +-a, not at e = 0."""
    pot = Potential("double_well", lambda e, mu, r: (e**2 - A_WELL**2) ** 2 / 4, False, "test")
    model = Model(get_field("quadratic"), POLICIES["fixed"], pot)
    return StationaryProblem(model, 2, ((0, 1),), (2.0, 1.0, 1.0, 10.0), "complete")


def test_search_finds_the_planted_spurious_equilibrium():
    prob = _planted_problem()
    scfg = StationarySearchOptions(n_starts=6)
    an = analyse_problem(prob, scfg, ACFG)
    hits = [p for p in an.points if abs(p.point.max_abs_e - A_WELL) < 1e-6]
    assert hits, "the search missed the planted equilibrium at |e| = a"
    assert any(p.attracting_verified for p in hits)
    assert verdict_from_analysis(an, scfg).kind is Kind.FALSIFIED


def test_no_spurious_point_for_the_paper_setting_n3():
    prob = make_problem("quadratic", "asp", "quadratic", 3, lam=1.0)
    res = search(prob, StationarySearchOptions(n_starts=6))
    assert res.n_success > 0 and not res.points


def test_below_threshold_saturated_point_is_found_and_attracting():
    prob = make_problem("quadratic", "asp", "quadratic", 4, lam=0.5 * reference_lambda(4))
    an = analyse_problem(prob, StationarySearchOptions(n_starts=8), ACFG, max_points=2)
    sat = [p for p in an.points if all(m != 0 for m in p.point.modes)]
    assert sat and any(p.attracting_verified for p in sat)
    assert any("boundedness" in s for p in sat for s in p.failed_proof_steps)


def test_cubic_singular_hessian_points_exist_for_fixed_spacing():
    prob = make_problem("cubic", "fixed", "quadratic", 5)
    res = search(prob, StationarySearchOptions())
    pts = [p for p in res.points if any("singular Hessian" in m for m in p.mechanisms())]
    assert pts
    for p in pts:  # such an agent sits on y = 0
        ys = np.asarray(p.positions)[:, 1]
        g, hg = np.asarray(p.G_norm), np.asarray(p.HG_norm)
        k = np.flatnonzero((g > 1e-6) & (hg <= 1e-6 * np.maximum(1, g)))
        assert np.allclose(ys[k], 0.0, atol=1e-6)


def test_rate_factor_matches_the_kernel_K():
    pol = POLICIES["asp"]
    Ks, dinv = s_rate_factor(pol), s_inverse(pol)
    k = kernels(build_model("quadratic", "asp", "quadratic"))
    p = [2.0, 0.7, 1.0, 10.0]
    for s in np.exp(np.linspace(-0.69, 0.69, 7)):
        d = float(dinv(s, p))
        K = float(k.edge([0, 0], [1, 0], d, p)[8])
        assert float(Ks(s, p)) == pytest.approx(K, rel=1e-9)
    assert float(Ks(np.exp(0.7), p)) == pytest.approx(0.0, abs=1e-14)


def test_cli_bad_input_exit_code():
    from flexflock.cli import main
    assert main(["stationary", "--n", "5", "--lambda", "-1"]) == 2
    assert main(["feasibility", "--n", "1"]) == 2
