"""Interval certificates of the scalar facts used by the proofs of Theorems 1-2.

Every function returns :class:`proofs_numeric.core.verdict.Verdict` objects whose kind is computed from a
:class:`proofs_numeric.core.interval.ProofResult`: PROVED only when the arb prover (with its checked
arguments) proved the claim on the stated domain, FALSIFIED with the prover's rigorous witness,
INCONCLUSIVE when the budget ran out or a symbolic precondition of an argument failed.

Unbounded or open domains are never sampled: d in R is mapped onto u = tanh((d - d_nom)/2) in (-1, 1)
(sympy's tanh(atanh(u)) = u), zeros at excluded end points are factored out as affine factors, and
equalities at e = 0 are handled by mean-value enclosures of f(e)/e (see :mod:`proofs_numeric.core.interval`).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict
from fractions import Fraction

import sympy as sp

from analysis import model as M
from analysis.potential import POTENTIALS
from analysis.spacing import POLICIES
from proofs_numeric.core.interval import (
    ProofResult,
    Relation,
    Status,
    combine_parts,
    prove,
    prove_factored,
    prove_positive_on_line,
    prove_quotient,
    prove_sign_matches,
    refuted_by_check,
)
from proofs_numeric.core.profiles import CertificateProfile, RunProfile
from proofs_numeric.core.verdict import Evidence, Kind, Verdict
from proofs_numeric.proofs.critical_certificate import CLAIM_ID as CRIT_CLAIM
from proofs_numeric.proofs.critical_certificate import critical_point_certificate

CHECKER = "proofs_numeric.proofs.certificates"
U = sp.Symbol("u", real=True)   #: u = tanh((d - d_nom)/2), a bijection R -> (-1, 1)
Z = sp.Symbol("z", real=True)   #: z = lambda (1 +- u), the exponent in the s-range argument
Y = sp.Symbol("y", real=True)   #: stands for ln((r - mu) mu) in the log-barrier argument
THETA, ETA = sp.symbols("theta eta", real=True)


def _verdict(claim_id: str, params: dict, res: ProofResult, domain: str, details: dict | None = None) -> Verdict:
    kind = {Status.PROVED: Kind.PROVED, Status.REFUTED: Kind.FALSIFIED, Status.UNDECIDED: Kind.INCONCLUSIVE}[res.status]
    reason = ""
    if res.status is Status.UNDECIDED:
        reason = res.argument if res.argument.startswith("precondition") else (
            f"{res.undecided_boxes} undecided boxes after {res.boxes} (max_boxes {res.options.max_boxes}, "
            f"max_depth {res.options.max_depth})")
    evidence = Evidence(
        method="arb branch-and-bound (python-flint) with checked arguments",
        summary=res.summary(), samples=res.boxes, domain=domain, tolerances=asdict(res.options),
        witness=dict(res.witness), reason=reason,
        details={"argument": res.argument, "parts": _part_summaries(res)} | (details or {}))
    return Verdict(claim_id, params, kind, evidence, CHECKER)


def _part_summaries(res: ProofResult) -> list[str]:
    out = []
    for p in res.parts:
        out.append(p.summary() + (f" [{p.argument}]" if p.argument else ""))
        out.extend("  " + s for s in _part_summaries(p))
    return out


def _in_u(expr: sp.Expr) -> sp.Expr:
    """expr(d) rewritten with d = d_nom + 2 atanh(u) (so tanh((d - d_nom)/2) = u)."""
    return sp.simplify(expr.subs(M.D, M.D_NOM + 2 * sp.atanh(U)).rewrite(sp.log))


def _is_zero(expr: sp.Expr) -> bool:
    return sp.simplify(expr) == 0


def _lam(p: CertificateProfile) -> str:
    return f"(0, {p.lam_max:g}]"


# -------------------------------------------------------------------------------------------- K_ij

def printed_K() -> sp.Expr:
    """K_ij as printed in the proof of Theorem 1 (note tanh((d_nom - d)/2), sign flipped vs eq. sij)."""
    w = M.D - M.D_NOM
    return sp.exp(M.LAM * sp.tanh(-w / 2)) * 2 * M.LAM * sp.exp(-w) / (1 + sp.exp(-w)) ** 2


def _K_positive(expr: sp.Expr, p: CertificateProfile) -> tuple[ProofResult, sp.Expr]:
    ku = _in_u(expr)
    if not ku.free_symbols <= {U, M.LAM}:
        return refuted_by_check("K > 0", f"K(u) still depends on {ku.free_symbols - {U, M.LAM}}", p.options), ku
    res = prove_factored(ku, [(M.LAM, M.LAM), (1 - U, U), (1 + U, U)], {U: (-1.0, 1.0), M.LAM: (0.0, p.lam_max)},
                         p.options)
    return res, ku


def K_positive(p: CertificateProfile) -> list[Verdict]:
    """K = ds/dd > 0 for all d in R, lambda in (0, lam_max], any d_nom > 0; the derived and the printed K."""
    K = M.build_model("cubic", "asp", "quadratic").edge.K
    res, ku = _K_positive(K, p)
    res_p, kpu = _K_positive(printed_K(), p)
    ratio = sp.simplify(ku / kpu)
    s_u = _in_u(POLICIES["asp"].s(M.D, M.D_NOM, M.LAM))
    details = {"K(u)": str(ku), "K_printed(u)": str(kpu), "K / K_printed": str(ratio),
               "K / K_printed == s^2 (symbolic)": bool(sp.simplify(ratio - s_u ** 2) == 0)}
    domain = (f"d in R via u = tanh((d - d_nom)/2) in (-1, 1) (bijection; d_nom cancels, so any d_nom > 0); "
              f"lambda in {_lam(p)}; rest proved on the closed box u in [-1, 1] x lambda in [0, {p.lam_max:g}]")
    params = {"K": "ds/dd (model)", "lambda": _lam(p), "d": "R", "d_nom": "(0, oo)"}
    return [_verdict("K_ij_positive", params, res, domain, details),
            _verdict("K_ij_positive", params | {"K": "printed (Thm 1 proof)"}, res_p, domain, details)]


# ---------------------------------------------------------------------------- dp/de, H_ij, convexity

def _log_barrier_factor_positive(q: sp.Expr, p: CertificateProfile) -> ProofResult:
    """q(mu, r) > 0 on 0 < mu < r where q depends on mu, r only through y = ln((r - mu) mu).

    Checked: q with ln((r - mu) mu) replaced by y is free of mu and r; the log's argument factors into
    mu and r - mu (both > 0 on the domain, so y is real there and y ranges over a subset of R);
    q(y) > 0 for all real y by :func:`prove_positive_on_line` with the polynomial tail map.
    """
    logs = sorted(q.atoms(sp.log), key=str)
    claim = f"{q} > 0 for 0 < mu < r"
    if len(logs) != 1:
        return refuted_by_check(claim, f"expected one log, found {logs}", p.options)
    arg = logs[0].args[0]
    factors = {f for f, _ in sp.factor_list(arg)[1]}
    allowed = {M.MU_ARG, M.R - M.MU_ARG, M.MU_ARG - M.R}
    coeff = sp.factor_list(arg)[0]
    qy = q.subs(logs[0], Y)
    if not (factors <= allowed and qy.free_symbols <= {Y} and sp.simplify(arg - M.MU_ARG * (M.R - M.MU_ARG)) == 0):
        return refuted_by_check(claim, f"log argument {arg} (factors {factors}, coefficient {coeff}) or "
                                       f"q(y) = {qy} not of the expected form", p.options)
    line = prove_positive_on_line(qy, Y, None, p.tail_a, "inverse", p.options)
    return combine_parts(claim, (line,), f"q = {qy} with y = ln({arg}) real on 0 < mu < r (argument = "
                                         f"mu (r - mu) > 0 there); q(y) > 0 for every real y")


def _rational_factor_positive(q: sp.Expr, p: CertificateProfile) -> ProofResult:
    """q(mu, r) > 0 on 0 < mu < r for q = c * prod f^n with each f in {mu, r - mu, r} (up to sign) and c > 0
    (symbolic factorisation; the constant's sign by arb at one point)."""
    claim = f"{q} > 0 for 0 < mu < r"
    num, den = sp.fraction(sp.together(q))
    (cn, fn), (cd, fd) = sp.factor_list(num), sp.factor_list(den)
    coeff, factors = cn / cd, fn + [(f, -n) for f, n in fd]
    allowed = {M.MU_ARG, M.R - M.MU_ARG, M.R}
    sign = 1
    for f, n in factors:
        if f in allowed:
            continue
        if -f not in allowed:
            return refuted_by_check(claim, f"factor {f} is not one of mu, r - mu, r", p.options)
        sign *= (-1) ** int(n)
    part = prove(sp.nsimplify(sign * coeff), {M.E_ARG: (1.0, 1.0)}, "> 0", p.options)
    return combine_parts(claim, (part,), f"q = {sp.factor(q)}: a positive constant times powers of mu, r - mu and "
                                         "r, each > 0 on 0 < mu < r")


def _barrier_factor_positive(q: sp.Expr, p: CertificateProfile) -> ProofResult:
    """q(mu, r) > 0 on 0 < mu < r: the log-barrier argument when q has a log, the factor argument otherwise."""
    if q.atoms(sp.log):
        return _log_barrier_factor_positive(q, p)
    return _rational_factor_positive(q, p)


def _ge_sign(name: str, p: CertificateProfile) -> tuple[ProofResult, sp.Expr]:
    return dpde_sign(POTENTIALS[name].p(M.E_ARG, M.MU_ARG, M.R), p)


def dpde_sign(potential: sp.Expr, p: CertificateProfile) -> tuple[ProofResult, sp.Expr]:
    """sign(dp/de) = sign(e) (so dp/de = 0 iff e = 0) for a potential p(e, mu, r) in the placeholders."""
    g = sp.diff(potential, M.E_ARG)
    q = sp.cancel(g / M.E_ARG)
    if M.E_ARG in q.free_symbols or sp.simplify(g - M.E_ARG * q) != 0:
        return prove_sign_matches(g, M.E_ARG, None, p.tail_a, "exp", p.options), g
    if q.free_symbols:
        qpos = _barrier_factor_positive(q, p)
    else:
        qpos = prove(q, {M.E_ARG: (1.0, 1.0)}, "> 0", p.options)  # a number: one point decides it
    return combine_parts(f"sign({g}) = sign(e)", (qpos,), f"dp/de = e * q with q = {q} free of e, q > 0"), g


_DOMAINS = {"quadratic": "e in R", "log_barrier": "e in R, 0 < mu < r (any r > 0)",
            "rational_barrier": "e in R, 0 < mu < r (any r > 0)"}


def dPde_sign(p: CertificateProfile) -> list[Verdict]:
    """dp/de = 0 iff e = 0 (indeed sign(dp/de) = sign(e)): the invariance-set step of Theorem 1."""
    out = []
    for name in POTENTIALS:
        res, g = _ge_sign(name, p)
        out.append(_verdict("dPde_zero_iff_e_zero", {"potential": name}, res, _DOMAINS[name], {"dp/de": str(g)}))
    return out


def p_convex(p: CertificateProfile) -> list[Verdict]:
    """d^2 p/de^2 > 0 at fixed mu: p is strictly convex in e ("dP/de monotonically non-decreasing")."""
    out = []
    for name in POTENTIALS:
        h = sp.diff(POTENTIALS[name].p(M.E_ARG, M.MU_ARG, M.R), M.E_ARG, 2)
        if M.E_ARG in h.free_symbols:
            res = prove_positive_on_line(h, M.E_ARG, None, p.tail_a, "exp", p.options)
        elif h.free_symbols:
            res = _barrier_factor_positive(h, p)
        else:
            res = prove(h, {M.E_ARG: (1.0, 1.0)}, "> 0", p.options)
        out.append(_verdict("p_strictly_convex_in_e", {"potential": name}, res, _DOMAINS[name],
                            {"d2p/de2": str(h)}))
    return out


def H_nonneg(p: CertificateProfile) -> list[Verdict]:
    """H = (dp/de) tanh(e/2) >= 0 with equality only at e = 0, for both potentials (model's H)."""
    ddot = POLICIES["asp"].ddot(M.E_ARG)
    dd = prove_sign_matches(ddot, M.E_ARG, None, p.tail_a, "exp", p.options)
    out = []
    for name in POTENTIALS:
        ge, g = _ge_sign(name, p)
        edge = M.build_model("cubic", "asp", name).edge
        same = (g * ddot).subs({M.E_ARG: edge.e, M.MU_ARG: edge.mu}) == edge.H
        if not same:
            res = refuted_by_check("H", "model.edge.H is not (dp/de)(e, mu) * ddot(e) at e_ij, mu_ij", p.options)
        else:
            res = combine_parts(f"H = ({g}) * {ddot} >= 0, = 0 iff e = 0", (ge, dd),
                                "sign(dp/de) = sign(e) and sign(tanh(e/2)) = sign(e), so H = |dp/de| |tanh(e/2)| "
                                "> 0 for e != 0 and H(0) = 0; model.edge.H equals this product at "
                                "(e_ij, mu_ij) (structural check)")
        out.append(_verdict("H_ij_nonneg", {"potential": name}, res, _DOMAINS[name], {"H(e, mu)": str(g * ddot)}))
    return out


# -------------------------------------------------------------------------------------- ranges

def _s_range(p: CertificateProfile, scale: sp.Expr) -> ProofResult:
    """scale * e^-lambda < scale * s < scale * e^lambda for all d, lambda in (0, lam_max], scale > 0."""
    s_u = _in_u(POLICIES["asp"].s(M.D, M.D_NOM, M.LAM))
    lo_gap = sp.exp(-M.LAM) * (sp.exp(Z) - 1)       # s - e^-lam, with z = lam (1 + u) > 0
    hi_gap = -sp.exp(M.LAM) * (sp.exp(Z) - 1)       # e^lam - s, with z = -lam (1 - u) < 0
    ok = (_is_zero(s_u - sp.exp(-M.LAM) - lo_gap.subs(Z, M.LAM * (1 + U)))
          and _is_zero(sp.exp(M.LAM) - s_u - hi_gap.subs(Z, -M.LAM * (1 - U))))
    claim = f"{scale} e^-lambda < {scale} {s_u} < {scale} e^lambda"
    if not ok:
        return refuted_by_check(claim, "gap identities did not simplify to 0", p.options)
    zmax = 2 * p.lam_max
    q = prove_quotient(sp.exp(Z) - 1, Z, {Z: (-zmax, zmax)}, "> 0", p.options)
    return combine_parts(claim, (q,), f"s = {s_u} (u = tanh((d - d_nom)/2) in (-1, 1)); s - e^-lambda = "
                         f"e^-lambda (e^z - 1) with z = lambda (1 + u) in (0, {zmax:g}); e^lambda - s = "
                         f"-e^lambda (e^z - 1) with z = -lambda (1 - u) in (-{zmax:g}, 0); (e^z - 1)/z > 0 "
                         f"on [-{zmax:g}, {zmax:g}] gives sign(e^z - 1) = sign(z); scale {scale} > 0")


def s_range(p: CertificateProfile) -> list[Verdict]:
    res = _s_range(p, sp.Integer(1))
    return [_verdict("sij_range", {"lambda": _lam(p), "d": "R"}, res, f"d in R, lambda in {_lam(p)}")]


def Dstar_range(p: CertificateProfile) -> list[Verdict]:
    dstar = M.build_model("cubic", "asp", "quadratic").edge.Dstar
    s = POLICIES["asp"].s(M.D, M.D_NOM, M.LAM)
    if not _is_zero(dstar - M.D_NOM * s):
        res = refuted_by_check("D* range", "model D* is not d_nom * s", p.options)
    else:
        res = _s_range(p, M.D_NOM)
    return [_verdict("Dstar_range", {"lambda": _lam(p), "d": "R", "d_nom": "(0, oo)"}, res,
                     f"d in R, lambda in {_lam(p)}, d_nom > 0: D* = d_nom s, d_nom > 0 multiplies the s-range")]


def ddot_range(p: CertificateProfile) -> list[Verdict]:
    ddot = POLICIES["asp"].ddot(M.E_ARG)
    parts = (prove_positive_on_line(1 - ddot, M.E_ARG, None, p.tail_a, "exp", p.options),
             prove_positive_on_line(1 + ddot, M.E_ARG, None, p.tail_a, "exp", p.options))
    res = combine_parts(f"-1 < {ddot} < 1", parts, "1 - d' > 0 and 1 + d' > 0 for every real e")
    return [_verdict("d_dot_range", {"e": "R"}, res, "e in R")]


def lambda_condition(p: CertificateProfile) -> list[Verdict]:
    """lambda = theta ln(r/d_nom), theta in (0, 1]  =>  r - d_nom e^lambda >= 0, = 0 only at theta = 1."""
    r, dn = M.R, M.D_NOM
    L = sp.log(r / dn)
    gap = r - dn * sp.exp(THETA * L)
    claim = "d_nom e^lambda <= r for 0 < lambda <= ln(r/d_nom)"
    box = {r: p.r_box, dn: p.d_nom_box}
    if not p.d_nom_box[1] < p.r_box[0]:
        res = refuted_by_check(claim, "profile needs max d_nom < min r", p.options)
    elif not _is_zero(sp.expand_log(gap - r * (1 - sp.exp(-(1 - THETA) * L)), force=True).rewrite(sp.exp)):
        res = refuted_by_check(claim, "gap identity did not simplify to 0", p.options)
    else:
        # a float bound on eta, itself proved below (ln(r/d_nom) < eta_max on the box)
        eta_max = round(math.log(p.r_box[1] / p.d_nom_box[0]) + 0.01, 2)
        parts = (prove(L, box, "> 0", p.options), prove(L, box, Relation("<", Fraction(eta_max)), p.options),
                 prove(r, box, "> 0", p.options),
                 prove_quotient(1 - sp.exp(-ETA), ETA, {ETA: (0.0, eta_max)}, "> 0", p.options))
        res = combine_parts(claim, parts, f"r - d_nom e^lambda = r (1 - e^-eta), eta = (1 - theta) ln(r/d_nom) "
                            f"in [0, {eta_max:.6g}]; ln(r/d_nom) > 0 and r > 0 on the box; (1 - e^-eta)/eta > 0; "
                            "so the gap is >= 0, = 0 iff lambda = ln(r/d_nom); hence D* < d_nom e^lambda <= r")
    domain = (f"r in [{p.r_box[0]:g}, {p.r_box[1]:g}], d_nom in [{p.d_nom_box[0]:g}, {p.d_nom_box[1]:g}], "
              "lambda = theta ln(r/d_nom), theta in (0, 1]")
    return [_verdict("lambda_condition", {"r": f"[{p.r_box[0]:g}, {p.r_box[1]:g}]",
                                          "d_nom": f"[{p.d_nom_box[0]:g}, {p.d_nom_box[1]:g}]"}, res, domain)]


CERTIFICATES: dict[str, Callable[[CertificateProfile], list[Verdict]]] = {
    "K_ij_positive": K_positive,
    "H_ij_nonneg": H_nonneg,
    "dPde_zero_iff_e_zero": dPde_sign,
    "p_strictly_convex_in_e": p_convex,
    "sij_range": s_range,
    "d_dot_range": ddot_range,
    "Dstar_range": Dstar_range,
    "lambda_condition": lambda_condition,
    CRIT_CLAIM: lambda p: critical_point_verdicts(p),
}


def critical_point_verdicts(p: CertificateProfile) -> list[Verdict]:
    """Repaired Theorem 2: the rational barrier's only critical point in mu on (0, r) is mu = D*, for every
    D* in (0, r) (see :mod:`proofs_numeric.proofs.critical_certificate`; the log barrier fails the same certificate,
    listed under the ledger's root causes)."""
    cert = critical_point_certificate("rational_barrier", options=p.options)
    return [_verdict(CRIT_CLAIM, {"potential": "rational_barrier", "D*": "(0, r)"}, cert["result"], cert["domain"],
                     {"R(t, q)": cert["R"], "spurious_critical_points": cert["spurious"]})]


def certificate_verdicts(profile: RunProfile) -> list[Verdict]:
    """Run every certificate under ``profile`` (quick: seconds, full: wider domains)."""
    p = profile.certificates
    return [v for fn in CERTIFICATES.values() for v in fn(p)]
