"""Checkers: each turns computation into :class:`~proofs_numeric.core.verdict.Verdict` objects.

``CHECKERS`` is the dispatch table used by the ledger; every entry is ``fn(ctx) -> list[Verdict]``.
Checkers owned by other modules (certificates, feasibility, stationary search, campaigns) are imported
lazily so that one missing optional piece makes its claims INCONCLUSIVE instead of breaking the ledger.
"""
from __future__ import annotations

import importlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from flexflock_base.errors import InvalidArgument
from flexflock_base.settings import settings_type
from proofs_numeric.core.profiles import RunProfile, profile_named
from proofs_numeric.core.verdict import Evidence, Kind, Verdict, as_kind

if TYPE_CHECKING:
    from proofs_numeric.searches.section import ThresholdProfile


@dataclass(frozen=True)
class RunContext:
    """What the checkers of one ledger run share.

    ``profile`` is the :class:`~proofs_numeric.core.profiles.RunProfile` object the checkers read (and pass
    on, to Dask workers too); ``thresholds`` the ``"thresholds"`` section's
    :class:`~proofs_numeric.searches.section.ThresholdProfile` (None: the ledger has no such section).
    :meth:`named` decodes a profile name (the command line's ``--profile``) into both, the one place a name
    is looked up. ``budgets`` overrides sample counts of ``profile.sampling`` by name.
    """

    profile: RunProfile
    thresholds: ThresholdProfile | None = None
    seed: int = 0
    out_dir: Path = Path("out")
    scheduler: str | None = None
    budgets: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.profile, RunProfile):
            raise InvalidArgument(f"RunContext: profile is a RunProfile (a name: RunContext.named), "
                                  f"not {type(self.profile).__name__}")

    @classmethod
    def named(cls, name: str, **kw) -> RunContext:
        """The context of the registered profile ``name``: its RunProfile and its thresholds profile."""
        from proofs_numeric.searches.section import THRESHOLD_PROFILES
        profile = profile_named(name)
        return cls(profile, THRESHOLD_PROFILES[name], **kw)

    def budget(self, name: str) -> int:
        """A sample count of the profile (``profile.sampling``), unless overridden in ``budgets``."""
        return int(self.budgets.get(name, getattr(self.profile.sampling, name)))


# ---- printed equations and bounds (analysis/) ---------------------------------------------------------


def check_equations(ctx: RunContext) -> list[Verdict]:
    from analysis.checks import equation_verdicts
    out = []
    for v in equation_verdicts():
        kind = as_kind("equation", v.verdict)
        if kind is Kind.PROVED and not v.symbolic:
            kind = Kind.SUPPORTED  # equality seen only numerically: evidence, not proof
        pts = sum(c.comparison.points for c in v.checks)
        fail = v.failing[0] if v.failing else None
        if fail is not None:
            cmp = fail.comparison
            summary = (f"{fail.instance}, {fail.link}: lhs {cmp.lhs_at_witness} vs rhs {cmp.rhs_at_witness} "
                       f"(ratio {cmp.ratio_at_witness})")
            witness = {"instance": fail.instance, "link": fail.link, "point": cmp.witness, "lhs": cmp.lhs_at_witness,
                       "rhs": cmp.rhs_at_witness, "ratio": cmp.ratio_at_witness, "difference": cmp.difference,
                       "check": "printed side minus derived side != 0, re-evaluated at twice the precision"}
        else:
            summary = v.method
            witness = {}
        out.append(Verdict(f"eq:{v.label}", {"potential": v.potential, "edge_sum": v.convention, "field": "generic"},
                           kind, Evidence(method=f"sympy derivation vs printed form ({v.method})", summary=summary,
                                          samples=pts, domain=v.domain,
                                          witness=witness, details={"note": v.note}), "analysis.checks"))
    return out


def check_structured(ctx: RunContext) -> list[Verdict]:
    """Symbolic proof of the closed form of V' by lemmas (analysis.structured), for the two printed forms it
    settles: eq. (V_dot_final~agent_sum) and eq. (V_dot_X_part)."""
    from analysis.structured import prove_vdot_closed_form
    out = []
    for pot in ("quadratic", "log_barrier"):
        lemmas = prove_vdot_closed_form(pot)
        ok = all(lem.proved for lem in lemmas)
        failed = [f"{lem.name} ({lem.instance})" for lem in lemmas if not lem.proved]
        ev = Evidence(method="structured symbolic proof (lemmas L1-L4 of analysis.structured)",
                      summary=(f"{len(lemmas)} lemmas proved symbolically on P3 and K3" if ok
                               else f"lemmas not shown: {failed}"), samples=0,
                      domain="generic C^2 field; instances path P3, triangle K3",
                      reason="" if ok else "a lemma was not reduced to 0 by sympy",
                      details={"lemmas": [f"{lem.name} [{lem.instance}]: {'proved' if lem.proved else 'not shown'}"
                                          for lem in lemmas]})
        kind = Kind.PROVED if ok else Kind.INCONCLUSIVE
        out.append(Verdict("eq:V_dot_final~agent_sum", {"potential": pot, "edge_sum": "ordered", "field": "generic"},
                           kind, ev, "analysis.structured"))
        out.append(Verdict("eq:V_dot_X_part", {"potential": pot, "edge_sum": "n/a", "field": "generic"},
                           kind, ev, "analysis.structured"))
    return out


def check_bounds(ctx: RunContext) -> list[Verdict]:
    from analysis.checks import bound_checks
    return [Verdict(b.label, {"scope": "symbolic, all real d / e, lambda > 0"},
                    Kind.PROVED if b.verdict == "equal" else Kind.FALSIFIED,
                    Evidence(method=b.method, summary=b.detail), "analysis.bound_checks") for b in bound_checks()]


def _lazy(module: str, fn: str, **kw):
    def run(ctx: RunContext) -> list[Verdict]:
        try:
            mod = importlib.import_module(module)
        except ImportError as exc:
            return [Verdict(f"checker:{module}", {}, Kind.INCONCLUSIVE,
                            Evidence(method=module, summary="checker not available", reason=str(exc)), module)]
        return getattr(mod, fn)(ctx.profile, **{k: getattr(ctx, v) for k, v in kw.items()})
    return run


_STATIONARY_IDS = {("asp",): "thm1_invariant_set_only_e0", ("fixed",): "extra:standard_law_invariant_set"}


def check_stationary(ctx: RunContext) -> list[Verdict]:
    out = []
    for v in _lazy("proofs_numeric.equilibria.stationary", "stationary_verdicts")(ctx):
        if v.claim_id == "invariant_set_only_e0":
            cid = _STATIONARY_IDS.get((v.params.get("policy"),), "thm1_invariant_set_only_e0")
            v = Verdict(cid, v.params, v.kind, v.evidence, v.checker)
        out.append(v)
    return out


# ---- pointwise identities at random states ---------------------------------------------------------------

@settings_type("pointwise")
@dataclass(frozen=True)
class PointwiseOptions:
    """Named thresholds and domain of :func:`check_pointwise`.

    Attributes
    ----------
    ad_rel : float
        |closed form - AD| / max(1, |AD|) below this: the closed form of V' agrees with CasADi AD.
    sign_rel : float
        A term of eq. (V_dot_final) counts as positive above sign_rel x max(1, |t1|, |t2|) (rounding).
    mu_min : float
        States with some mu_ij below this are skipped (mu = 0 is a singularity of the kernels).
    n_range : (int, int)
        N drawn from [lo, hi).
    edge_prob : float
        Each pair is an edge with this probability.
    """

    ad_rel: float = 1e-8
    sign_rel: float = 1e-12
    mu_min: float = 1e-3
    n_range: tuple = (3, 7)
    edge_prob: float = 0.6


POINTWISE = PointwiseOptions()

def check_pointwise(ctx: RunContext) -> list[Verdict]:
    """Closed-form dV/dt against CasADi AD, and the sign of each term of eq. (V_dot_final), at random states."""
    from analysis.model import build_model
    from analysis.system import ad_vdot, build_system
    rng = np.random.default_rng(ctx.seed + 11)
    n_states = ctx.budget("pointwise_states")
    tol = POINTWISE
    out = []
    for field_name in ("quadratic", "cubic"):
        for pot in ("quadratic", "log_barrier"):
            model = build_model(field_name, "asp", pot)
            worst_rel, worst_pos, count, bad = 0.0, -math.inf, 0, None
            for _ in range(n_states):
                n = int(rng.integers(*tol.n_range))
                edges = [(i, j) for i in range(n) for j in range(i + 1, n) if rng.random() < tol.edge_prob] or [(0, 1)]
                sys_ = build_system(model, n, edges)
                z = np.r_[rng.uniform(-2, 2, 2 * n), rng.uniform(-math.pi, math.pi, n),
                          rng.uniform(-3, 5, len(sys_.edges))]
                mu = np.asarray(sys_.edge_metrics(z, [2.0, 1.0, 1.0, 1e9])[0]).ravel()
                if mu.min() < tol.mu_min:
                    continue
                p = [2.0, float(rng.uniform(0.1, 2.0)), float(rng.uniform(0.5, 2.0)), float(1.5 * mu.max() + 1.0)]
                closed = float(sys_.Vdot(z, p))
                ad = float(ad_vdot(sys_)(z, p))
                rel = abs(closed - ad) / max(1.0, abs(ad))
                t1, t2 = (float(t) for t in sys_.Vdot_terms(z, p))
                scale = tol.sign_rel * max(1.0, abs(t1), abs(t2))
                count += 1
                worst_rel = max(worst_rel, rel)
                worst_pos = max(worst_pos, max(t1, t2))
                if max(t1, t2) > scale and bad is None:
                    bad = {"n": n, "edges": [list(e) for e in sys_.edges], "z": z.tolist(), "p": p, "terms": [t1, t2]}
            params = {"field": field_name, "potential": pot, "policy": "asp", "scope": "random states, N=3..6"}
            dom = "x,y in [-2,2], theta in [-pi,pi], d in [-3,5], lambda in [0.1,2], k_f in [0.5,2], r = 1.5 max mu + 1"
            ok = worst_rel < tol.ad_rel
            out.append(Verdict("Vdot_closed_form", params, Kind.SUPPORTED if ok else Kind.FALSIFIED,
                               Evidence(method="CasADi AD (jtimes) vs generated closed form", samples=count, domain=dom,
                                        summary=f"max relative difference {worst_rel:.1e} over {count} random states",
                                        tolerances={"rel": tol.ad_rel}), "pointwise"))
            out.append(Verdict("thm1_V_nonincreasing", params, Kind.SUPPORTED if bad is None else Kind.FALSIFIED,
                               Evidence(method="sign of both terms of eq. (V_dot_final) at random states", samples=count,
                                        domain=dom, summary=f"largest term value {worst_pos:.3e} (must be <= 0) over "
                                        f"{count} states", witness=bad or {}), "pointwise"))
    return out


def compose_proofs(verdicts: list[Verdict]) -> list[Verdict]:
    """Proofs by composition: V' <= 0 follows from the symbolic identity eq. (V_dot_final~agent_sum)
    (checked on P3 and K3) and the interval certificates K > 0 and H >= 0."""
    out = []
    for pot in ("quadratic", "log_barrier"):
        ident = [v for v in verdicts if v.claim_id == "eq:V_dot_final~agent_sum" and v.params.get("potential") == pot
                 and v.params.get("edge_sum") == "ordered"]
        K = [v for v in verdicts if v.claim_id == "K_ij_positive"]
        H = [v for v in verdicts if v.claim_id == "H_ij_nonneg" and v.params.get("potential") in (pot, None)]
        parts = ident + K + H
        if not (ident and K and H):
            continue
        from proofs_numeric.core.verdict import combine
        ident_kind = combine(ident)  # a symbolic proof of the identity settles it even if sampling also ran
        kinds = {ident_kind} | {v.kind for v in K + H}
        # the composite is as strong as its weakest part: all proved -> PROVED; proved/supported -> SUPPORTED
        kind = (Kind.PROVED if kinds == {Kind.PROVED} else
                Kind.SUPPORTED if kinds <= {Kind.PROVED, Kind.SUPPORTED} else Kind.INCONCLUSIVE)
        weak = "; ".join([f"eq:V_dot_final~agent_sum: {ident_kind.value}"] if ident_kind is not Kind.PROVED else []
                         + [f"{v.claim_id} {v.params.get('potential', '')}: {v.kind.value} ({v.evidence.method})"
                            for v in K + H if v.kind is not Kind.PROVED])
        out.append(Verdict("thm1_V_nonincreasing", {"potential": pot, "field": "generic", "scope": "graphs P3, K3"},
                           kind,
                           Evidence(method="composition: identity eq. (V_dot_final~agent_sum) + interval certificates",
                                    summary="V' = -sum_i (2k_f/N_i) E_i^2 - d_nom sum H K, with K > 0 and H >= 0 (arb)"
                                    + (f"; not all parts proved: {weak}" if weak else ""),
                                    reason="" if kind is not Kind.INCONCLUSIVE else weak,
                                    details={"components": [f"{v.claim_id} {v.params} [{v.checker}]: {v.kind.value}"
                                                            for v in parts]}),
                           "compose"))
    return out


def _traces(ctx):
    from proofs_numeric.measures.trace_checks import trace_verdicts
    return trace_verdicts(ctx)


def _simulation_section(ctx):
    from proofs_numeric.measures.trace_checks import simulation_section_verdicts
    return simulation_section_verdicts(ctx)


def _properties(ctx):
    from proofs_numeric.sampling.properties import property_verdicts
    return property_verdicts(ctx)


CHECKERS = {
    "equations": check_equations,
    "bounds": check_bounds,
    "structured": check_structured,
    "certificates": _lazy("proofs_numeric.proofs.certificates", "certificate_verdicts"),
    "feasibility": _lazy("proofs_numeric.equilibria.feasibility", "feasibility_verdicts"),
    "stationary": check_stationary,
    "pointwise": check_pointwise,
    "traces": _traces,
    "simulation_section": _simulation_section,
    "properties": _properties,
    "campaigns": _lazy("proofs_numeric.searches.campaign", "campaign_verdicts", scheduler="scheduler", out_dir="out_dir"),
    # Theorem 2's claims at N = 10 ... 1000 on the seeded lattice, on Dask like the campaigns
    "scale": _lazy("proofs_numeric.sampling.scale", "scale_verdicts", scheduler="scheduler", out_dir="out_dir"),
    # toolkit proposals (issue 22): the self-contained parts; the composed proofs follow compose_proofs
    "proposals": _lazy("proofs_numeric.proofs.surviving", "proposal_verdicts"),
}
