"""Printed-equation checks: the comparator decides correctly, and a planted error is caught."""
import pytest
import sympy as sp

from analysis import model as M
from analysis.checks import bound_checks, check_equation
from analysis.compare import EQUAL, NOT_EQUAL, compare
from analysis.instance import Instance
from analysis.model import build_model
from analysis.printed import EQUATIONS
from analysis.tolerances import CompareOptions

FAST = CompareOptions(n_points=6, screen_points=2)
BY_LABEL = {e.label: e for e in EQUATIONS}


def _inst(pot="quadratic"):
    return Instance(build_model("cubic", "asp", pot), 3, [(0, 1), (1, 2)], "path P3")


@pytest.mark.slow
def test_K_ij_as_printed_differs_from_ds_dd_by_s_squared():
    checks = check_equation(BY_LABEL["K_ij"], "quadratic", tol=FAST, use_cache=False)
    assert all(c.comparison.verdict == NOT_EQUAL for c in checks)
    inst = _inst()
    ed = build_model("cubic", "asp", "quadratic").edge
    printed = BY_LABEL["K_ij"].sides[1][1](inst, "n/a")[0]
    derived = ed.K.subs(M.D, inst.d(0, 1))
    ratio = sp.simplify((derived / printed).rewrite(sp.exp))
    s = ed.s.subs(M.D, inst.d(0, 1))
    assert sp.simplify((ratio - s**2).rewrite(sp.exp)) == 0


def test_sij_dot_and_symmetry_are_equal_symbolically():
    for label in ("sij_dot", "symmetry", "dPdX"):
        checks = check_equation(BY_LABEL[label], "quadratic", tol=FAST, use_cache=False)
        assert {c.comparison.verdict for c in checks} == {EQUAL}, label
        assert all(c.comparison.method.startswith("symbolic") for c in checks), label
        assert {c.instance for c in checks} == {"any graph (generic edge)"}, label  # proved by structure


def test_beta_with_arctan_of_a_quotient_loses_the_quadrant():
    checks = check_equation(BY_LABEL["beta"], "quadratic", tol=FAST, use_cache=False)
    assert any(c.comparison.verdict == NOT_EQUAL and c.comparison.ratio_at_witness.startswith("-1") for c in checks)


def test_a_planted_sign_error_is_caught_and_the_correct_form_passes():
    inst = _inst()
    e01 = inst.edge("e", 0, 1)
    right = inst.ddt(e01)
    wrong = BY_LABEL["e_dot"].sides[1][1](inst, "n/a")[0] + 2 * M.D_NOM * inst.ddt(inst.edge("s", 0, 1))  # sign of d_nom s'
    assert compare(right, wrong, inst, tol=FAST).verdict == NOT_EQUAL
    assert compare(right, BY_LABEL["e_dot"].sides[1][1](inst, "n/a")[0], inst, tol=FAST).verdict == EQUAL


def test_printed_bounds_hold():
    assert {b.verdict for b in bound_checks()} == {EQUAL}


def test_structured_proof_of_the_closed_form_and_a_planted_miscount():
    from analysis.structured import _canonical_zero, prove_vdot_closed_form
    for pot in ("quadratic", "log_barrier"):
        lemmas = prove_vdot_closed_form(pot)
        assert lemmas and all(lem.proved for lem in lemmas), pot
    inst = _inst()
    # planted: forgetting that each edge enters V twice (dV/dX_i = G_i) must not be "proved"
    assert not _canonical_zero(sp.diff(inst.V, inst.X[1][0]) - inst.G[1][0])
