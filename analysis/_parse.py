"""Whitelist parser for user field expressions J(x, y).

User text is data: it is parsed with :func:`ast.parse` (which only builds a syntax tree and runs
nothing) and every node is checked against a whitelist before a sympy tree is built by hand.
``eval``, ``exec``, ``sympify`` and ``parse_expr`` are never called on user text.
"""
from __future__ import annotations

import ast

import sympy as sp

from flexflock_base.errors import InputError

X, Y = sp.symbols("x y", real=True)

#: functions a field expression may call, with their arity
FUNCTIONS = {
    "exp": (sp.exp, 1), "log": (sp.log, 1), "sqrt": (sp.sqrt, 1),
    "sin": (sp.sin, 1), "cos": (sp.cos, 1), "tan": (sp.tan, 1),
    "tanh": (sp.tanh, 1), "sinh": (sp.sinh, 1), "cosh": (sp.cosh, 1),
    "atan": (sp.atan, 1),
}
NAMES = {"x": X, "y": Y, "pi": sp.pi}
MAX_LENGTH = 2000
MAX_NODES = 500
MAX_INT_EXPONENT = 64  # keeps 9**9**9 from being expanded by sympy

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
    expr = _build(tree.body, source)
    free = expr.free_symbols - {X, Y}
    if free:  # defensive: cannot happen with the whitelist above
        raise InputError(f"unexpected symbols {sorted(map(str, free))}", source=source)
    return expr


def _build(node: ast.AST, source: str) -> sp.Expr:
    if isinstance(node, ast.Constant):
        v = node.value
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise InputError(f"literal {v!r} is not a real number", source=source)
        if isinstance(v, float):
            if v != v or v in (float("inf"), float("-inf")):
                raise InputError("non-finite literal", source=source)
            return sp.Float(repr(v))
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
        return op(left, right)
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
        return fn(*[_build(a, source) for a in node.args])
    raise InputError(f"construct {type(node).__name__} is not allowed in a field expression", source=source)
