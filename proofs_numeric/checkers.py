"""Checkers: each turns computation into :class:`~proofs_numeric.core.verdict.Verdict` objects.

:data:`CHECKERS` is the table the ledger runs: one :class:`Checker` row per checker (its name, its function,
the tolerance objects it is given, what it takes from the run, the checkers whose verdicts it composes, whether
its work runs on Dask in the background), in the style of CVXPY's solver and canonicalisation tables. A new
checker is one row; :func:`proofs_numeric.ledger.needed_checkers` and :func:`~proofs_numeric.ledger.run_checkers`
read nothing else. Functions of other modules are named by their dotted path and imported when the row runs,
so that one missing optional piece makes its claims INCONCLUSIVE instead of breaking the ledger.
"""
from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexflock_base.errors import InvalidArgument
from proofs_numeric.core.profiles import RunProfile, profile_named
from proofs_numeric.core.rules import RULES
from proofs_numeric.core.verdict import Evidence, Kind, Verdict, as_kind


@dataclass(frozen=True)
class RunContext:
    """Options shared by the checkers of one ledger run.

    ``profile`` is the profile's name; it is decoded once, here, into ``settings`` (a
    :class:`~proofs_numeric.core.profiles.RunProfile`) which the checkers read. ``budgets`` overrides sample
    counts of ``settings.sampling`` by name.
    """

    profile: str = "quick"
    seed: int = 0
    out_dir: Path = Path("out")
    scheduler: str | None = None
    budgets: dict = field(default_factory=dict)
    settings: RunProfile = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "settings", profile_named(self.profile))

    def budget(self, name: str) -> int:
        """A sample count of the profile (``settings.sampling``), unless overridden in ``budgets``."""
        return int(self.budgets.get(name, getattr(self.settings.sampling, name)))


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


_STATIONARY_IDS = {("asp",): "thm1_invariant_set_only_e0", ("fixed",): "extra:standard_law_invariant_set"}


def check_stationary(settings: RunProfile) -> list[Verdict]:
    """The stationary-set search's verdicts, each filed under the claim of its policy (ASP: Theorem 1's
    invariant set; the fixed spacing: the standard law's, an extra)."""
    from proofs_numeric.equilibria.stationary import stationary_verdicts
    out = []
    for v in stationary_verdicts(settings):
        if v.claim_id == "invariant_set_only_e0":
            cid = _STATIONARY_IDS.get((v.params.get("policy"),), "thm1_invariant_set_only_e0")
            v = Verdict(cid, v.params, v.kind, v.evidence, v.checker)
        out.append(v)
    return out


# ---- pointwise identities at random states ---------------------------------------------------------------

@dataclass(frozen=True)
class PointwiseTolerances:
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


POINTWISE = PointwiseTolerances()

def check_pointwise(ctx: RunContext, *, tol: PointwiseTolerances = POINTWISE) -> list[Verdict]:
    """Closed-form dV/dt against CasADi AD, and the sign of each term of eq. (V_dot_final), at random states."""
    from analysis.model import build_model
    from analysis.system import ad_vdot, build_system
    rng = np.random.default_rng(ctx.seed + 11)
    n_states = ctx.budget("pointwise_states")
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


# ---- the table ---------------------------------------------------------------------------------------------

#: what a row can take from the run: name -> fn(run context, verdicts of the checkers before it)
INPUTS: dict[str, Callable] = {
    "context": lambda ctx, verdicts: ctx,                 # the whole RunContext
    "settings": lambda ctx, verdicts: ctx.settings,       # its RunProfile
    "scheduler": lambda ctx, verdicts: ctx.scheduler,     # a Dask scheduler address, or None
    "out_dir": lambda ctx, verdicts: ctx.out_dir,         # where witnesses go
    "verdicts": lambda ctx, verdicts: verdicts,           # what a composition composes
}


@dataclass(frozen=True)
class Checker:
    """One row of :data:`CHECKERS`.

    Attributes
    ----------
    name : str
        What claims list in ``Claim.checkers``; the key of its seconds in the manifest's ``checker_seconds``.
    function : callable or str
        ``fn(first, **keywords) -> list[Verdict]``, or its dotted path ``"package.module.function"``, imported
        when the row runs (an import that fails gives one INCONCLUSIVE verdict ``checker:NAME``).
    tolerances : dict
        keyword -> the object of named tolerances the function is given (by that keyword); empty when the
        function reads only its own module's defaults and the profile.
    takes : tuple of str
        What it takes from the run (:data:`INPUTS`): the first positionally, the others by keyword.
    needs : tuple of str
        The checkers whose verdicts it composes; with ``"verdicts"`` in ``takes`` only. They run whenever it
        runs, and it runs after every checker that is not a composition.
    background : bool
        Its work runs in other processes (Dask workers): it starts first and overlaps the others.
    """

    name: str
    function: Callable | str
    tolerances: dict = field(default_factory=dict)
    takes: tuple = ("context",)
    needs: tuple = ()
    background: bool = False

    def __post_init__(self):
        unknown = [t for t in self.takes if t not in INPUTS]
        if not self.takes or unknown:
            raise InvalidArgument(f"checker {self.name!r}: takes {self.takes!r}; known inputs: {', '.join(INPUTS)}")
        if bool(self.needs) and not self.composes:
            raise InvalidArgument(f"checker {self.name!r} needs {self.needs!r} but does not take their verdicts")
        if self.composes and self.background:
            raise InvalidArgument(f"checker {self.name!r}: a composition runs here, on the verdicts, not on Dask")

    @property
    def composes(self) -> bool:
        """It composes the verdicts of other checkers (runs after them)."""
        return "verdicts" in self.takes

    def resolve(self) -> Callable:
        """The function (imported now when the row names it by its dotted path)."""
        if callable(self.function):
            return self.function
        module, _, name = self.function.rpartition(".")
        return getattr(importlib.import_module(module), name)

    def run(self, ctx, verdicts: tuple = ()) -> list[Verdict]:
        """The row's verdicts for run context ``ctx`` (``verdicts``: those of the checkers run before it)."""
        try:
            fn = self.resolve()
        except ImportError as exc:
            return [Verdict(f"checker:{self.name}", {}, Kind.INCONCLUSIVE,
                            Evidence(method=str(self.function), summary="checker not available", reason=str(exc)),
                            self.name)]
        first, *rest = self.takes
        return fn(INPUTS[first](ctx, verdicts), **{k: INPUTS[k](ctx, verdicts) for k in rest}, **self.tolerances)


#: the checker table: name -> row (the compositions run in this order, after every other row)
CHECKERS: dict[str, Checker] = {row.name: row for row in (
    Checker("equations", check_equations),
    Checker("bounds", check_bounds),
    Checker("structured", check_structured),
    Checker("certificates", "proofs_numeric.proofs.certificates.certificate_verdicts", takes=("settings",)),
    Checker("feasibility", "proofs_numeric.equilibria.feasibility.feasibility_verdicts", takes=("settings",)),
    Checker("stationary", check_stationary, takes=("settings",)),
    Checker("pointwise", check_pointwise, {"tol": POINTWISE}),
    Checker("traces", "proofs_numeric.measures.trace_checks.trace_verdicts"),
    Checker("simulation_section", "proofs_numeric.measures.trace_checks.simulation_section_verdicts"),
    Checker("properties", "proofs_numeric.sampling.properties.property_verdicts"),
    Checker("campaigns", "proofs_numeric.searches.campaign.campaign_verdicts",
            takes=("settings", "scheduler", "out_dir"), background=True),
    # Theorem 2's claims at N = 10 ... 1000 on the seeded lattice, on Dask like the campaigns
    Checker("scale", "proofs_numeric.sampling.scale.scale_verdicts", {"rules": RULES},
            takes=("settings", "scheduler", "out_dir"), background=True),
    # toolkit proposals (issue 22): the self-contained parts ...
    Checker("proposals", "proofs_numeric.proofs.surviving.proposal_verdicts", takes=("settings",)),
    # ... and the proofs composed from PROVED verdicts of this run
    Checker("composed_proofs", compose_proofs, takes=("verdicts",),
            needs=("equations", "structured", "certificates")),
    Checker("composed_proposals", "proofs_numeric.proofs.surviving.compose_proposals", takes=("verdicts",),
            needs=("equations", "structured", "certificates", "bounds", "proposals")),
)}
