"""Rigorous enclosures of sympy expressions over python-flint ``arb`` balls, and a branch-and-bound prover.

Evaluation walks the sympy tree once (:class:`ArbExpr` compiles it into a tape of arb operations, one
per distinct node) and never sympifies or evals text. Every operation is an arb operation, so the
result ball contains the exact value of the expression at every point of the box (the sqrt exception
is documented in :class:`ArbExpr`).

:func:`prove` decides ``expr REL c`` on a closed box by bisection. Claims that enclosures cannot decide
by themselves (an equality at an interior point, a zero at an open end of the domain, an unbounded
variable) are handled by checked arguments built on :func:`prove`:

* :func:`prove_quotient` -- ``f(x)/x REL c`` where f(0) = 0: on sub-boxes containing x = 0 the quotient
  is enclosed by f'(box) (mean value theorem; f(0) = 0 is checked symbolically).
* :func:`prove_tail` -- ``f > 0`` (or ``< 0``) on an unbounded ray, by a change of variable onto
  t in (0, 1] and a symbolic split f = t^k N / (t^m D) with N, D proved sign-definite on [0, 1].
* :func:`prove_factored` -- ``expr > 0`` on an open box, as affine factors vanishing only at
  excluded end points times a remainder proved on the closed box.
"""
from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from enum import Enum
from fractions import Fraction

import flint
import sympy as sp
from flint import arb, fmpq

from flexflock_base.errors import InvalidArgument
from flexflock_base.settings import settings_type

# --------------------------------------------------------------------------------------------------
# evaluation


def _number(expr: sp.Expr) -> arb:
    """A ball containing the exact value of a sympy number (Floats are taken as the binary they hold)."""
    if isinstance(expr, sp.Integer):
        return arb(fmpq(int(expr.p), 1))
    if isinstance(expr, sp.Rational):
        return arb(fmpq(int(expr.p), int(expr.q)))
    if isinstance(expr, sp.Float):
        q = Fraction(sp.Rational(expr).p, sp.Rational(expr).q)  # exact: a Float is a binary fraction
        return arb(fmpq(q.numerator, q.denominator))
    raise InvalidArgument(f"unsupported number {expr!r}")


def _mul_pow(x: arb, n: int) -> arb:
    """x**n by repeated multiplication (n >= 1; x a near-point ball, so no dependency blow-up)."""
    result, base = arb(1), x
    while n:
        if n & 1:
            result = result * base
        base = base * base
        n >>= 1
    return result


def int_pow(x: arb, n: int) -> arb:
    """x**n for an integer n, tight on balls containing 0 (arb's own ``**`` returns nan there)."""
    if n == 0:
        return arb(1)
    if n < 0:
        return 1 / int_pow(x, -n)
    if n == 1 or x.is_exact():
        return _mul_pow(x, n)
    if n % 2 == 0:  # even power: monotone in |x|
        return arb.union(_mul_pow(x.abs_lower(), n), _mul_pow(x.abs_upper(), n))
    return arb.union(_mul_pow(x.lower(), n), _mul_pow(x.upper(), n))  # odd power: monotone


def _sqrt(x: arb) -> arb:
    # sqrt of the nonnegative part: a ball [0, h] built by arb always dips below 0 by rounding of its
    # radius, and sqrt is continuous at 0, so this encloses sqrt wherever sqrt is real-defined.
    return x.nonnegative_part().sqrt() if x.upper() >= 0 else arb.nan()


def _pow_op(exponent: sp.Expr) -> Callable[[arb, arb], arb]:
    if isinstance(exponent, sp.Integer):
        n = int(exponent)
        return lambda b, _e: int_pow(b, n)
    if isinstance(exponent, sp.Rational) and exponent.q == 2:
        n = int(exponent.p)
        return lambda b, _e: int_pow(_sqrt(b), n)
    return lambda b, e: (e * b.log()).exp()  # general power: defined for b > 0 only


_FUNCTIONS: dict[type, Callable[[arb], arb]] = {
    sp.exp: arb.exp, sp.log: arb.log, sp.tanh: arb.tanh, sp.sinh: arb.sinh, sp.cosh: arb.cosh,
    sp.sin: arb.sin, sp.cos: arb.cos, sp.tan: arb.tan, sp.atan: arb.atan, sp.atanh: arb.atanh,
    sp.Abs: abs,
}
_CONSTANTS: dict[type, Callable[[], arb]] = {type(sp.pi): arb.pi, type(sp.E): arb.const_e}


def _sum(*xs: arb) -> arb:
    total = xs[0]
    for x in xs[1:]:
        total = total + x
    return total


def _prod(*xs: arb) -> arb:
    total = xs[0]
    for x in xs[1:]:
        total = total * x
    return total


class ArbExpr:
    """A sympy expression compiled into a tape of arb operations over the given symbols.

    Parameters
    ----------
    expr : sympy.Expr
    symbols : sequence of sympy.Symbol
        Order of the balls passed to :meth:`__call__`.

    Notes
    -----
    Supported nodes: Add, Mul, Pow (integer, half-integer and general exponents), exp, log, tanh,
    sinh, cosh, sin, cos, tan, atan, atanh, Abs, Integer, Rational, Float, pi, E, the given symbols.
    sqrt is applied to the nonnegative part of its argument (see :func:`_sqrt`); any other domain
    violation (log of a ball touching 0, division by a ball containing 0) gives a non-finite ball.
    """

    def __init__(self, expr: sp.Expr, symbols: Sequence[sp.Symbol]):
        self.expr = sp.sympify(expr) if isinstance(expr, (int, float)) else expr
        self.symbols = tuple(symbols)
        index = {s: i for i, s in enumerate(self.symbols)}
        missing = self.expr.free_symbols - set(index)
        if missing:
            raise InvalidArgument(f"symbols {sorted(map(str, missing))} have no interval in the box")
        # (leaf, fn, args): a leaf's fn maps the input balls to a ball, a node's fn maps child values
        self._tape: list[tuple[bool, Callable, tuple[int, ...]]] = []
        self._slots: dict[sp.Basic, int] = {}
        self._out = self._compile(self.expr, index)

    def _emit(self, node: sp.Basic, op: Callable, args: tuple[int, ...] | None) -> int:
        self._tape.append((args is None, op, args or ()))
        self._slots[node] = len(self._tape) - 1
        return self._slots[node]

    def _compile(self, node: sp.Basic, index: dict) -> int:
        # iterative post-order walk so that deep trees do not hit the recursion limit
        stack = [(node, False)]
        while stack:
            n, ready = stack.pop()
            if n in self._slots:
                continue
            if n.is_Symbol:
                i = index[n]
                self._emit(n, lambda env, i=i: env[i], None)
                continue
            if n.is_Number:
                value = _number(n)
                self._emit(n, lambda env, v=value: v, None)
                continue
            if type(n) in _CONSTANTS:
                value = _CONSTANTS[type(n)]()
                self._emit(n, lambda env, v=value: v, None)
                continue
            if not ready:
                stack.append((n, True))
                stack.extend((a, False) for a in n.args if a not in self._slots)
                continue
            args = tuple(self._slots[a] for a in n.args)
            if n.is_Add:
                op = _sum
            elif n.is_Mul:
                op = _prod
            elif n.is_Pow:
                op = _pow_op(n.exp)
            elif type(n) in _FUNCTIONS:
                op = _FUNCTIONS[type(n)]
            else:
                raise InvalidArgument(f"unsupported expression node {type(n).__name__}: {n}")
            self._emit(n, op, args)
        return self._slots[node]

    def __call__(self, balls: Sequence[arb]) -> arb:
        values: list[arb] = []
        for leaf, op, args in self._tape:
            values.append(op(balls) if leaf else op(*(values[a] for a in args)))
        return values[self._out]


@contextmanager
def precision(bits: int):
    """Set flint's working precision for the block (flint's context is global)."""
    old = flint.ctx.prec
    flint.ctx.prec = bits
    try:
        yield
    finally:
        flint.ctx.prec = old


def _to_arb(v: float) -> arb:
    return arb(fmpq(*Fraction(v).as_integer_ratio()))


def ball(lo: float, hi: float) -> arb:
    """A ball containing the closed interval [lo, hi] (a point ball when lo == hi)."""
    if lo == hi:
        return _to_arb(lo)
    return arb.union(_to_arb(lo), _to_arb(hi))


def enclose(expr: sp.Expr, box: Mapping[sp.Symbol, tuple[float, float]], prec_bits: int = 64) -> arb:
    """One enclosure of ``expr`` over ``box`` (no bisection)."""
    symbols = tuple(box)
    with precision(prec_bits):
        return ArbExpr(expr, symbols)([ball(*box[s]) for s in symbols])


# --------------------------------------------------------------------------------------------------
# relations and results

_RELATION = re.compile(r"^\s*(>=|<=|>|<)\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*$")

#: op -> (holds on the whole enclosure y vs c, fails on the whole enclosure)
_DECIDE: dict[str, tuple[Callable[[arb, arb], bool], Callable[[arb, arb], bool]]] = {
    ">": (lambda y, c: y > c, lambda y, c: y <= c),
    ">=": (lambda y, c: y >= c, lambda y, c: y < c),
    "<": (lambda y, c: y < c, lambda y, c: y >= c),
    "<=": (lambda y, c: y <= c, lambda y, c: y > c),
}


@dataclass(frozen=True)
class Relation:
    """``expr OP value``; parsed from text like ``"> 0"`` or ``"<= 2.5"`` (a regex, never eval)."""

    op: str
    value: Fraction

    @staticmethod
    def parse(text: str | Relation) -> Relation:
        if isinstance(text, Relation):
            return text
        m = _RELATION.match(text)
        if not m:
            raise InvalidArgument(f"relation {text!r}: expected OP NUMBER with OP in >, >=, <, <=")
        return Relation(m.group(1), Fraction(m.group(2)))

    def __str__(self) -> str:
        return f"{self.op} {self.value}"


class Status(str, Enum):
    PROVED = "proved"
    REFUTED = "refuted"
    UNDECIDED = "undecided"


@settings_type("branch_and_bound_default")
@dataclass(frozen=True)
class BranchAndBoundOptions:
    """Budget of :func:`prove`.

    Attributes
    ----------
    max_boxes : int
        Sub-boxes evaluated before giving up (the undecided ones are reported).
    max_depth : int
        Bisections along one branch; a box still undecided at this depth stays undecided.
    prec_bits : int
        arb working precision.
    """

    max_boxes: int = 20_000
    max_depth: int = 40
    prec_bits: int = 64


@dataclass(frozen=True)
class ProofResult:
    """Outcome of a prover.

    Attributes
    ----------
    status : Status
    claim : str
        What was decided, e.g. ``"exp(x) > 0"``.
    box : tuple of (name, lo, hi)
        The closed box (or, for composite arguments, a description of the domain in ``argument``).
    boxes : int
        Sub-boxes evaluated (summed over parts).
    undecided_boxes : int
        Sub-boxes left undecided when the budget ran out.
    options : BranchAndBoundOptions
    witness : dict
        For REFUTED: the point (name -> float) and the enclosure of the expression there (``"value"``).
    argument : str
        For composite proofs: the checked argument, in words.
    parts : tuple of ProofResult
    """

    status: Status
    claim: str
    box: tuple
    boxes: int
    undecided_boxes: int
    options: BranchAndBoundOptions
    witness: dict = field(default_factory=dict)
    argument: str = ""
    parts: tuple = ()

    @property
    def proved(self) -> bool:
        return self.status is Status.PROVED

    def summary(self) -> str:
        text = f"{self.status.value}: {self.claim} ({self.boxes} boxes"
        if self.undecided_boxes:
            text += f", {self.undecided_boxes} undecided"
        return text + f", {self.options.prec_bits} bits)"


def combine_parts(claim: str, parts: Sequence[ProofResult], argument: str, box: tuple = ()) -> ProofResult:
    """A composite result: proved iff every part is; refuted if one part is refuted."""
    statuses = {p.status for p in parts}
    status = (Status.REFUTED if Status.REFUTED in statuses else
              Status.PROVED if statuses == {Status.PROVED} else Status.UNDECIDED)
    witness = next((p.witness for p in parts if p.status is Status.REFUTED), {})
    options = parts[0].options if parts else BranchAndBoundOptions()
    return ProofResult(status, claim, box, sum(p.boxes for p in parts),
                       sum(p.undecided_boxes for p in parts), options, witness, argument, tuple(parts))


def refuted_by_check(claim: str, problem: str, options: BranchAndBoundOptions) -> ProofResult:
    """A symbolic precondition of an argument failed: the argument does not apply (undecided)."""
    return ProofResult(Status.UNDECIDED, claim, (), 0, 0, options, argument=f"precondition failed: {problem}")


# --------------------------------------------------------------------------------------------------
# branch and bound

Box = tuple  # tuple of (lo, hi) floats, in the order of the prover's symbols
Enclosure = Callable[[Box], arb]


def _normalise_box(box: Mapping[sp.Symbol, tuple[float, float]]) -> tuple[tuple, Box]:
    symbols, bounds = [], []
    for s, (lo, hi) in box.items():
        lo, hi = float(lo), float(hi)
        if not lo <= hi:
            raise InvalidArgument(f"box: {s} has lo {lo} > hi {hi}")
        symbols.append(s)
        bounds.append((lo, hi))
    return tuple(symbols), tuple(bounds)


def _bisect(b: Box) -> tuple[Box, Box] | None:
    k = max(range(len(b)), key=lambda i: b[i][1] - b[i][0])
    lo, hi = b[k]
    mid = lo + (hi - lo) / 2
    if not lo < mid < hi:
        return None  # at float resolution: the box cannot be split further
    left, right = list(b), list(b)
    left[k], right[k] = (lo, mid), (mid, hi)
    return tuple(left), tuple(right)


def branch_and_bound(enclosure: Enclosure, bounds: Box, relation: Relation, options: BranchAndBoundOptions,
                     claim: str, names: Sequence[str]) -> ProofResult:
    """Decide ``f REL c`` on the box ``bounds`` given an enclosure function of sub-boxes.

    A sub-box is settled when its enclosure lies entirely on the right side of c; when it lies entirely
    on the wrong side, or the enclosure at the sub-box's midpoint (a point ball) does, that point is a
    rigorous counterexample.
    """
    holds, fails = _DECIDE[relation.op]
    c = arb(fmpq(relation.value.numerator, relation.value.denominator))
    stack: list[tuple[Box, int]] = [(bounds, 0)]
    evaluated = undecided = 0
    box_desc = tuple((n, lo, hi) for n, (lo, hi) in zip(names, bounds))

    def refuted(point: Box, value: arb) -> ProofResult:
        witness = {n: lo for n, (lo, _) in zip(names, point)} | {"value": value.str(radius=True)}
        return ProofResult(Status.REFUTED, claim, box_desc, evaluated, undecided, options, witness)

    with precision(options.prec_bits):
        while stack:
            if evaluated >= options.max_boxes:
                undecided += len(stack)
                break
            b, depth = stack.pop()
            evaluated += 1
            y = enclosure(b)
            if y.is_finite() and holds(y, c):
                continue
            if y.is_finite() and fails(y, c) and all(lo == hi for lo, hi in b):
                return refuted(b, y)
            point = tuple((m, m) for m in (lo + (hi - lo) / 2 for lo, hi in b))
            yp = enclosure(point)
            if yp.is_finite() and fails(yp, c):
                return refuted(point, yp)
            halves = _bisect(b) if depth < options.max_depth else None
            if halves is None:
                undecided += 1
                continue
            stack.extend((h, depth + 1) for h in halves)
    status = Status.UNDECIDED if undecided else Status.PROVED
    return ProofResult(status, claim, box_desc, evaluated, undecided, options)


def prove(expr: sp.Expr, box: Mapping[sp.Symbol, tuple[float, float]], relation: str | Relation,
          options: BranchAndBoundOptions = BranchAndBoundOptions()) -> ProofResult:
    """Decide ``expr REL c`` for every point of the closed box.

    Parameters
    ----------
    expr : sympy.Expr
    box : mapping symbol -> (lo, hi)
        Closed intervals (floats are exact binaries: the box is exactly what is reported).
    relation : str or Relation
        ``"> 0"``, ``">= 0"``, ``"< 2.5"``, ...
    options : BranchAndBoundOptions
    """
    rel = Relation.parse(relation)
    symbols, bounds = _normalise_box(box)
    with precision(options.prec_bits):
        f = ArbExpr(expr, symbols)
    return branch_and_bound(lambda b: f([ball(lo, hi) for lo, hi in b]), bounds, rel, options,
                            f"{expr} {rel}", [str(s) for s in symbols])


# --------------------------------------------------------------------------------------------------
# checked arguments for what plain enclosures cannot decide

T = sp.Symbol("t", nonnegative=True)  #: the compactified variable of the tail maps

#: ray maps onto t in (0, 1]: (direction, a, t) -> x, covering [a, oo) for direction +1, (-oo, -a] for -1
TAIL_MAPS: dict[str, Callable[[int, float, sp.Symbol], sp.Expr]] = {
    "exp": lambda sgn, a, t: sgn * (sp.nsimplify(a) - sp.log(t)),   # for exponential-type functions
    "inverse": lambda sgn, a, t: sgn * sp.nsimplify(a) / t,          # for rational / polynomial growth
}
_MAX_T_POWER = 8


def _is_zero(expr: sp.Expr) -> bool:
    return sp.simplify(expr) == 0


def _closed(box: Mapping) -> str:
    return " x ".join(f"{s} in [{lo:g}, {hi:g}]" for s, (lo, hi) in box.items())


def prove_quotient(f: sp.Expr, x: sp.Symbol, box: Mapping[sp.Symbol, tuple[float, float]],
                   relation: str | Relation, options: BranchAndBoundOptions = BranchAndBoundOptions()) -> ProofResult:
    """Decide ``f/x REL c`` for x != 0 on the box, where f(0, .) = 0 identically (checked).

    On sub-boxes whose x-interval contains 0, f/x is enclosed by df/dx over the sub-box: by the mean
    value theorem f(x) = f(0) + x f'(xi) with xi between 0 and x, hence in the (convex) sub-box.
    Elsewhere f/x is enclosed directly. f must be C^1 in x on the box (true for the analytic
    expressions used here wherever they are finite). A witness at x = 0 is the value of the
    continuous extension f'(0); by continuity nearby x != 0 fail a strict relation too.
    """
    rel = Relation.parse(relation)
    claim = f"({f})/{x} {rel} for {x} != 0"
    if not _is_zero(f.subs(x, 0)):
        return refuted_by_check(claim, f"f({x}=0) is not identically 0", options)
    symbols, bounds = _normalise_box(box)
    k = symbols.index(x)
    with precision(options.prec_bits):
        quotient, slope = ArbExpr(f / x, symbols), ArbExpr(sp.diff(f, x), symbols)

    def enclosure(b: Box) -> arb:
        balls = [ball(lo, hi) for lo, hi in b]
        return slope(balls) if b[k][0] <= 0 <= b[k][1] else quotient(balls)

    res = branch_and_bound(enclosure, bounds, rel, options, claim, [str(s) for s in symbols])
    argument = (f"f({x}=0) = 0 checked symbolically; on sub-boxes containing {x} = 0, f/{x} is enclosed "
                f"by df/d{x} (mean value theorem), elsewhere by f/{x}; box {_closed(box)}")
    return ProofResult(res.status, claim, res.box, res.boxes, res.undecided_boxes, options, res.witness,
                       argument)


def _strip_t(p: sp.Expr) -> tuple[sp.Expr, int]:
    k = 0
    while k < _MAX_T_POWER and _is_zero(p.subs(T, 0)):
        p, k = sp.cancel(p / T), k + 1
    return p, k


def prove_tail(f: sp.Expr, x: sp.Symbol, a: float, direction: int, sign: int,
               others: Mapping[sp.Symbol, tuple[float, float]] | None = None, tail_map: str = "exp",
               options: BranchAndBoundOptions = BranchAndBoundOptions()) -> ProofResult:
    """Prove ``sign * f > 0`` on the ray x >= a (direction +1) or x <= -a (direction -1), a > 0.

    The ray is mapped onto t in (0, 1] by :data:`TAIL_MAPS` (a bijection); sympy rewrites f(x(t)) as
    t^k N(t) / D(t) (the identity is re-checked by simplification) with N, D finite on the closed
    t-interval [0, 1]; then N and D are proved sign-definite on [0, 1] x others by :func:`prove`, and
    t^k > 0 on (0, 1].
    """
    others = dict(others or {})
    ray = f"{x} >= {a:g}" if direction > 0 else f"{x} <= {-a:g}"
    claim = f"{'' if sign > 0 else '-'}({f}) > 0 on {ray}"
    if a <= 0 or tail_map not in TAIL_MAPS:
        raise InvalidArgument(f"prove_tail: need a > 0 and tail_map in {sorted(TAIL_MAPS)}")
    ft = sp.simplify(f.subs(x, TAIL_MAPS[tail_map](direction, a, T)).rewrite(sp.exp))
    num, den = sp.fraction(sp.together(ft))
    (n_core, kn), (d_core, kd) = _strip_t(num), _strip_t(den)
    if not _is_zero(ft - T ** (kn - kd) * n_core / d_core):
        return refuted_by_check(claim, "tail rewrite identity did not simplify to 0", options)
    box = {T: (0.0, 1.0)} | others
    # D's sign at one point fixes which signs N and D must have
    probe = enclose(d_core, {s: (lo + (hi - lo) / 2,) * 2 for s, (lo, hi) in box.items()}, options.prec_bits)
    d_sign = 1 if probe > 0 else -1
    rel = lambda s: "> 0" if s > 0 else "< 0"
    parts = (prove(n_core, box, rel(sign * d_sign), options), prove(d_core, box, rel(d_sign), options))
    argument = (f"{x} = {TAIL_MAPS[tail_map](direction, a, T)} maps t in (0, 1] onto {ray}; "
                f"f = t^{kn - kd} * N/D with N = {n_core}, D = {d_core} sign-definite on {_closed(box)}")
    return combine_parts(claim, parts, argument)


def prove_sign_matches(f: sp.Expr, x: sp.Symbol, others: Mapping[sp.Symbol, tuple[float, float]] | None = None,
                       a: float = 4.0, tail_map: str = "exp",
                       options: BranchAndBoundOptions = BranchAndBoundOptions()) -> ProofResult:
    """Prove sign(f) = sign(x) for every real x (f(0) = 0 and f/x > 0 for x != 0), others in a closed box.

    If f/x does not depend on x (f = x q) it suffices that q > 0 on the box of the others. Otherwise:
    f/x > 0 on [-a, a] (:func:`prove_quotient`), f > 0 on x >= a and f < 0 on x <= -a (:func:`prove_tail`).
    """
    others = dict(others or {})
    claim = f"sign({f}) = sign({x}) for all real {x}"
    q = sp.cancel(f / x)
    if x not in q.free_symbols:
        if not _is_zero(f - x * q):
            return refuted_by_check(claim, "f - x q did not simplify to 0", options)
        if not others:
            parts = (prove(q, {x: (1.0, 1.0)}, "> 0", options),)  # q is a number: one point decides it
        else:
            parts = (prove(q, others, "> 0", options),)
        return combine_parts(claim, parts, f"f = {x} * q with q = {q} free of {x}; q > 0 on "
                                           f"{_closed(others) or 'R'}")
    parts = (prove_quotient(f, x, {x: (-a, a)} | others, "> 0", options),
             prove_tail(f, x, a, +1, +1, others, tail_map, options),
             prove_tail(f, x, a, -1, -1, others, tail_map, options))
    return combine_parts(claim, parts, f"f/{x} > 0 on |{x}| <= {a:g} (mean value enclosure), f > 0 on "
                                       f"{x} >= {a:g}, f < 0 on {x} <= {-a:g} (tail maps)")


def _affine_positive_open(factor: sp.Expr, var: sp.Symbol, lo: float, hi: float) -> str | None:
    """None if the affine ``factor`` of ``var`` is > 0 on the open (lo, hi), else the reason it is not."""
    if not factor.free_symbols <= {var}:
        return f"factor {factor} depends on more than {var}"
    poly = sp.Poly(factor, var)
    if poly.degree() != 1:
        return f"factor {factor} is not affine in {var}"
    at_lo, at_hi = factor.subs(var, sp.Rational(lo)), factor.subs(var, sp.Rational(hi))
    # an affine function nonnegative at both ends and not zero at both is positive strictly inside
    if not (at_lo >= 0 and at_hi >= 0 and (at_lo > 0 or at_hi > 0)):
        return f"factor {factor} is not positive on ({lo:g}, {hi:g})"
    return None


def prove_factored(expr: sp.Expr, factors: Sequence[tuple[sp.Expr, sp.Symbol]],
                   box: Mapping[sp.Symbol, tuple[float, float]], options: BranchAndBoundOptions = BranchAndBoundOptions()
                   ) -> ProofResult:
    """Prove ``expr > 0`` on the box with the end points where the affine factors vanish excluded.

    expr = (prod of factors) * rest is checked symbolically; each factor is affine in one variable
    and positive on the open interval of that variable; rest > 0 is proved on the closed box.
    """
    claim = f"{expr} > 0 (factors {[str(fc) for fc, _ in factors]} vanish only at excluded end points)"
    product = sp.Mul(*[fc for fc, _ in factors])
    rest = sp.cancel(sp.simplify(expr / product))
    if not _is_zero(expr - product * rest):
        return refuted_by_check(claim, "expr - factors * rest did not simplify to 0", options)
    for fc, var in factors:
        problem = _affine_positive_open(fc, var, *box[var])
        if problem:
            return refuted_by_check(claim, problem, options)
    part = prove(rest, box, "> 0", options)
    return combine_parts(claim, (part,), f"expr = {product} * ({rest}); affine factors > 0 on the open "
                                         f"intervals; rest > 0 on the closed box {_closed(box)}")


def prove_positive_on_line(f: sp.Expr, x: sp.Symbol, others: Mapping[sp.Symbol, tuple[float, float]] | None = None,
                           a: float = 4.0, tail_map: str = "exp",
                           options: BranchAndBoundOptions = BranchAndBoundOptions()) -> ProofResult:
    """Prove f > 0 for every real x (others in a closed box): [-a, a] by :func:`prove`, the two rays
    by :func:`prove_tail`."""
    others = dict(others or {})
    parts = (prove(f, {x: (-a, a)} | others, "> 0", options),
             prove_tail(f, x, a, +1, +1, others, tail_map, options),
             prove_tail(f, x, a, -1, +1, others, tail_map, options))
    return combine_parts(f"{f} > 0 for all real {x}", parts,
                         f"|{x}| <= {a:g} by enclosure, |{x}| >= {a:g} by the {tail_map!r} tail map")
