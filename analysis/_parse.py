"""Whitelist parser for user field expressions J(x, y).

User text is data: it is parsed with :func:`ast.parse` (which only builds a syntax tree and runs
nothing) and every node is checked against a whitelist before a sympy tree is built by hand.
``eval``, ``exec``, ``sympify`` and ``parse_expr`` are never called on user text.
"""
from __future__ import annotations

import ast
import math

import sympy as sp

from flexflock_base.errors import InputError
from flexflock_base.limits import LIMITS

X, Y = sp.symbols("x y", real=True)

#: functions a field expression may call, with their arity
FUNCTIONS = {
    "exp": (sp.exp, 1), "log": (sp.log, 1), "sqrt": (sp.sqrt, 1),
    "sin": (sp.sin, 1), "cos": (sp.cos, 1), "tan": (sp.tan, 1),
    "tanh": (sp.tanh, 1), "sinh": (sp.sinh, 1), "cosh": (sp.cosh, 1),
    "atan": (sp.atan, 1),
}
NAMES = {"x": X, "y": Y, "pi": sp.pi}
MAX_LENGTH = LIMITS.max_expr_chars
MAX_NODES = LIMITS.max_expr_nodes
MAX_DEPTH = LIMITS.max_expr_depth
MAX_INT_EXPONENT = LIMITS.max_expr_power  # keeps 9**9**9 (and (x**12)**12**...) from being expanded
MAX_CONSTANT = LIMITS.max_expr_constant
MAX_DEGREE = LIMITS.max_expr_degree
MAX_DIGITS = LIMITS.max_expr_constant_digits
#: functions whose value at a constant grows like exp(|c|): the size of the result is predicted from c
_EXPONENTIAL = frozenset({"exp", "sinh", "cosh"})
#: points of the plane where J, grad J and Hess J must be real and finite (a refusal names the point)
PROBE = tuple((a, b) for a in (-3, -1, -0.5, 0, 0.5, 1, 3) for b in (-3, -1, -0.5, 0, 0.5, 1, 3)) + (
    (10, 10), (-10, 10), (10, -10), (-10, -10))

_BINOPS = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a ** b,
}


def parse_field_expr(text: str, *, source: str = "<field>") -> sp.Expr:
    """Parse ``text`` into a sympy expression in ``x`` and ``y``.

    Allowed: the names ``x``, ``y``, ``pi``; int and float literals; ``+ - * / **``; unary minus
    and plus; parentheses; calls of the functions in :data:`FUNCTIONS` with positional arguments.

    Raises
    ------
    InputError
        For anything else, naming the offending construct.
    """
    if not isinstance(text, str):
        raise InputError(f"field expression must be a string, got {type(text).__name__}", source=source)
    if len(text) > MAX_LENGTH:
        raise InputError(f"field expression longer than {MAX_LENGTH} characters", source=source)
    if not text.strip():
        raise InputError("field expression is empty", source=source)
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise InputError(f"field expression is not valid syntax ({exc.msg})", source=source) from None
    n_nodes = sum(1 for _ in ast.walk(tree))
    if n_nodes > MAX_NODES:
        raise InputError(f"field expression has more than {MAX_NODES} syntax nodes", source=source)
    depth = _depth(tree.body)
    if depth > MAX_DEPTH:
        raise InputError(f"field expression nested {depth} deep (limit {MAX_DEPTH})", source=source)
    expr = _build(tree.body, source)
    free = expr.free_symbols - {X, Y}
    if free:  # defensive: cannot happen with the whitelist above
        raise InputError(f"unexpected symbols {sorted(map(str, free))}", source=source)
    check_real_field(expr, source=source)
    return expr


def _depth(node: ast.AST) -> int:
    """Depth of the syntax tree, without recursion (the tree may be deep)."""
    best, stack = 0, [(node, 1)]
    while stack:
        n, d = stack.pop()
        best = max(best, d)
        stack.extend((c, d + 1) for c in ast.iter_child_nodes(n))
    return best


def degree_bound(expr: sp.Expr) -> float:
    """An upper bound of the polynomial degree, treating each function call as its argument's degree.

    Pow multiplies (base degree times |exponent|), Mul adds, Add takes the largest: ``((x**8 + 1)**8 + 1)**8``
    has bound 512 although no single exponent exceeds 8.
    """
    if expr.is_Number or not expr.free_symbols:
        return 0
    if expr.is_Symbol:
        return 1
    if expr.is_Pow:
        e = expr.exp
        k = abs(float(e)) if e.is_Number else MAX_DEGREE + 1
        return max(degree_bound(expr.base) * k, 1)
    if expr.is_Mul:
        return sum(degree_bound(a) for a in expr.args)
    return max(degree_bound(a) for a in expr.args)


def check_real_field(expr: sp.Expr, *, source: str = "<field>") -> None:
    """Refuse a J that is not a real, finite, twice differentiable function on the plane.

    Symbolic: no complex or infinite constants (``log(-1)``, ``x/0.0``), no power above the exponent limit
    after sympy combines nested powers, no constant above the size limit. Numeric: J, grad J and Hess J are
    real and finite in double precision at the points of :data:`PROBE` (a refusal names the point).
    """
    if expr.has(sp.zoo, sp.nan, sp.oo, -sp.oo, sp.I):
        raise InputError(f"field expression is not real-valued and finite ({sp.sstr(expr)[:60]})", source=source)
    for pw in expr.atoms(sp.Pow):
        e = pw.exp
        if e.is_Number and abs(float(e)) > MAX_INT_EXPONENT:
            raise InputError(f"power with exponent {e} exceeds {MAX_INT_EXPONENT}", source=source)
    deg = degree_bound(expr)
    if deg > MAX_DEGREE:
        raise InputError(f"field expression has degree bound {deg} (limit {MAX_DEGREE}): its derivatives would "
                         "not fit in memory", source=source)
    for num in expr.atoms(sp.Number):
        if abs(float(num)) > MAX_CONSTANT:
            raise InputError(f"constant {float(num):.3g} exceeds the limit {MAX_CONSTANT:g}", source=source)
    gx, gy = sp.diff(expr, X), sp.diff(expr, Y)
    parts = {"J": expr, "dJ/dx": gx, "dJ/dy": gy, "d2J/dx2": sp.diff(gx, X), "d2J/dxdy": sp.diff(gx, Y),
             "d2J/dy2": sp.diff(gy, Y)}
    for a, b in PROBE:
        for name, e in parts.items():
            v = e.evalf(15, subs={X: a, Y: b}) if e.free_symbols else e.evalf(15)
            re, im = v.as_real_imag()
            ok = v.is_number and im == 0 and re.is_finite and abs(float(re)) < 1e300
            if not ok:
                raise InputError(f"{name} is not real and finite at (x, y) = ({a:g}, {b:g}): J must be a real, "
                                 "twice differentiable function on the whole plane", source=source)


def _is_constant(e: sp.Expr) -> bool:
    return not e.free_symbols


def _number(c: sp.Expr) -> float:
    """The value of a constant already bounded by :func:`_bounded` (so its evaluation is cheap and finite)."""
    v = complex(c.evalf(20))
    return v.real if v.imag == 0 else abs(v)


def _digits(c: sp.Expr) -> float:
    """Decimal digits of the constant ``c``: of its numerator and denominator when it is an exact fraction,
    else the decimal exponent of its value (0 for zero)."""
    if c.is_Rational:
        return max(math.log10(abs(int(c.p))), math.log10(int(c.q))) if c != 0 else 0.0
    v = abs(_number(c))
    return abs(math.log10(v)) if v > 0 else 0.0


def _bound(digits: float, what: str, source: str) -> None:
    if not digits <= MAX_DIGITS:  # also NaN
        raise InputError(f"{_short(what)} would have about {min(digits, 1e300):.3g} digits (limit {MAX_DIGITS}): a "
                         "constant sub-expression is bounded before it is computed", source=source)


def _bounded(e: sp.Expr, source: str) -> sp.Expr:
    """``e``, refused when it is a constant of more than :data:`MAX_DIGITS` digits (its operands were bounded,
    so computing it was cheap; the bound keeps the next operation on it cheap too)."""
    if _is_constant(e) and not e.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
        _bound(_digits(e), f"the constant {e}", source)
    return e


def _short(text: str, n: int = 60) -> str:
    return text if len(text) <= n else text[: n - 1] + "…"


def _build(node: ast.AST, source: str) -> sp.Expr:
    if isinstance(node, ast.Constant):
        v = node.value
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise InputError(f"literal {v!r} is not a real number", source=source)
        if isinstance(v, float):
            if not math.isfinite(v):
                raise InputError("non-finite literal", source=source)
            return sp.Float(repr(v))
        if abs(v) > MAX_CONSTANT:
            raise InputError(f"integer literal exceeds the limit {MAX_CONSTANT:g}", source=source)
        return sp.Integer(v)
    if isinstance(node, ast.Name):
        if node.id in NAMES:
            return NAMES[node.id]
        raise InputError(f"unknown name {node.id!r} (allowed: x, y, pi and functions "
                         f"{', '.join(sorted(FUNCTIONS))})", source=source)
    if isinstance(node, ast.UnaryOp):
        operand = _build(node.operand, source)
        if isinstance(node.op, ast.USub):
            return -operand
        if isinstance(node.op, ast.UAdd):
            return operand
        raise InputError(f"operator {type(node.op).__name__} is not allowed", source=source)
    if isinstance(node, ast.BinOp):
        op = _BINOPS.get(type(node.op))
        if op is None:
            hint = " (use ** for powers)" if isinstance(node.op, ast.BitXor) else ""
            raise InputError(f"operator {type(node.op).__name__} is not allowed{hint}", source=source)
        left, right = _build(node.left, source), _build(node.right, source)
        if isinstance(node.op, ast.Pow) and right.is_Number and abs(float(right)) > MAX_INT_EXPONENT:
            raise InputError(f"exponent {right} exceeds {MAX_INT_EXPONENT}", source=source)
        if isinstance(node.op, ast.Div) and right == 0:
            raise InputError("division by zero", source=source)
        if isinstance(node.op, ast.Pow) and _is_constant(left) and _is_constant(right):
            _bound(abs(_number(right)) * _digits(left), f"the constant power ({left})**({right})", source)
        return _bounded(op(left, right), source)
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
            what = node.func.id if isinstance(node.func, ast.Name) else type(node.func).__name__
            raise InputError(f"call of {what!r} is not allowed (allowed: {', '.join(sorted(FUNCTIONS))})",
                             source=source)
        if node.keywords:
            raise InputError("keyword arguments are not allowed", source=source)
        fn, arity = FUNCTIONS[node.func.id]
        if len(node.args) != arity:
            raise InputError(f"{node.func.id} takes {arity} argument(s)", source=source)
        args = [_build(a, source) for a in node.args]
        if node.func.id in _EXPONENTIAL and _is_constant(args[0]):
            _bound(abs(_number(args[0])) / math.log(10), f"{node.func.id}({args[0]})", source)
        return _bounded(fn(*args), source)
    raise InputError(f"construct {type(node).__name__} is not allowed in a field expression", source=source)
