"""Symbolic proofs of printed identities by their structure, valid for every graph.

A link ``A = B`` of a printed equation is proved on one generic edge (:class:`analysis.generic.GenericPair`)
instead of on the expanded expression of a small graph:

* per-pair sides: the identity of the summands for a generic ordered pair (i, j);
* per-agent sides: the identity for a generic agent with G_i = dP_i/dX_i opaque; when the difference is
  linear in G_i and the other side sums over neighbours, G_i = sum_{j in N_i} dp_ij/dX_i is expanded and the
  identity is checked per neighbour;
* sums: both sides in the normal form ``sum_{edges} U + sum_{agents} A`` of :mod:`analysis.terms`; the
  differences dU (one generic edge) and dA (one generic agent) must vanish. When dA does not vanish but is a
  polynomial in the opaque G_i, it is written as ``G_i . W_i`` (Euler's identity for each homogeneous part)
  and moved into the edge terms by ``sum_i G_i . W_i = sum_{ordered (i,j)} (dp_ij/dX_i) . W_i`` (the
  definition of G_i); then ``dU + F_ab . W_a + F_ba . W_b`` must vanish on the generic edge.

Every step is exact for all values of the opaque symbols, so a proof here is a proof for every graph,
every degree and every C^2 field. Failure means "not shown" (the caller falls back to graph instances); it
is never evidence of inequality.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.polys.polyerrors import PolynomialError

from .generic import (
    ANY_INPUTS,
    CLOSED_LOOP,
    LEVEL_SCOPE,
    LEVELS,
    GenericPair,
    canonical_zero,
    numerically_nonzero,
)
from .terms import Lin, PerAgent, PerPair, edge_term_is_local


@dataclass(frozen=True)
class StructuralResult:
    """Outcome of one link: ``proved`` with the proof ``method``, else the ``reason`` it was not shown."""

    proved: bool
    method: str = ""
    reason: str = ""


def _vec(x):
    return tuple(x) if isinstance(x, (tuple, list)) else (x,)


def _all_zero(exprs) -> bool:
    return all(canonical_zero(e) for e in exprs)


def _pair(a: PerPair, b: PerPair, ctx) -> StructuralResult | None:
    da, db = _vec(a.f(ctx, 0, 1)), _vec(b.f(ctx, 0, 1))
    if len(da) != len(db):
        return None
    if _all_zero(x - y for x, y in zip(da, db)):
        return StructuralResult(True, f"symbolic proof for one edge (i, j) of an arbitrary graph, "
                                      f"{LEVEL_SCOPE[ctx.level]}")
    return None


def _split_linear(expr, gens):
    """(coefficients c with expr = c . gens) when ``expr`` is homogeneous linear in ``gens``, else None."""
    expr = sp.expand(expr)
    coeffs = [sp.diff(expr, g) for g in gens]
    if any(c.has(*gens) for c in coeffs):
        return None
    if sp.expand(expr - sum(c * g for c, g in zip(coeffs, gens))) != 0:
        return None
    return coeffs


def _agent(a: PerAgent, b: PerAgent, ctx) -> StructuralResult | None:
    own = [_vec(s.f(ctx, 0)) if s.f is not None else None for s in (a, b)]
    nbr = [_vec(s.nsum(ctx, 0, 1)) if s.nsum is not None else None for s in (a, b)]
    width = {len(v) for v in own + nbr if v is not None}
    if len(width) != 1:
        return None
    (w,) = width
    zero = (sp.Integer(0),) * w
    d_own = [x - y for x, y in zip(own[0] or zero, own[1] or zero)]
    d_nbr = [x - y for x, y in zip(nbr[0] or zero, nbr[1] or zero)]
    scope = LEVEL_SCOPE[ctx.level]
    if _all_zero(d_own) and _all_zero(d_nbr):
        who = "one agent i" if a.nsum is None and b.nsum is None else "one agent i and each neighbour j"
        return StructuralResult(True, f"symbolic proof for {who} of an arbitrary graph, {scope}")
    # d_own linear in G_0: d_own(G_0) = sum_j d_own(dp_0j/dX_0), so each neighbour's share must cancel d_nbr
    F = ctx.edge("F", 0, 1)
    shares = []
    for comp in d_own:
        c = _split_linear(comp, ctx.G[0])
        if c is None or not all(ctx.agent_only(x) for x in c):
            return None
        shares.append(c[0] * F[0] + c[1] * F[1])
    if _all_zero(s + dn for s, dn in zip(shares, d_nbr)):
        return StructuralResult(True, "symbolic proof for each neighbour j, with dP_i/dX_i written as the sum "
                                      f"over j in N_i of dp_ij/dX_i, arbitrary graph, {scope}")
    return None


def _euler_w(dA, gens):
    """W with dA = gens . W for a polynomial ``dA`` in ``gens`` without constant part, else None."""
    try:
        poly = sp.Poly(sp.expand(dA), *gens)
    except PolynomialError:  # not a polynomial in G_i (PolificationFailed is a subclass)
        return None
    if any(c.has(*gens) for c in poly.coeffs()):
        return None
    by_degree: dict = {}
    for monom, coeff in poly.terms():
        m = sum(monom)
        by_degree[m] = by_degree.get(m, 0) + coeff * sp.Mul(*[g**k for g, k in zip(gens, monom)])
    if 0 in by_degree and not canonical_zero(by_degree[0]):
        return None
    W = [sum((sp.diff(part, g) / m for m, part in by_degree.items() if m > 0), sp.Integer(0)) for g in gens]
    if sp.expand(sum(g * w for g, w in zip(gens, W)) - (dA - by_degree.get(0, 0))) != 0:
        return None  # cannot happen for a polynomial; checked so that the rule is never misapplied
    return W


def _sums(a: Lin, b: Lin, ctx, conv) -> StructuralResult | None:
    ua, aa = a.formal(ctx, conv)
    ub, ab = b.formal(ctx, conv)
    dU, dA = ua - ub, aa - ab
    scope = LEVEL_SCOPE[ctx.level]
    if canonical_zero(dA) and canonical_zero(dU):
        return StructuralResult(True, "symbolic proof: both sides, written as a sum over edges plus a sum over "
                                      f"agents, agree term by term, arbitrary graph, {scope}")
    W = _euler_w(dA, ctx.G[0])
    if W is None:
        return None
    if not all(ctx.agent_only(w) for w in W):
        return None  # an agent term must depend on its own agent only
    W1 = [w.xreplace(ctx.swap) for w in W]
    F01, F10 = ctx.edge("F", 0, 1), ctx.edge("F", 1, 0)
    collected = dU + sum(F01[c] * W[c] + F10[c] * W1[c] for c in range(2))
    if canonical_zero(collected):
        return StructuralResult(True, "symbolic proof: both sides, written as a sum over edges plus a sum over "
                                      "agents, agree term by term once the agent terms are moved onto the edges "
                                      f"(dP_i/dX_i is the sum over j in N_i of dp_ij/dX_i), arbitrary graph, {scope}")
    return None


_PROVERS = {PerPair: _pair, PerAgent: _agent}


def prove_link(a, b, model, conv: str) -> StructuralResult:
    """Try to prove side ``a`` = side ``b`` (of :mod:`analysis.terms`) for every graph under ``conv``."""
    if type(a) is not type(b):
        return StructuralResult(False, reason="the two sides have different shapes")
    if isinstance(a, Lin) and not edge_term_is_local(model):
        return StructuralResult(False, reason="the edge potential depends on more than its own edge")
    for level in LEVELS:
        ctx = GenericPair(model, level)
        res = _sums(a, b, ctx, conv) if isinstance(a, Lin) else _PROVERS[type(a)](a, b, ctx)
        if res is not None:
            return res
    return StructuralResult(False, reason="no symbolic proof for an arbitrary graph was found (one edge, "
                                          "dP_i/dX_i left unspecified)")


# ---- the corrected form of a failing link: the other side, typeset on the generic edge -----------------------

@dataclass(frozen=True)
class CorrectedForm:
    """The derived side of a failing link as LaTeX, and where that expression is the value of the quantity.

    ``latex`` is ``sympy.latex`` of the side's own expression (never typed by hand); empty with ``domain``
    saying why when none could be produced."""

    name: str
    latex: str
    domain: str
    #: the same formula cut between top-level summands into lines of at most LINE_CHARS characters, for a
    #: page (a TeX box is limited to about 5.7 m); their concatenation reads as ``latex``
    lines: tuple = ()


#: the longest LaTeX line of :attr:`CorrectedForm.lines` (a summand longer than this is a line of its own)
LINE_CHARS = 700


def _lines(parts, names) -> tuple:
    """``parts``: ((opening, expr, closing), ...) -> LaTeX lines, the summands of each expr chunked."""
    out = []
    for k, (opening, expr, closing) in enumerate(parts):
        cur = ("+ " if k else "") + opening
        for t, term in enumerate(sp.Add.make_args(sp.sympify(expr))):
            tex = sp.latex(term, symbol_names=names)
            piece = tex if t == 0 or tex.startswith("-") else "+ " + tex
            if len(cur) + len(piece) > LINE_CHARS and cur.strip() not in ("", "+", opening, "+ " + opening):
                out.append(cur)
                cur = ""
            cur += " " + piece
        out.append(cur + closing)
    return tuple(out)


def _generic_lines(side, value, names) -> tuple:
    if isinstance(side, Lin):
        pair = r"\{i,j\}\in\mathcal E"
        parts = ([(rf"\sum_{{{pair}}}\Big[", value[0], r"\Big]")] if value[0] != 0 else []) + \
                ([(r"\sum_{i\in\mathcal V}\Big[", value[1], r"\Big]")] if value[1] != 0 else [])
        return _lines(parts, names)
    own, nbr = value if len(value) == 2 else (value[0], None)
    parts = []
    for opening, part, closing in ((r"", own, ""), (r"\sum_{j\in\mathcal N_i}\Big[", nbr, r"\Big]")):
        if part is None:
            continue
        comps = _vec(part)
        for c, comp in enumerate(comps):   # a vector: one component after the other, "(a, b)"
            o = (opening + (r"\Big(" if len(comps) > 1 and c == 0 else "")) if c == 0 else ""
            e = (r",\ " if c < len(comps) - 1 else (r"\Big)" if len(comps) > 1 else "")) + (closing if c == len(comps) - 1 else "")
            parts.append((o, comp, e))
    return tuple(ln for p in parts for ln in _lines((p,), names)) or ("0",)


def _generic_symbol_names(ctx: GenericPair) -> dict:
    """Agent 0 -> i, agent 1 -> j: the generic edge's symbols in the paper's per-edge notation."""
    names = {}
    for k, a in enumerate("ij"):
        for c, x in enumerate("xy"):
            names[ctx.X[k][c]] = rf"X_{{{a},{x}}}"
            names[ctx.Gs[k][c]] = rf"G_{{{a},{x}}}"
        for h, sub in zip(ctx.Hm[k], ("xx", "xy", "yy")):
            names[h] = rf"{{(\nabla^2 J_{a})}}_{{{sub}}}"
        names[ctx.th[k]] = rf"\theta_{a}"
        names[ctx.Nsym[k]] = rf"N_{a}"
        names[ctx.vin[k]] = rf"v_{a}"
        names[ctx.win[k]] = rf"\omega_{a}"
    names[ctx.dsym[(0, 1)]] = "d_{ij}"
    names[ctx.drate] = r"\dot d_{ij}"
    return names


def _tex(expr, names) -> str:
    if isinstance(expr, (tuple, list)):
        return r"\left(" + r",\ ".join(sp.latex(x, symbol_names=names) for x in expr) + r"\right)"
    return sp.latex(expr, symbol_names=names)


def _generic_value(side, ctx, conv):
    """The side on the generic edge: (per-pair | per-agent own, per-neighbour | edge term, agent term)."""
    if isinstance(side, PerPair):
        return (side.f(ctx, 0, 1),)
    if isinstance(side, PerAgent):
        return (side.f(ctx, 0) if side.f is not None else None,
                side.nsum(ctx, 0, 1) if side.nsum is not None else None)
    return side.formal(ctx, conv)


def _flat(value) -> list:
    return [c for part in value if part is not None for c in _vec(part)]


def _differs(x, y) -> bool:
    """The two generic values are seen to differ at a random point (or have different shapes)."""
    fx, fy = _flat(x), _flat(y)
    return len(fx) != len(fy) or any(numerically_nonzero(sp.sympify(a - b)) for a, b in zip(fx, fy))


def _expand_G(side, value, ctx):
    """A per-pair or per-agent side linear in the opaque G_i (coefficients of agent i only) as the sum over
    the neighbours j of the same expression in dp_ij/dX_i (exact by linearity and G_i = sum_j dp_ij/dX_i);
    returns (value, expanded?). Anything else is left as it is."""
    if isinstance(side, Lin) or (isinstance(side, PerAgent) and value[1] is not None) or value[0] is None:
        return value, False
    own = _vec(value[0])
    coeffs = [_split_linear(c, ctx.G[0]) for c in own]
    if any(c is None or not all(ctx.agent_only(x) for x in c) or all(x == 0 for x in c) for c in coeffs):
        return value, False
    F = ctx.edge("F", 0, 1)
    share = tuple(c[0] * F[0] + c[1] * F[1] for c in coeffs)
    share = share if isinstance(value[0], (tuple, list)) else share[0]
    return (None, share), True


def _generic_latex(side, value, names, conv) -> str:
    if isinstance(side, PerPair) and value[0] is not None:
        return _tex(value[0], names)
    if isinstance(side, (PerPair, PerAgent)):
        own, nbr = value
        parts = ([_tex(own, names)] if own is not None else []) + \
                ([r"\sum_{j\in\mathcal N_i}\left(" + _tex(nbr, names) + r"\right)"] if nbr is not None else [])
        return " + ".join(parts) or "0"
    u, a = value
    pair = r"\{i,j\}\in\mathcal E"
    parts = ([rf"\sum_{{{pair}}}\left(" + _tex(u, names) + r"\right)"] if u != 0 else []) + \
            ([r"\sum_{i\in\mathcal V}\left(" + _tex(a, names) + r"\right)"] if a != 0 else [])
    return " + ".join(parts) or "0"


def corrected_form(name: str, side, other, model, conv: str, instance=None) -> CorrectedForm:
    """``side`` (the derived side of a link found ``side != other``) as LaTeX on the generic edge.

    The level is :data:`ANY_INPUTS` (inputs left free: shorter, and valid for the closed loop too) when the two
    sides already differ there, else :data:`CLOSED_LOOP` (the difference lies in the controller or d_ij').
    A sum side is typeset in its normal form ``sum over undirected edges of U_ij + sum over agents of A_i``
    (ordered pairs give ``U_ij = f(i,j) + f(j,i)``), G_i = dP_i/dX_i and N_i opaque. When the side cannot be
    evaluated on the generic edge (an edge term that is not local), it is typeset on ``instance`` (named in
    the domain); with neither, the domain says so and ``latex`` is empty.
    """
    c = conv if conv != "n/a" else "ordered"
    generic_ok = not isinstance(side, Lin) or edge_term_is_local(model)
    if generic_ok:
        try:
            ctx = GenericPair(model, ANY_INPUTS)
            value = _generic_value(side, ctx, c)
            if not _differs(value, _generic_value(other, ctx, c)):
                ctx = GenericPair(model, CLOSED_LOOP)
                value = _generic_value(side, ctx, c)
            value, expanded = _expand_G(side, value, ctx)
            shape = {PerPair: "per ordered pair (i, j)", PerAgent: "per agent i"}.get(
                type(side), "as a sum over the undirected edges {i, j} plus a sum over the agents i"
                            + (f", edge sums over {conv} pairs" if conv != "n/a" else ""))
            names = _generic_symbol_names(ctx)
            return CorrectedForm(name, _generic_latex(side, value, names, c),
                                 f"one edge of an arbitrary graph, {shape}; "
                                 + ("dP_i/dX_i written as the sum over j in N_i of dp_ij/dX_i (the side is linear "
                                    "in it)" if expanded else "G_i = dP_i/dX_i left unspecified")
                                 + f", N_i = |N_i| left unspecified; {LEVEL_SCOPE[ctx.level]}",
                                 _generic_lines(side, value, names))
        except (TypeError, ValueError, KeyError, AttributeError):
            pass  # the side is not expressible on one generic edge: fall back to the instance
    if instance is None:
        return CorrectedForm(name, "", "no corrected form: the side is not expressible on a generic edge and no "
                                       "instance was given")
    val = side.instance(instance, c)
    return CorrectedForm(name, _tex(val, {}), f"instance {instance.name} only ({conv} edge sums)",
                         _lines(tuple(("", v, "") for v in _vec(val)), {}))
