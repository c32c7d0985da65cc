"""Theorem 1, Theorem 2 and Lemma 1 as trees of proof steps (data only; verdicts: :mod:`proofs_numeric.assessment.assessment`).

Each printed proof is cut into its inferences. A :class:`Step` names its premises (hypotheses of the
statement or earlier steps), its conclusion, the ledger claims whose results bear on it (``evidence``), and
how its verdict is computed (``rule``, an entry of :data:`proofs_numeric.assessment.assessment.STEP_RULES`). The
statement's verdict comes from the statement claims; a step's verdict is separate: "valid" (proved, with
the method), "invalid" (with a counterexample that satisfies the step's premises) or "unverified".

``role`` "boundedness" marks the step that asserts every trajectory is bounded: a witness that escapes to
infinity (d_ij drifting, s_ij saturated) falsifies that step, never the steps that assumed it
(:mod:`proofs_numeric.assessment.attribution`).
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["THEOREMS", "Step", "Theorem", "theorem_of_claim"]


@dataclass(frozen=True)
class Step:
    """One inference of a printed proof.

    Attributes
    ----------
    id : str
    text : str
        The inference as the proof makes it.
    premises : tuple of str
        Hypothesis ids ("H1", ...) of the theorem and ids of earlier steps.
    conclusion : str
    evidence : tuple of str
        Ledger claim ids whose results decide or illustrate this step.
    rule : str
        How the verdict is computed (key of ``assessment.STEP_RULES``).
    role : str
        "inference", "boundedness" or "conclusion".
    implicit : tuple of str
        Ids of implicit hypotheses (:mod:`proofs_numeric.proofs.implicit`) the step uses.
    """

    id: str
    text: str
    premises: tuple
    conclusion: str
    evidence: tuple = ()
    rule: str = "unverified"
    role: str = "inference"
    implicit: tuple = ()


@dataclass(frozen=True)
class Theorem:
    """A statement with its hypotheses, its statement claims and its proof tree.

    ``scope`` decides which witnesses belong to the theorem: a dict of param name -> allowed values
    (a witness outside it is outside the theorem's hypotheses and falsifies none of its steps).
    """

    id: str
    location: str
    statement: str
    hypotheses: tuple          # ((id, text), ...)
    statement_claims: tuple
    steps: tuple
    scope: tuple = ()          # ((param, (allowed, ...)), ...)

    def step(self, sid: str) -> Step:
        return next(s for s in self.steps if s.id == sid)

    @property
    def boundedness_step(self) -> Step | None:
        return next((s for s in self.steps if s.role == "boundedness"), None)


THEOREM1 = Theorem(
    "theorem1", "Theorem 1 (Sec. III)",
    "static connected undirected graph, ASP, P_i strictly convex in e with minimum at 0: "
    "lim sum_{(i,j) in E} e_ij = 0 (read: every e_ij -> 0, see the readings)",
    (("H1", "the undirected graph G is static and connected"),
     ("H2", "adaptive spacing policy eqs. (D*), (sij), (d_dot) with lambda > 0 ('any positive constant')"),
     ("H3", "P_i is a strictly convex, differentiable function of e_ij with its minimum at 0")),
    ("thm1_convergence", "thm1_lambda_any_positive"),
    (
        Step("T1.1", "dV/dt = -sum_i (2k_f/N_i) E_i^2 - d_nom sum H_ij K_ij <= 0 (eq. V_dot_final)", ("H2", "H3"),
             "V is non-increasing along the closed loop", ("thm1_V_nonincreasing", "Vdot_closed_form"),
             "proved_by_claims"),
        Step("T1.2", "V non-increasing, hence z = (x, y, cos, sin) is bounded", ("T1.1",), "z(t) is bounded",
             ("thm1_z_bounded",), "sublevel_sets", implicit=("V_radially_unbounded",)),
        Step("T1.3", "LaSalle needs every state trajectory bounded; the proof takes z bounded as that",
             ("T1.2",), "every state, including the auxiliary d_ij (not in z), is bounded",
             ("thm1_full_state_bounded",), "boundedness", role="boundedness", implicit=("d_bounded",)),
        Step("T1.4", "LaSalle's invariance principle: trajectories approach the largest invariant set in {V' = 0}",
             ("T1.1", "T1.3"), "omega-limit set in the largest invariant subset of {V' = 0}", (), "cited"),
        Step("T1.5", "in {V' = 0}: H_ij K_ij = 0 holds only at e_ij = 0 (dP/de = 0 iff e = 0, K > 0)",
             ("H3", "finite state (d finite, so K_ij > 0)"), "e = 0 on the invariant set",
             ("thm1_invariant_set_only_e0", "K_ij_positive", "H_ij_nonneg", "dPde_zero_iff_e_zero"),
             "proved_by_claims"),
        Step("T1.6", "E_i = 0: Case 1 (dP/de = 0) or Case 2 (dP/de != 0, omega_i != 0, not invariant)",
             ("T1.4",), "only Case 1 is invariant", ("extra:standard_law_invariant_set",), "case_analysis",
             implicit=("hessian_nonsingular",)),
        Step("T1.7", "hence every e_ij -> 0", ("T1.4", "T1.5"), "the statement", ("thm1_convergence",),
             "statement", role="conclusion"),
    ),
    scope=(("policy", ("asp",)), ("potential", ("quadratic",)), ("graph", ("complete", "static"))),
)

THEOREM2 = Theorem(
    "theorem2", "Theorem 2 (Sec. IV)",
    "G(t0) connected, radius graph N_i(t) = {j: r - mu_ij > 0}, 0 < lambda <= ln(r/d_nom), potential "
    "(potential_constr): G(t) stays connected and the flocking errors converge",
    (("H1", "G(t0) is connected"), ("H2", "radius graph with range r; edges join and leave with the range"),
     ("H3", "0 < lambda <= ln(r/d_nom)"), ("H4", ("P_i >= 0 with P -> 0 as e -> 0 and P -> inf as c -> 0 or mu -> 0 "
                                             "(eq. potential_constr)"))),
    ("thm2_connectivity", "thm2_convergence"),
    (
        Step("T2.1", "on [t_k, t_k+1): dV/dt has the form of eq. (V_dot_final), <= 0", ("H4",),
             "V non-increasing between switches", ("thm2_V_nonincreasing_between", "thm1_V_nonincreasing"),
             "proved_by_claims"),
        Step("T2.2", "V (hence every P_i) stays bounded by its initial value over all t, across switches",
             ("T2.1", "H2"), "P_i bounded for all t", ("thm2_V_nonincreasing_across",), "finite_witness",
             implicit=("join_potential_finite",)),
        Step("T2.3", "P_i bounded and P -> inf at c -> 0 or mu -> 0: connected agents never reach r or 0",
             ("T2.2", "H4"), "E(t_k) subset of E(t_k+1): no edge is removed", ("thm2_edges_never_removed",),
             "barrier_limits"),
        Step("T2.4", "D*_ij < r requires d_nom e^lambda <= r, i.e. lambda <= ln(r/d_nom)", ("H3",),
             "D* < r on every edge", ("lambda_condition", "Dstar_range"), "proved_by_claims"),
        Step("T2.5", "edges never removed and G(t0) connected: G(t) connected", ("T2.3", "H1"),
             "connectivity preservation", ("thm2_connectivity",), "elementary"),
        Step("T2.6", "finitely many agents and no removal: finitely many switches, graph fixed from t_p",
             ("T2.3",), "G(t) = G(t_p) for t >= t_p", ("thm2_finite_switches",), "elementary"),
        Step("T2.7", "on [t_p, inf) LaSalle applies as in Theorem 1 (every state bounded)", ("T2.6",),
             "every state, including d_ij, is bounded on [t_p, inf)", (), "boundedness", role="boundedness",
             implicit=("d_bounded",)),
        Step("T2.8", "the invariant-set argument of Theorem 1 (T1.5) with the log-barrier potential",
             ("H4", "finite state"), "e = 0 on the invariant set",
             ("thm1_invariant_set_only_e0", "K_ij_positive", "H_ij_nonneg", "dPde_zero_iff_e_zero"),
             "proved_by_claims", implicit=("P_function_of_e_only",)),
        Step("T2.9", "hence flexible flocking cohesion: e_ij -> 0 on the final graph", ("T2.7", "T2.8"),
             "the statement (convergence part)", ("thm2_convergence",), "statement", role="conclusion"),
    ),
    scope=(("policy", ("asp",)), ("potential", ("log_barrier",))),
)

LEMMA1 = Theorem(
    "lemma1", "Lemma 1 (Sec. IV)",
    "with the potential (potential_constr) under Theorem 2's setting: mu_ij(t) != 0 for all pairs and t",
    (("H1", "the setting of Theorem 2"), ("H2", "potential (potential_constr): P -> inf as mu -> 0")),
    ("lemma1_collision",),
    (
        Step("L1.1", "P_i bounded (proved in Theorem 2) and P -> inf as mu -> 0: mu_ij != 0 for connected agents",
             ("theorem2:T2.2", "H2"), "no collision between connected agents", ("lemma1_collision",),
             "barrier_limits"),
        Step("L1.2", "non-connected agents have mu_ij >= r > 0 by the radius graph's definition", ("H1",),
             "no collision between non-connected agents", (), "elementary"),
        Step("L1.3", "hence mu_ij != 0 for every pair and all t", ("L1.1", "L1.2"), "the statement",
             ("lemma1_collision",), "statement", role="conclusion"),
    ),
    scope=(("potential", ("log_barrier",)),),
)

THEOREMS: dict[str, Theorem] = {t.id: t for t in (THEOREM1, THEOREM2, LEMMA1)}


def theorem_of_claim(cid: str) -> list[tuple[Theorem, Step]]:
    """The (theorem, step) pairs whose evidence names claim ``cid``."""
    return [(t, s) for t in THEOREMS.values() for s in t.steps if cid in s.evidence]
