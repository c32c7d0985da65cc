"""The strongest repaired statements of Theorems 1 and 2 that survive, with short proofs where one exists.

These are **toolkit proposals, not the paper's claims** (registry ids ``proposal_*``). A proposal's verdict is
PROVED only when every part of its proof is: the symbolic checks made here (sympy), and the ledger's verdicts
of the facts the proof cites (the closed form of V' proved by structure, H >= 0 with H = 0 iff e = 0 and the
barrier limits, all certified elsewhere in the ledger). A cited fact that is not PROVED makes the proposal
INCONCLUSIVE with that reason. Sampling never enters.

Proof skeletons (the parts computed here are marked [computed]):

* **Dichotomy by Barbalat** (Theorem 1, and Theorem 2 on its final graph). V' = -a(t) - d_nom b(t) with
  a = sum_i (2k_f/N_i) E_i^2 >= 0 and b = sum_edges H(e) K(s) >= 0 [cited: identity, H >= 0]. V >= 0, so
  int_0^inf b dt < inf. On the s-scale K(s) = ds/dd = (lambda/2) s (1 - (ln s/lambda)^2) [computed], smooth on
  the closed range [e^-lambda, e^lambda] and 0 only at its ends. |e| <= sqrt(2 V(0)) (quadratic potential;
  for the barriers mu stays in a compact subset of (0, r)), |s'| <= max K, and |mu'| <= |X_i'| + |X_j'| with
  X_i' = -(k_f/N_i) H_i o_i^T o_i H_i G_i^T bounded when the field's Hessian H is bounded (quadratic field:
  constant) and |G_i| <= N_i max|dp/dmu|: so d/dt (H K) is bounded, b is uniformly continuous, and Barbalat's
  lemma gives b -> 0, hence H(e_ij) K(s_ij) -> 0 on every edge: each edge is asymptotically at rest (e -> 0)
  or saturated (s at a bound). Hypothesis added besides the theorem's: the run exists for all t (no
  collision; the quadratic potential does not exclude mu -> 0) and a bounded Hessian.
* **Below the feasibility threshold** (complete graph, N = 4, 5): every state has max|e| >= c_N(lambda) > 0
  [cited: the elementary lower bound of :mod:`proofs_numeric.equilibria.feasibility`], so with the dichotomy some edge
  with |e| >= c_N has K(s) -> 0 at every large t: saturation is unavoidable.
* **Join budget, connectivity, finite switching** (Theorem 2 with a finite join rule: join at mu = r (1 - m),
  d = join_d). Between switches V' <= 0 [cited]; a join adds 2 p(mu_j - D*_j, mu_j) to V (the edge enters P_i and
  P_j) [computed: finite]; a leave needs mu -> r on an edge, where p -> inf at every D* < r [cited: barrier
  limits], and on [0, T] d moves by at most T (|d'| < 1), so D* <= d_nom e^(lambda tanh((d(0) + T - d_nom)/2)) <
  d_nom e^lambda <= r: with V bounded on [0, T] no edge reaches r before T. By induction over the switching
  times no edge ever leaves, there are at most M0 = N(N-1)/2 - |E(t0)| joins, V(t) <= V(t0) + M0 2 p_join, no
  collision (p -> inf at mu -> 0) and G(t) contains the connected G(t0).
* **The referee's join with e = 0**: d_join with D*(d_join) = mu_j needs mu_j / d_nom < e^lambda, i.e.
  lambda > ln(r (1 - m)/d_nom) [computed]: impossible on most of Theorem 2's range; where possible V has no jump.
"""
from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import sympy as sp

import analysis.model
from analysis.potential import POTENTIALS
from analysis.spacing import POLICIES
from flexflock_base import cache
from proofs_numeric.core.verdict import Evidence, Kind, Verdict, fold_claim
from proofs_numeric.equilibria.feasibility import LOWER_BOUND_PROOFS, REFERENCES, error_lower_bound
from proofs_numeric.equilibria.root_causes import barrier_limits
from proofs_numeric.proofs.barrier_region import barrier_region

__all__ = ["CHECKER", "K_of_s", "compose_proposals", "join_with_e0", "proposal_section", "proposal_verdicts",
           "rational_identity"]

CHECKER = "proofs_numeric.proofs"
BARRIERS = ("log_barrier", "rational_barrier")


@lru_cache(maxsize=1)
def K_of_s() -> dict:
    """[computed] ds/dd of the ASP written in s: (lambda/2) s (1 - (ln s/lambda)^2), 0 exactly at s = e^+-lambda."""
    d, dn, lam, u = sp.symbols("d d_nom lambda u", real=True)
    s_of_d = POLICIES["asp"].s(d, dn, lam)
    K = sp.diff(s_of_d, d)
    ln_s = sp.expand_log(sp.log(s_of_d), force=True)        # lambda tanh((d - d_nom)/2)
    claimed = lam / 2 * s_of_d * (1 - (ln_s / lam) ** 2)
    u_of_d = sp.tanh((d - dn) / 2)
    same = sp.expand((K - claimed).subs(u_of_d, u)) == 0 and sp.expand(ln_s - lam * u_of_d) == 0
    s = sp.Symbol("s", positive=True)
    lp = sp.Symbol("lambda", positive=True)
    zeros = sp.solve(sp.Eq(1 - (sp.log(s) / lp) ** 2, 0), s)
    ends = set(zeros) == {sp.exp(lp), sp.exp(-lp)}
    return {"ok": bool(same and ends), "K(s)": str(lp / 2 * s * (1 - (sp.log(s) / lp) ** 2)),
            "zeros": [str(z) for z in zeros],
            "check": "sympy: with u = tanh((d - d_nom)/2), ds/dd - (lambda/2) s (1 - (ln s/lambda)^2) expands to 0 "
                     "and 1 - (ln s/lambda)^2 vanishes exactly at s = e^+-lambda"}


def rational_identity() -> list[Verdict]:
    """The closed form of V' (eq. V_dot_final~agent_sum) proved by structure for the repaired potential, as
    :func:`proofs_numeric.checkers.check_structured` does for the paper's two (cached: sympy is slow)."""
    from analysis.structured import prove_vdot_closed_form
    k = cache.key("structured", "rational_barrier", cache.source_hash(Path(analysis.model.__file__).parent))
    hit = cache.get("proofs", k)
    if hit is None:
        lemmas = prove_vdot_closed_form("rational_barrier")
        hit = {"ok": all(lem.proved for lem in lemmas),
               "lemmas": [f"{lem.name} [{lem.instance}]: {'proved' if lem.proved else 'not shown'}" for lem in lemmas]}
        cache.put("proofs", k, hit)
    ev = Evidence(method="structured symbolic proof (lemmas L1-L4 of analysis.structured)",
                  summary=(f"{len(hit['lemmas'])} lemmas proved symbolically on P3 and K3" if hit["ok"]
                           else "a lemma was not shown"), domain="generic C^2 field; instances path P3, triangle K3",
                  reason="" if hit["ok"] else "a lemma was not reduced to 0 by sympy", details={"lemmas": hit["lemmas"]})
    return [Verdict("eq:V_dot_final~agent_sum", {"potential": "rational_barrier", "edge_sum": "ordered",
                                                  "field": "generic"}, Kind.PROVED if hit["ok"] else Kind.INCONCLUSIVE,
                    ev, "analysis.structured")]


def _join_potential(potential: str, r: float, margin: float, d_nom: float, join_d: float, lam: float) -> float:
    mu_j = r * (1 - margin)
    D = d_nom * math.exp(lam * math.tanh((join_d - d_nom) / 2))
    return float(POTENTIALS[potential].p(sp.Float(mu_j - D), sp.Float(mu_j), sp.Float(r)))


def join_with_e0(r: float = 10.0, d_nom: float = 2.0, margin: float = 0.001) -> list[Verdict]:
    """The referee's repair: choose a joining edge's d so that e = 0 at the join (no V jump). [computed]"""
    mu_j = r * (1 - margin)
    lam_e0 = math.log(mu_j / d_nom)
    lam_max = math.log(r / d_nom)
    base = {"r": r, "d_nom": d_nom, "join_margin": margin}
    sup_D = d_nom * math.exp(1.0)
    lam_w = 1.0 if lam_e0 >= 1.0 else 0.5 * lam_e0   # the paper's Fig. 2 lambda where it lies in the range
    # the witness's check, computed: the largest D* any real d reaches stays below the join distance
    below = d_nom * math.exp(lam_w) < mu_j
    out = [Verdict("proposal_thm2_join_e0", base | {"lambda": f"(0, {lam_e0:.6g}]"},
                   Kind.FALSIFIED if below else Kind.INCONCLUSIVE,
                   Evidence(method="closed form: D* = d_nom s(d) < d_nom e^lambda for every real d",
                            summary=(f"no real d gives e = 0 at the join for lambda <= ln(r (1 - m)/d_nom) = "
                                     f"{lam_e0:.6g}: sup D* = d_nom e^lambda < mu_join = {mu_j:g} (e.g. lambda = "
                                     f"{lam_w:g}: sup D* = {d_nom * math.exp(lam_w):.6g}); the repair covers only "
                                     f"{100 * (lam_max - lam_e0) / lam_max:.3g} % of Theorem 2's lambda range"),
                            domain=f"0 < lambda <= {lam_e0:.6g}",
                            witness={"lambda": lam_w, "mu_join": mu_j, "sup_D_star": d_nom * math.exp(lam_w),
                                     "check": "d_nom e^lambda < r (1 - join_margin)"},
                            details={"lambda_e0": lam_e0, "lambda_max": lam_max, "paper_lambda_sup_D": sup_D}),
                   CHECKER)]
    d_e0 = "d_nom + 2 atanh(ln(mu_join/d_nom)/lambda)"
    mu, r_ = sp.Symbol("mu", positive=True), sp.Symbol("r", positive=True)
    p_at_0 = {k: sp.simplify(POTENTIALS[k].p(0, mu, r_)) for k in POTENTIALS}
    # the join d of the repair, evaluated inside the range: it must give D* = mu_join (e = 0) there
    lam_mid = 0.5 * (lam_e0 + lam_max)
    d_mid = d_nom + 2 * math.atanh(math.log(mu_j / d_nom) / lam_mid)
    e_mid = mu_j - d_nom * math.exp(lam_mid * math.tanh((d_mid - d_nom) / 2))
    holds = lam_e0 < lam_max and all(v.is_zero for v in p_at_0.values()) and abs(e_mid) <= 1e-9 * mu_j
    out.append(Verdict("proposal_thm2_join_e0", base | {"lambda": f"({lam_e0:.6g}, {lam_max:.6g}]"},
                       Kind.PROVED if holds else Kind.INCONCLUSIVE,
                       Evidence(method="closed form: p(0, mu) = 0 for every potential of the registry",
                                summary=(f"for lambda in ({lam_e0:.6g}, {lam_max:.6g}] the join d = {d_e0} gives "
                                         "e = 0, so a join adds p(0, mu_join) = 0 to V: V never increases at a "
                                         "switch (together with V' <= 0 between switches)"),
                                domain=f"{lam_e0:.6g} < lambda <= {lam_max:.6g}",
                                details={"p(0, mu)": {k: str(v) for k, v in p_at_0.items()},
                                         "e_at_join": {"lambda": lam_mid, "d": d_mid, "e": e_mid}}), CHECKER))
    return out


def log_barrier_safety() -> tuple[list[Verdict], dict]:
    """Is any admissible lambda safe for the log barrier? The region of spurious resting edges, closed form."""
    reg = barrier_region()
    d = reg.to_dict()
    p = d["paper"]
    certified = [c for c in d["certified_representatives"] if c["certified"]]
    v_exists = Verdict("proposal_thm2_log_barrier_region", {"potential": "log_barrier", "r": p["r"],
                                                           "d_nom": p["d_nom"], "question": "spurious resting edge"},
                       Kind.PROVED if certified else Kind.INCONCLUSIVE,
                       Evidence(method="arb-certified simple roots of dp/dmu with mu != D* at a saturated D* "
                                       "(root_causes.critical_points)",
                                summary=(f"{len(certified)} certified sign-matched spurious critical points at "
                                         f"lambda in {sorted({c['lambda'] for c in certified})}; unsafe lambda "
                                         f"(grid): {p['unsafe_intervals']}"),
                                domain=f"r = {p['r']}, d_nom = {p['d_nom']}",
                                reason="" if certified else "no representative certified",
                                details=d), CHECKER)
    v_safe = Verdict("proposal_thm2_log_barrier_region", {"potential": "log_barrier", "r": p["r"],
                                                         "d_nom": p["d_nom"], "question": "some admissible lambda safe"},
                     Kind.SUPPORTED if p["any_safe"] else Kind.FALSIFIED,
                     Evidence(method="closed-form parametrisation of all spurious critical points, images on a grid",
                              summary=(f"safe lambda (no sign-matched spurious critical point of a lone edge at either "
                                       f"bound): {p['safe_intervals']} of (0, {p['lambda_max']:.6g}] on a "
                                       f"{p['grid']}-point lambda grid; this is the two-agent (single edge) "
                                       "equilibrium condition: with more agents the forces only need to balance "
                                       "per agent, so outside the region is necessary, not sufficient, for safety"),
                              samples=p["grid"], domain=f"lambda grid on (0, ln(r/d_nom)], r = {p['r']}, d_nom = "
                                                        f"{p['d_nom']}", details={"rows": d["rows"]}), CHECKER)
    return [v_exists, v_safe], d


def proposal_verdicts(profile="quick") -> list[Verdict]:
    """The self-contained proposals (no other verdict needed): the referee's join and the log-barrier region."""
    vs, _region = log_barrier_safety()
    return join_with_e0() + vs + rational_identity()


# ---- proposals composed from the ledger's verdicts ---------------------------------------------------------

def _kind_of(verdicts, cid: str, **params) -> tuple[Kind, str]:
    """The folded kind of claim ``cid`` restricted to verdicts whose params contain ``params``."""
    from proofs_numeric.core.verdict import combine
    sel = [v for v in verdicts if v.claim_id == cid and all(v.params.get(k) == val for k, val in params.items())]
    if not sel:
        return Kind.INCONCLUSIVE, f"{cid} {params}: no verdict in this run"
    k = combine(sel)
    return k, f"{cid} {params}: {k.value}"


def _compose(cid: str, params: dict, parts: list, statement: str, argument: str, extra: dict | None = None) -> Verdict:
    weak = [why for kind, why in parts if kind is not Kind.PROVED]
    kind = Kind.PROVED if not weak else Kind.INCONCLUSIVE
    return Verdict(cid, params, kind,
                   Evidence(method="short proof composed from PROVED facts (module proofs_numeric.proofs.surviving)",
                            summary=statement + ("" if not weak else f" -- not all parts proved: {'; '.join(weak)}"),
                            domain="all initial states satisfying the hypotheses (a proof, no sampling)",
                            reason="; ".join(weak), details={"argument": argument, "parts": [w for _k, w in parts],
                                                             **(extra or {})}), CHECKER)


def _computed(ok: bool, what: str) -> tuple[Kind, str]:
    return (Kind.PROVED if ok else Kind.INCONCLUSIVE), f"[computed] {what}: {'holds' if ok else 'failed'}"


def compose_proposals(verdicts: list) -> list[Verdict]:
    """The composed proposals: dichotomy (Thm 1; Thm 2 on the final graph), saturation below lambda*,
    join budget / connectivity / finite switching under a finite join rule."""
    K = K_of_s()
    out = []
    identity = {pot: _kind_of(verdicts, "eq:V_dot_final~agent_sum", potential=pot, edge_sum="ordered")
                for pot in ("quadratic",) + BARRIERS}
    H = {pot: _kind_of(verdicts, "H_ij_nonneg", potential=pot) for pot in POTENTIALS}
    ks = _computed(K["ok"], f"K(s) = {K['K(s)']}, zero only at s = e^+-lambda")
    dich = ("each edge asymptotically at rest or saturated: H(e_ij) K(s_ij) -> 0 as t -> inf on every edge")
    arg = ("Barbalat: V' = -a - d_nom sum H K with a, H K >= 0 and V >= 0, so int sum H K < inf; d/dt (H K) is "
           "bounded (e, s, mu', s' bounded; constant Hessian of the quadratic field), so sum H K -> 0")
    out.append(_compose("proposal_thm1_dichotomy", {"field": "quadratic", "potential": "quadratic", "graph": "static"},
                        [identity["quadratic"], H["quadratic"], ks],
                        "static graph, quadratic field, ASP, quadratic potential, the run defined for all t (no "
                        "collision), any lambda > 0: " + dich, arg, {"K_of_s": K}))
    for n in (4, 5):
        ref = REFERENCES[n]
        lam_star = 0.5 * math.log(ref.ratio)
        lam_w = round(0.5 * lam_star, 4)
        c = error_lower_bound(ref.ratio, lam_w, 2.0)
        out.append(_compose("proposal_thm1_saturation_below_threshold",
                            {"field": "quadratic", "potential": "quadratic", "graph": "complete", "n": n,
                             "lambda": f"(0, {lam_star:.6g})"},
                            [identity["quadratic"], H["quadratic"], ks,
                             # the lower bound on rho_N is a proof only where one is written out (N = 4, 5)
                             (Kind.PROVED if n in LOWER_BOUND_PROOFS else Kind.INCONCLUSIVE,
                              f"rho_{n} = {ref.ratio:.6g}: {ref.status}"),
                             _computed(c > 0, f"max|e| lower bound {c:.4g} > 0 at lambda = {lam_w:g}")],
                            f"complete graph N = {n}, lambda < lambda*_{n} = {lam_star:.6g}: max|e| >= d_nom (rho e^-lambda "
                            f"- e^lambda)/(1 + rho) > 0 at every state (e.g. {c:.4g} at lambda = {lam_w:g}), so at every "
                            "large t some edge with that |e| has K(s) -> 0: an edge saturates, e cannot converge",
                            arg + "; the feasibility lower bound then forces K(s) -> 0 on an edge with |e| >= c_N"))
    for pot in BARRIERS:
        lim = barrier_limits(pot)
        lim_part = _computed(lim["at_r"] and lim["at_0"], f"{pot}: p -> inf as mu -> r- and mu -> 0+ for 0 < D* < r")
        ident = identity[pot]
        pj = _join_potential(pot, 10.0, 0.001, 2.0, 2.0, 1.0)
        jp = _computed(math.isfinite(pj), f"join potential 2 p(mu_join) = {2 * pj:.6g} finite (r = 10, m = 0.001, "
                       "d_nom = join_d = 2, lambda = 1)")
        ddot = _kind_of(verdicts, "d_dot_range")
        out.append(_compose("proposal_thm2_finite_join", {"potential": pot, "graph": "radius", "join": "finite"},
                            [ident, H[pot], lim_part, jp, ddot],
                            "G(t0) connected, radius graph, 0 < lambda <= ln(r/d_nom), join at mu = r (1 - m) with "
                            "d = join_d: no edge ever leaves, G(t) stays connected, at most N(N-1)/2 - |E(t0)| "
                            "switches, no collision, V(t) <= V(t0) + n_joins(t) 2 p_join",
                            "induction over the switching times: V bounded on [0, T] and D* < r on [0, T] (|d'| < 1) "
                            "keep every edge's mu in a compact subset of (0, r); each join adds the finite 2 p_join",
                            {"p_join": pj, "barrier_limits": lim}))
        out.append(_compose("proposal_thm2_dichotomy", {"potential": pot, "field": "quadratic", "join": "finite"},
                            [ident, H[pot], lim_part, jp, ddot, ks],
                            "as proposal_thm2_finite_join, quadratic field: on the final graph (reached after "
                            "finitely many switches) " + dich,
                            arg + " on [t_p, inf); mu stays in a compact subset of (0, r) by the bounded V",
                            {"K_of_s": K}))
    return out


def proposal_section(claims_out: list) -> list:
    """The ledger's ``proposals``: each toolkit proposal with what it repairs, its verdict and its evidence."""
    from proofs_numeric.model.claims import PROPOSALS
    by_id = {c["id"]: c for c in claims_out}
    out = []
    for pid, (thm, repairs) in PROPOSALS.items():
        c = by_id.get(pid)
        if c is None:
            continue
        verdict = ((c.get("claim_verdict") or {}).get("verdict")
                   or fold_claim([r["verdict"] for r in c["results"]]).value)
        out.append({"id": pid, "theorem": thm, "repairs": repairs, "not_the_papers_claim": True,
                    "statement": c["statement"], "hypotheses": c["hypotheses"], "verdict": verdict,
                    "results": [{"params": r["params"], "verdict": r["verdict"], "summary": r["summary"],
                                 "method": next((v["evidence"]["method"] for v in r["verdicts"]), "")}
                                for r in c["results"]]})
    return out

