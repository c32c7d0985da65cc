"""Certificate of the repaired Theorem 2's potential: its only critical point in mu on (0, r) is mu = D* (e = 0).

For a per-edge potential p(e, mu; r) with e = mu - D* and D* held at a value in (0, r) (a saturated s_ij
keeps D* at its bound; any other fixed D* is covered too), write mu = r t and D* = r q, t, q in (0, 1):

    dp/dt = (t - q) R(t, q; r)                       (checked symbolically: dp/dt - (t - q) R == 0)

so dp/dmu = 0 on (0, r) only at mu = D* iff R has no zero there. The certificate proves R > 0 on the open
domain t in (0, 1), q in (q_lo, q_hi):

* R = N / D (sympy ``fraction``); D must be a constant times powers of t, 1 - t, r (positive there: a
  symbolic factor check);
* N affine in t (degree <= 1, checked): N > 0 on t in (0, 1) iff N(0, q) >= 0 and N(1, q) >= 0, not both
  0; each end is proved > 0 on the open q interval by :func:`proofs_numeric.core.interval.prove_factored` (its
  affine factors in q vanish only at excluded end points of q, the rest is proved on the closed box by arb);
* otherwise N > 0 is decided by arb branch-and-bound on a closed sub-box (t in [t_eps, 1 - t_eps]); a
  refutation (a point with R < 0) is a rigorous spurious critical point: R(q, q) > 0 (the minimum at e = 0)
  and R < 0 at the witness give a root of R between them (intermediate value theorem), which
  :func:`proofs_numeric.equilibria.root_causes.critical_points` then encloses and certifies at the witness's D*.

The q interval is the union of the admissible D* ranges over 0 < lambda <= ln(r/d_nom), divided by r:
(d_nom^2 / r^2, 1) -- or all of (0, 1) when r factors out of R (a scale-free potential).
"""
from __future__ import annotations

import math

import sympy as sp

from analysis.potential import POTENTIALS
from proofs_numeric.core.interval import (
    ArbExpr,
    BranchAndBoundOptions,
    ProofResult,
    Status,
    ball,
    combine_parts,
    precision,
    prove,
    prove_factored,
    refuted_by_check,
)
from proofs_numeric.equilibria.root_causes import critical_points

__all__ = ["CLAIM_ID", "critical_point_certificate"]

CLAIM_ID = "repair_thm2_barrier_critical_points"
TQ = sp.Symbol("t", positive=True)      #: mu / r
QQ = sp.Symbol("q", positive=True)      #: D* / r
RR = sp.Symbol("r", positive=True)
_DEFAULT_OPTIONS = BranchAndBoundOptions()


def _positive_product(expr: sp.Expr, allowed: dict, options: BranchAndBoundOptions, what: str) -> ProofResult:
    """expr = c * prod f_k^n_k with c > 0 and each f_k (up to sign) in ``allowed`` (positive on the domain)."""
    coeff, factors = sp.factor_list(sp.together(expr))
    sign = 1
    for f, n in factors:
        if f in allowed:
            continue
        if -f in allowed:
            sign *= (-1) ** int(n)
            continue
        return refuted_by_check(f"{what} > 0", f"factor {f} of {what} is not one of {sorted(map(str, allowed))}",
                                options)
    c = sp.nsimplify(sign * coeff)
    part = prove(c, {TQ: (0.5, 0.5)}, "> 0", options)   # a number: one point decides it
    return combine_parts(f"{what} = {sp.factor(expr)} > 0", (part,),
                         f"constant {c} > 0 times powers of {', '.join(sorted(map(str, allowed)))}, each > 0 on "
                         "the domain (symbolic factorisation)")


def _sign_of_factored(expr: sp.Expr) -> int:
    """Sign of c * prod f_k^n_k on the domain, counting a factor t - 1 (or mu - r) as negative."""
    coeff, factors = sp.factor_list(sp.together(expr))
    sign = 1 if coeff > 0 else -1
    for f, n in factors:
        if (-f) in (1 - TQ,):
            sign *= (-1) ** int(n)
    return sign


def _open_end_positive(expr: sp.Expr, q_open: tuple, others: dict, options: BranchAndBoundOptions) -> ProofResult:
    """expr(q, ...) > 0 for q in the open interval ``q_open``: affine factors of q that vanish at an end
    point of the interval are split off (prove_factored), the rest is proved on the closed box."""
    lo, hi = q_open
    _coeff, factors = sp.factor_list(sp.together(expr))
    split = []
    for f, n in factors:
        if f.free_symbols == {QQ} and sp.Poly(f, QQ).degree() == 1:
            a1, a0 = sp.Poly(f, QQ).all_coeffs()
            root = -a0 / a1
            if root in (sp.nsimplify(lo), sp.nsimplify(hi)):
                split += [(f if f.subs(QQ, sp.Rational((lo + hi) / 2)) > 0 else -f, QQ)] * int(n)
    box = {QQ: (lo, hi)} | others
    if not split:
        return prove(expr, box, "> 0", options)
    return prove_factored(expr, split, box, options)


def _grid_refutation(expr: sp.Expr, box: dict, options: BranchAndBoundOptions, n: int = 48) -> ProofResult | None:
    """A rigorous counterexample to expr > 0 from an n x n grid of point balls (arb), or None.

    Depth-first bisection can spend its budget on the wide enclosures near the excluded ends; a grid of
    exact points finds a sign change of a smooth N first. Each point's enclosure is rigorous."""
    (s1, (a1, b1)), (s2, (a2, b2)) = list(box.items())[:2]
    rest = {k: v for k, v in list(box.items())[2:]}
    f = ArbExpr(expr, (s1, s2) + tuple(rest))
    with precision(options.prec_bits):
        for i in range(n + 1):
            x = a1 + (b1 - a1) * i / n
            for j in range(n + 1):
                y = a2 + (b2 - a2) * j / n
                v = f([ball(x, x), ball(y, y)] + [ball(lo, hi) for lo, hi in rest.values()])
                if v.is_finite() and v < 0:
                    desc = tuple((str(k), lo, hi) for k, (lo, hi) in box.items())
                    return ProofResult(Status.REFUTED, f"{expr} > 0", desc, (i * (n + 1) + j + 1), 0, options,
                                       {str(s1): x, str(s2): y, "value": v.str(radius=True)},
                                       f"arb enclosure < 0 at a point of a {n + 1} x {n + 1} grid")
    return None


def _affine_route(n: sp.Expr, q_open: tuple, others: dict, options: BranchAndBoundOptions) -> ProofResult:
    ends = [sp.simplify(n.subs(TQ, v)) for v in (0, 1)]
    parts = tuple(_open_end_positive(e, q_open, others, options) for e in ends)
    return combine_parts(f"N = {sp.factor(n)} > 0 on t in (0, 1)", parts,
                         f"N is affine in t (checked: degree 1), N(0) = {ends[0]} > 0 and N(1) = {ends[1]} > 0 on "
                         f"q in ({q_open[0]:g}, {q_open[1]:g}) (open), so N > 0 strictly inside")


def critical_point_certificate(potential: str, *, r: float = 10.0, d_nom: float = 2.0, lam_max: float | None = None,
                               options: BranchAndBoundOptions = _DEFAULT_OPTIONS, t_eps: float = 1e-6) -> dict:
    """Prove (or refute) that dp/dmu vanishes on (0, r) only at mu = D*, for every D* in the admissible range.

    Returns a dict: ``result`` (ProofResult), ``domain`` (text), ``R`` (the factor), ``spurious`` (for a
    refutation: the certified critical points of p at the witness's D*, from root_causes.critical_points).
    """
    lam_max = math.log(r / d_nom) if lam_max is None else lam_max
    p = POTENTIALS[potential].p(RR * (TQ - QQ), RR * TQ, RR)
    g = sp.diff(p, TQ)
    rfac = sp.cancel(sp.together(g / (TQ - QQ)))
    claim = f"dp/dmu = 0 on 0 < mu < r only at mu = D* ({potential})"
    if sp.simplify(g - (TQ - QQ) * rfac) != 0:
        return {"result": refuted_by_check(claim, "dp/dt - (t - q) R did not simplify to 0", options),
                "domain": "", "R": str(rfac), "spurious": []}
    num, den = sp.fraction(sp.together(rfac))
    # positive powers of r in N (a dimensional prefactor) do not change the sign: divide them out
    rpow = sum(int(n) for f, n in sp.factor_list(num)[1] if f == RR)
    num = sp.cancel(num / RR ** rpow)
    if _sign_of_factored(den) < 0:          # R = N/D = (-N)/(-D): put the sign on N
        num, den = -num, -den
    scale_free = RR not in num.free_symbols
    q_open = (0.0, 1.0) if scale_free else (d_nom * math.exp(-lam_max) / r, min(1.0, d_nom * math.exp(lam_max) / r))
    others = {} if scale_free else {RR: (r, r)}
    den_part = _positive_product(den, {TQ, 1 - TQ, RR}, options, "D")
    if num.is_polynomial(TQ) and sp.Poly(sp.expand(num), TQ).degree() <= 1:
        num_part = _affine_route(sp.expand(num), q_open, others, options)
        tdom = "t in (0, 1) (open)"
    else:
        # no structural argument: arb on a closed sub-box (a proof there is stated for that box only)
        box = {TQ: (t_eps, 1 - t_eps), QQ: (q_open[0], q_open[1] * (1 - t_eps))} | others
        num_part = _grid_refutation(num, box, options) or prove(num, box, "> 0", options)
        tdom = f"t in [{t_eps:g}, {1 - t_eps:g}] (closed sub-box)"
    res = combine_parts(claim, (den_part, num_part),
                        f"mu = r t, D* = r q: dp/dt = (t - q) R, R = r^{rpow} N/D (identity checked; r > 0); R > 0 "
                        "on the domain")
    qdom = (f"q = D*/r in ({q_open[0]:g}, {q_open[1]:g})" + (" (all of (0, r): R is free of r)" if scale_free else
            f" = (d_nom e^-lambda_max, d_nom e^lambda_max)/r with r = {r:g}, d_nom = {d_nom:g}, "
            f"lambda_max = {lam_max:.6g}"))
    spurious = []
    if res.status is Status.REFUTED:
        w = res.witness
        D = float(w.get("q", q_open[0])) * r
        cps = critical_points(D, r, potential)
        spurious = [{"D_star": D, "mu_lo": c.lo, "mu_hi": c.hi, "e": c.e, "certified": c.certified, "how": c.how}
                    for c in cps.spurious]
    return {"result": res, "domain": f"mu = r t, {tdom}; {qdom}", "R": str(sp.factor(rfac)), "spurious": spurious,
            "scale_free": scale_free}
