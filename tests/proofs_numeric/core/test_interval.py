"""The arb evaluator and the branch-and-bound prover: planted true/false claims and rigour spot checks."""
import mpmath
import pytest
import sympy as sp
from flint import arb
from hypothesis import given
from hypothesis import strategies as st

from flexflock_base.errors import InvalidArgument
from proofs_numeric.core.interval import (
    BranchAndBoundOptions,
    Relation,
    Status,
    ball,
    enclose,
    int_pow,
    prove,
    prove_factored,
    prove_positive_on_line,
    prove_quotient,
    prove_sign_matches,
    prove_tail,
)

x, y = sp.symbols("x y", real=True)


def test_refutes_with_witness_near_zero():
    res = prove(x**2 - sp.Rational(1, 100), {x: (-1, 1)}, "> 0")
    assert res.status is Status.REFUTED
    w = res.witness["x"]
    assert abs(w) < 0.1
    # the witness re-evaluates, rigorously, to a negative value
    assert enclose(x**2 - sp.Rational(1, 100), {x: (w, w)}) < 0


def test_refutation_away_from_midpoints():
    # fails only on a thin strip near x = 0.7: found by bisection, not at the first midpoint
    f = (x - sp.Rational(7, 10))**2 - sp.Rational(1, 10**6)
    res = prove(f, {x: (0, 1)}, "> 0")
    assert res.status is Status.REFUTED
    assert abs(res.witness["x"] - 0.7) < 1e-3


def test_proves_exp_positive():
    res = prove(sp.exp(x), {x: (-50, 50)}, "> 0")
    assert res.proved and res.boxes >= 1 and res.undecided_boxes == 0


@pytest.mark.parametrize("expr, rel, status", [
    (sp.sin(x), "< 1.01", Status.PROVED),
    (sp.sin(x), "<= 0.99", Status.REFUTED),
    (x**2 - sp.Rational(1, 100), ">= 0", Status.REFUTED),
    (sp.cosh(x) - 1 - x**2 / 2, ">= -0.001", Status.PROVED),
    (sp.atan(x) + sp.pi / 2, "> 0", Status.PROVED),
])
def test_relations(expr, rel, status):
    assert prove(expr, {x: (-3, 3)}, rel).status is status


def test_two_dimensional_and_sqrt():
    assert prove(sp.sqrt(x**2 + y**2 + 1) - sp.Rational(9, 10) * sp.Abs(x), {x: (-1, 1), y: (-1, 1)}, "> 0").proved
    # true, but sqrt(x^2 + y^2) and |x| are enclosed independently (dependency): undecided, never refuted
    f = sp.sqrt(x**2 + y**2) - sp.Abs(x)
    assert prove(f, {x: (-1, 1), y: (-1, 1)}, ">= -1e-9", BranchAndBoundOptions(max_boxes=500)).status is Status.UNDECIDED
    assert prove(f, {x: (-1, 1), y: (0.5, 1)}, "> 0.1").proved


def test_undecided_when_budget_exhausted():
    # a double root at 1/3 (not a binary fraction): no finite bisection decides >= 0 there
    opts = BranchAndBoundOptions(max_boxes=60, max_depth=12)
    res = prove((x - sp.Rational(1, 3))**2, {x: (0, 1)}, ">= 0", opts)
    assert res.status is Status.UNDECIDED
    assert res.undecided_boxes > 0 and res.options == opts


def test_bad_inputs():
    with pytest.raises(InvalidArgument):
        Relation.parse("=> 0")
    with pytest.raises(InvalidArgument):
        prove(sp.gamma(x), {x: (1, 2)}, "> 0")
    with pytest.raises(InvalidArgument):
        prove(x + y, {x: (1, 2)}, "> 0")
    with pytest.raises(InvalidArgument):
        prove(x, {x: (2, 1)}, "> 0")


def test_int_pow_tight_around_zero():
    b = ball(-1, 1)
    sq = int_pow(b, 2)
    assert sq.contains(0) and sq.contains(1) and sq.lower() > -1e-6
    assert int_pow(b, 3).contains(-1) and int_pow(b, 3).contains(1)
    assert not int_pow(ball(-1, 1) + 3, -1).contains(0)


def test_quotient_mean_value():
    assert prove_quotient(sp.exp(x) - 1, x, {x: (-5, 5)}, "> 0").proved
    assert prove_quotient(x - x**3, x, {x: (-2, 2)}, "> 0").status is Status.REFUTED
    bad = prove_quotient(sp.cos(x), x, {x: (-1, 1)}, "> 0")  # cos(0) != 0: the argument does not apply
    assert bad.status is Status.UNDECIDED and "precondition" in bad.argument


def test_tails_and_sign():
    assert prove_tail(sp.tanh(x / 2), x, 3.0, +1, +1).proved
    assert prove_tail(sp.tanh(x / 2), x, 3.0, -1, -1).proved
    assert prove_tail(sp.tanh(x / 2) - sp.Rational(1, 2), x, 0.5, +1, +1).status is Status.REFUTED
    assert prove_sign_matches(sp.tanh(x / 2), x).proved
    assert prove_sign_matches(x * (x - 1), x, tail_map="inverse").status is Status.REFUTED
    assert prove_positive_on_line(y**2 + 1, y, tail_map="inverse").proved
    assert prove_positive_on_line(y**2 - 1, y, tail_map="inverse").status is Status.REFUTED


def test_factored_open_ends():
    u, lam = sp.symbols("u lam", real=True)
    K = lam * (1 - u**2) * sp.exp(lam * u) / 2
    factors = [(lam, lam), (1 - u, u), (1 + u, u)]
    box = {u: (-1.0, 1.0), lam: (0.0, 3.0)}
    assert prove_factored(K, factors, box).proved
    wrong = prove_factored(-K, factors, box)
    assert wrong.status is Status.REFUTED and "u" in wrong.witness
    not_affine = prove_factored(K, [(lam, lam), (1 - u**2, u)], box)
    assert not_affine.status is Status.UNDECIDED


# ---- rigour: enclosures contain high-precision mpmath values at points of the box

_TEMPLATES = [
    (sp.exp(x) * sp.sin(3 * x) - sp.cos(x) ** 2, lambda v: mpmath.exp(v) * mpmath.sin(3 * v) - mpmath.cos(v) ** 2),
    (sp.tanh(x / 2) * sp.sinh(x) + sp.cosh(x) ** -1, lambda v: mpmath.tanh(v / 2) * mpmath.sinh(v) + 1 / mpmath.cosh(v)),
    (sp.atan(x) ** 3 - x ** 5 + sp.pi, lambda v: mpmath.atan(v) ** 3 - v ** 5 + mpmath.pi),
    (sp.sqrt(x ** 2 + 1) * sp.log(x ** 2 + 2), lambda v: mpmath.sqrt(v ** 2 + 1) * mpmath.log(v ** 2 + 2)),
    ((x ** 2 + 1) ** sp.Rational(3, 2) - sp.Float(0.1) * x, lambda v: (v ** 2 + 1) ** 1.5 - mpmath.mpf(0.1) * v),
    ((x ** 2 + 3) ** sp.Rational(1, 3) + sp.E ** x, lambda v: mpmath.cbrt(v ** 2 + 3) + mpmath.e ** v),
]


@given(k=st.integers(0, len(_TEMPLATES) - 1), lo=st.floats(-3, 3), width=st.floats(0, 2),
       frac=st.floats(0, 1))
def test_enclosure_contains_mpmath_value(k, lo, width, frac):
    expr, ref = _TEMPLATES[k]
    hi = lo + width
    point = lo + frac * (hi - lo)
    point = min(max(point, lo), hi)
    enc = enclose(expr, {x: (lo, hi)})
    with mpmath.workdps(40):
        value = ref(mpmath.mpf(point))
        assert enc.overlaps(arb(mpmath.nstr(value, 35), 1e-30)), (expr, lo, hi, point, enc, value)
