"""The field-expression whitelist: user text is data, never code."""
import os

import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from analysis._parse import X, Y, parse_field_expr
from analysis.field import get_field
from flexflock_base.errors import InputError

INJECTIONS = [
    "__import__('os').system('touch /tmp/pwned_flexflock')",
    "x.__class__.__bases__",
    "(lambda: 1)()",
    "exec('1')", "eval('x')", "open('/etc/passwd')",
    "'abc'", "x if y else 1", "[x, y]", "x[0]", "sympify('x')", "os.system", "x; y", "x := 1",
    "getattr(x, 'free_symbols')", "exp(x=1)", "9**9**9**9", "x ^ 2", "z + 1", "True", "1j*x",
]


@pytest.mark.parametrize("text", INJECTIONS)
def test_rejects_everything_outside_the_whitelist(text):
    if os.path.exists("/tmp/pwned_flexflock"):
        os.remove("/tmp/pwned_flexflock")
    with pytest.raises(InputError):
        parse_field_expr(text)
    assert not os.path.exists("/tmp/pwned_flexflock")


def test_builds_the_expected_tree():
    e = parse_field_expr("-y**3 - 2*(x**2 + y) + exp(-x) * sin(y) / 3 + pi")
    assert sp.simplify(e - (-Y**3 - 2 * (X**2 + Y) + sp.exp(-X) * sp.sin(Y) / 3 + sp.pi)) == 0


def test_builtin_fields_match_the_paper():
    assert sp.simplify(get_field("cubic").J - (-Y**3 - 2 * (X**2 + Y))) == 0
    assert get_field("quadratic").grad == (-2 * X, -2 * Y)
    assert get_field("cubic").hessian == (-4, 0, -6 * Y)


def test_error_message_names_the_problem():
    with pytest.raises(InputError, match="unknown name 'z'"):
        parse_field_expr("z + x")


@given(st.text(max_size=60))
def test_arbitrary_text_either_parses_to_x_y_or_raises_input_error(text):
    try:
        e = parse_field_expr(text)
    except InputError:
        return
    assert e.free_symbols <= {X, Y}
