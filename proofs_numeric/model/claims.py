"""The one claim registry: every claim of the paper, as data (id, location, statement, hypotheses, checkers).

A claim has no verdict field: verdicts come only from the checkers named here (see
:mod:`proofs_numeric.checkers`). Claims are parameterised: every verdict carries the parameter set
(field, potential, graph, N, lambda, scope) it speaks for. A claim that quantifies over initial conditions
carries its falsification search as a field (:class:`ClaimSearch`: what the robustness function encodes,
its kind, its measure and its search-space family); the campaigns search exactly those claims.
"""
from __future__ import annotations

from dataclasses import dataclass

from analysis.printed import EQUATIONS
from flexflock_base.errors import InvalidArgument
from proofs_numeric.core.profiles import CampaignProfile
from proofs_numeric.core.search_space import SearchSpace
from proofs_numeric.model.spaces import SPACES

__all__ = ["CLAIMS", "PROPOSALS", "SEARCHABLE", "Claim", "ClaimSearch", "claim_named"]


@dataclass(frozen=True)
class ClaimSearch:
    """How a campaign falsifies a claim.

    Attributes
    ----------
    encodes : str
        The statement the robustness function encodes (negative robustness iff violated).
    kind : str
        "safety" (one run), "convergence" (needs the drift rule on a longer horizon) or "comparison"
        (two laws from the same initial condition).
    measure : str
        An entry of :data:`proofs_numeric.measures.robustness.MEASURES` ("settling" for the comparison).
    family : str
        The search-space family (:data:`proofs_numeric.model.spaces.SPACES`).
    horizon : str
        The profile family whose horizon and budget the search uses (default: ``family``).
    min_reps : int
        The campaign runs at least this many replicates per method for this claim (the repaired claims: the
        median simulations to the first witness needs K >= 10 seeds), whatever the profile's K.
    extra_methods : tuple of str
        Search methods (:data:`proofs_numeric.core.searchers.METHODS`) run for this claim in addition to the
        profile's (the repaired claims: CMA-ES, the better search of issue 12 item 6).
    """

    encodes: str
    kind: str
    measure: str
    family: str
    horizon: str = ""
    min_reps: int = 0    #: at least this many replicates K per method (falsification power, issue 12 item 6)
    extra_methods: tuple = ()   #: search methods run for this claim besides the profile's

    @property
    def profile_family(self) -> str:
        return self.horizon or self.family


@dataclass(frozen=True)
class Claim:
    """One claim: where the paper states it, what it says, under which hypotheses, who checks it."""

    id: str
    location: str
    statement: str
    hypotheses: tuple
    group: str
    checkers: tuple
    search: ClaimSearch | None = None

    @property
    def kind(self) -> str:
        return self._search().kind

    @property
    def measure(self) -> str:
        return self._search().measure

    def _search(self) -> ClaimSearch:
        if self.search is None:
            raise InvalidArgument(f"claim {self.id!r} has no falsification search")
        return self.search

    def space(self, campaigns: CampaignProfile) -> SearchSpace:
        """The search space under ``campaigns`` (a run profile's campaign part): the family's builder at the
        profile's horizon for this claim."""
        if not isinstance(campaigns, CampaignProfile):
            raise InvalidArgument(f"claim {self.id!r}: space() takes a CampaignProfile, not {type(campaigns).__name__}")
        srch = self._search()
        return SPACES[srch.family](campaigns.horizon(srch.profile_family))


_T1 = ("static, connected undirected graph", "ASP (eqs. D*, sij, d_dot)", "potential strictly convex in e with minimum at 0")
_T2 = ("G(t0) connected", "radius graph N_i(t) = {j: r - mu_ij > 0}", "0 < lambda <= ln(r/d_nom)",
       "potential eq. (potential_constr)")

_T2_RATIONAL = ("G(t0) connected", "radius graph N_i(t) = {j: r - mu_ij > 0}", "0 < lambda <= ln(r/d_nom)",
                "potential p = r^2 e^2 / (2 mu (r - mu)) (rational barrier)",
                "join at mu = r (1 - join_margin) with d = join_d (finite join potential)")

_CLAIMS: list[Claim] = [
    Claim(f"eq:{e.label}", e.ref, f"printed equation {e.label}" + (f" ({e.note})" if e.note else ""),
          ("as printed; generic C^2 field; graphs P3 and K3",), "equations",
          ("equations", "structured") if e.label in ("V_dot_final~agent_sum", "V_dot_X_part") else ("equations",))
    for e in EQUATIONS
] + [
    Claim("sij_range", "eq. (sij)", "s_ij = exp(lambda tanh((d_ij - d_nom)/2)) lies in (e^-lambda, e^lambda)",
          ("lambda > 0",), "bounds", ("bounds", "certificates", "traces")),
    Claim("d_dot_range", "eq. (d_dot)", "d_ij-dot = tanh(e_ij/2) lies in (-1, 1)", (), "bounds", ("bounds", "certificates")),
    Claim("Dstar_range", "eq. (D*), Thm 2 proof", "D*_ij lies in (d_nom e^-lambda, d_nom e^lambda)", ("lambda > 0",),
          "bounds", ("bounds", "certificates")),
    Claim("K_ij_positive", "proof of Thm 1, K_ij", "K_ij = ds_ij/dd_ij > 0", (), "bounds", ("certificates",)),
    Claim("H_ij_nonneg", "proof of Thm 1, H_ij", "H_ij(e) = dP_i/de_ij tanh(e_ij/2) >= 0 with H(0) = 0", (),
          "bounds", ("certificates",)),
    Claim("dPde_zero_iff_e_zero", "proof of Thm 1, invariant set", "dP_i/de_ij = 0 iff e_ij = 0", (), "bounds",
          ("certificates",)),
    Claim("p_strictly_convex_in_e", "proof of Thm 1", "P_i strictly convex in e_ij (dP/de non-decreasing)", (),
          "bounds", ("certificates",)),
    Claim("lambda_condition", "Thm 2 proof", "lambda <= ln(r/d_nom) implies D*_ij < r", ("lambda > 0",), "bounds",
          ("certificates",)),
    Claim("Vdot_closed_form", "eqs. (V_dot)-(V_dot_final), derived",
          "closed-form dV/dt equals grad V . f (CasADi AD) along the closed loop", (), "theorem1", ("pointwise",)),
    Claim("thm1_V_nonincreasing", "Thm 1 proof, eq. (V_dot_final)", "dV/dt <= 0 along the closed loop: both terms of "
          "eq. (V_dot_final) are non-positive", _T1, "theorem1", ("pointwise", "traces", "composed_proofs")),
    Claim("thm1_z_bounded", "Thm 1 proof, after (V_dot_final)", "the state z = (x, y, cos, sin) is bounded for all t",
          _T1, "theorem1", ("traces",)),
    Claim("thm1_full_state_bounded", "Thm 1 proof (LaSalle needs it)", "all state trajectories are bounded, "
          "including the auxiliary d_ij (which is not in z)", _T1, "theorem1", ("traces", "properties")),
    Claim("thm1_invariant_set_only_e0", "Thm 1 proof, Case 1 / Case 2", "the largest invariant set in {dV/dt = 0} "
          "contains only e = 0", _T1, "theorem1", ("stationary",)),
    Claim("thm1_convergence", "Theorem 1", "e_ij -> 0 for every edge (the statement: sum of e_ij -> 0)", _T1,
          "theorem1", ("traces", "properties", "campaigns")),
    Claim("thm1_lambda_any_positive", "Sec. III-A, after eq. (d_dot)", "for a static graph lambda can be any "
          "positive constant", _T1, "theorem1", ("feasibility",)),
    Claim("feasibility_threshold", "Sec. III-A (derived)", "smallest lambda admitting an e = 0 configuration "
          "(complete graph)", (), "theorem1", ("feasibility",)),
    Claim("thm2_connectivity", "Theorem 2", "G(t) stays connected for all t", _T2, "theorem2", ("traces", "campaigns", "scale")),
    Claim("thm2_edges_never_removed", "Thm 2 proof", "E(t_k) is a subset of E(t_k+1): no edge is ever removed", _T2,
          "theorem2", ("traces", "campaigns", "scale")),
    Claim("thm2_finite_switches", "Thm 2 proof", "finitely many switches; the graph becomes fixed at some t_p", _T2,
          "theorem2", ("traces",)),
    Claim("thm2_V_nonincreasing_between", "Thm 2 proof, eq. (V_dot_conn)", "V non-increasing on each [t_k, t_k+1)",
          _T2, "theorem2", ("traces",)),
    Claim("thm2_V_nonincreasing_across", "Thm 2 proof (boundedness of P_i over all t)", "V stays bounded by its "
          "initial value across switches (V non-increasing at switching times)", _T2, "theorem2",
          ("traces", "campaigns", "scale")),
    Claim("thm2_convergence", "Theorem 2", "flexible flocking cohesion: e_ij -> 0 on the final graph", _T2,
          "theorem2", ("traces", "stationary", "campaigns", "scale")),
    Claim("lemma1_collision", "Lemma 1", "mu_ij(t) != 0 for all pairs and t (collision avoidance)", _T2, "lemma1",
          ("traces", "campaigns", "scale")),
    Claim("sim_E_values", "Sec. V, Fig. 1(f)", "final deviation energies E_f = 0.57 (flexible) and E_s = 0.33 "
          "(standard)", ("N = 5 complete, J = -y^3 - 2(x^2 + y), d_nom = 2, lambda = 1, d(t0) = 0",), "simulation",
          ("simulation_section",)),
    Claim("sim_E_small", "Sec. V", "both laws reach E <= eps^2 d_nom^2 with eps << 1", ("as sim_E_values",),
          "simulation", ("simulation_section",)),
    Claim("sim_faster_convergence", "Sec. V, Fig. 1(f)", "the flexible law converges faster than the standard one",
          ("as sim_E_values",), "simulation", ("simulation_section", "campaigns")),
    Claim("sim_switching_safe", "Sec. V, Fig. 2(d)", "no collision and no connectivity loss: 0 < mu_ij < r "
          "during the switching run", ("N = 5, r = 10, log barrier, connected incomplete G(0)",), "simulation",
          ("simulation_section",)),
    Claim("sim_switching_converges", "Sec. V, Fig. 2(b)-(c)", "the final topology is fixed and complete and the "
          "spacing errors converge", ("as sim_switching_safe",), "simulation", ("simulation_section",)),
]

#: repaired statements (issue 12): an added or changed hypothesis the evidence points to, run through the same
#: campaigns; a falsified repair keeps its witness and is followed by the next one. Their group is the
#: theorem they repair (ids "repair_*", listed in REPAIRS_OF), so the ledger's group values do not change.
_REPAIRS: list[Claim] = [
    Claim("repair_thm1_feasible", "Theorem 1, repaired (hypothesis added)",
          "static complete graph, ASP, quadratic potential, lambda > lambda*_N = ln(rho_N)/2 (the feasibility "
          "threshold of the graph): every e_ij -> 0",
          _T1[:2] + ("potential eq. (poten)", ("lambda > lambda*_N (feasibility threshold, N = 4: 0.1733, "
                                                "N = 5: 0.2406)")), "theorem1", ("campaigns",)),
    Claim("repair_thm1_dichotomy", "Theorem 1, repaired (conclusion weakened; the next repair after "
          "repair_thm1_feasible)",
          "static connected graph, ASP, any lambda > 0: every edge ends with e_ij -> 0 or s_ij -> one of its bounds "
          "(d_ij -> +-inf): what LaSalle gives on the compactified state (s in [e^-lambda, e^lambda], K_s = 0 at "
          "the bounds) instead of the unbounded d",
          _T1, "theorem1", ("campaigns",)),
    Claim("repair_thm2_V_join_budget", "Theorem 2 proof, repaired (step T2.2)",
          "V(t) <= V(t0) + n_joins(t) x 2 p(r_join - D*_join, r_join): V, hence every P_i, stays bounded across "
          "switches when each join adds the finite potential of a joining edge (join at mu = r (1 - join_margin))",
          _T2 + ("join at mu = r (1 - join_margin) with d = join_d (finite join potential)",), "theorem2",
          ("campaigns", "scale")),
    # Theorem 2's convergence: the log barrier's spurious critical points in mu (root cause) are replaced by a
    # barrier whose only critical point is e = 0 (certificate), then the same campaigns are run
    Claim("repair_thm2_barrier_critical_points", "Theorem 2 proof, repaired (step T2.8, the potential)",
          "the per-edge potential p = r^2 e^2 / (2 mu (r - mu)) has dp/dmu = 0 on 0 < mu < r only at mu = D* (e = 0), "
          "for every D* in (0, r) (so for every admissible D* in (d_nom e^-lambda, d_nom e^lambda), "
          "0 < lambda <= ln(r/d_nom)); p -> inf as mu -> 0 or mu -> r for e != 0",
          ("0 < D* < r",), "theorem2", ("certificates",)),
    Claim("repair_thm2_rational_convergence", "Theorem 2, repaired (potential replaced, join rule made finite)",
          "G(t0) connected, radius graph, 0 < lambda <= ln(r/d_nom), potential p = r^2 e^2 / (2 mu (r - mu)), joins "
          "at mu = r (1 - join_margin): e_ij -> 0 on the final graph",
          _T2_RATIONAL, "theorem2", ("campaigns",)),
    Claim("repair_thm2_rational_connectivity", "Theorem 2, repaired (potential replaced, join rule made finite)",
          "G(t0) connected, radius graph, 0 < lambda <= ln(r/d_nom), potential p = r^2 e^2 / (2 mu (r - mu)), joins "
          "at mu = r (1 - join_margin): G(t) stays connected",
          _T2_RATIONAL, "theorem2", ("campaigns",)),
    Claim("repair_thm2_rational_feasible", "Theorem 2, repaired (the next repair after "
          "repair_thm2_rational_convergence: lambda above the feasibility threshold)",
          "as repair_thm2_rational_convergence with lambda > lambda*_N = ln(rho_N)/2 (the feasibility threshold of "
          "the complete graph on N agents, which covers every final graph): e_ij -> 0 on the final graph",
          _T2_RATIONAL + ("lambda > lambda*_N (N = 4: 0.1733, N = 5: 0.2406)",), "theorem2", ("campaigns",)),
    Claim("repair_thm2_rational_dichotomy", "Theorem 2, repaired (conclusion weakened; the next repair after "
          "repair_thm2_rational_feasible)",
          "as repair_thm2_rational_convergence, any 0 < lambda <= ln(r/d_nom): every edge of the final graph ends "
          "with e_ij -> 0 or s_ij -> one of its bounds (d_ij -> +-inf), the conclusion LaSalle gives on the "
          "compactified s (as repair_thm1_dichotomy)",
          _T2_RATIONAL, "theorem2", ("campaigns",)),
]

#: toolkit proposals (issue 22 item 4): the strongest repaired statements that survive, each with a short proof
#: composed from PROVED facts (proofs_numeric.proofs.surviving) -- NOT claims of the paper. Their location says
#: so; their group is the theorem they repair, listed in PROPOSALS.
_PROPOSAL = "toolkit proposal, not the paper's claim: "
_PROPOSALS: list[Claim] = [
    Claim("proposal_thm1_dichotomy", _PROPOSAL + "Theorem 1 repaired (proved by Barbalat's lemma)",
          "static graph, quadratic field, ASP, quadratic potential, any lambda > 0, the run defined for all t (no "
          "collision): on every edge H(e_ij) K(s_ij) -> 0, i.e. each edge is asymptotically at rest (e -> 0) or "
          "saturated (s at e^+-lambda, d -> +-inf)",
          _T1 + ("quadratic field (constant Hessian)", "no collision: mu_ij(t) > 0 for all t"), "theorem1",
          ("composed_proposals",)),
    Claim("proposal_thm1_saturation_below_threshold", _PROPOSAL + "Theorem 1's failure below lambda*_N, proved",
          "as proposal_thm1_dichotomy on the complete graph with lambda < lambda*_N: at every large t some edge "
          "with |e| >= d_nom (rho_N e^-lambda - e^lambda)/(1 + rho_N) has s at a bound: e cannot converge",
          _T1 + ("complete graph, N = 4 or 5", "lambda < lambda*_N"), "theorem1",
          ("composed_proposals",)),
    Claim("proposal_thm2_finite_join", _PROPOSAL + "Theorem 2 steps T2.2-T2.6 repaired (finite join rule), proved",
          "G(t0) connected, radius graph, 0 < lambda <= ln(r/d_nom), barrier potential (log or rational), join at "
          "mu = r (1 - m) with d = join_d: no edge ever leaves, G(t) stays connected, at most N(N-1)/2 - |E(t0)| "
          "switches, no collision, V(t) <= V(t0) + n_joins(t) 2 p_join",
          _T2[:3] + ("barrier potential: p -> inf as mu -> 0 or r (log barrier or rational barrier)",
                     "join at mu = r (1 - join_margin) with d = join_d (finite join potential)"), "theorem2",
          ("composed_proposals",)),
    Claim("proposal_thm2_dichotomy", _PROPOSAL + "Theorem 2's convergence repaired (dichotomy on the final graph), "
          "proved", "as proposal_thm2_finite_join in the quadratic field: on the final graph every edge is "
          "asymptotically at rest (e -> 0) or saturated (s at a bound)",
          _T2[:3] + ("barrier potential (log or rational)", "finite join rule", "quadratic field"), "theorem2",
          ("composed_proposals",)),
    Claim("proposal_thm2_join_e0", _PROPOSAL + "the referee's next repair of T2.2: a joining edge's d chosen so that "
          "it joins with e = 0", "a new edge's d is chosen with D*(d) = mu_join, so e = 0 at the join and V does "
          "not jump", _T2[:3] + ("join at mu = r (1 - join_margin) with D*(join_d) = mu_join",), "theorem2",
          ("proposals",)),
    Claim("proposal_thm2_log_barrier_region", _PROPOSAL + "Theorem 2 with the paper's log barrier: where spurious "
          "resting edges exist", "the region of (lambda, r, d_nom) in which a saturated edge of the log barrier has "
          "a critical point of p with e != 0 of the sign that keeps s at its bound; is any admissible lambda safe?",
          ("potential eq. (potential_constr)", "0 < lambda <= ln(r/d_nom)"), "theorem2", ("proposals",)),
]


@dataclass(frozen=True)
class _ThresholdClaims:
    """One repaired theorem's pair of combined statements with the computed thresholds
    (proofs_numeric.proofs.threshold_claims): ``proposal_thm<k>_threshold`` (lambda >= lambda_c_hi(N)) and
    ``proposal_thm<k>_threshold_lowered`` (the bracket's lower end); their verdicts come from the
    "thresholds" section, computed with the campaigns. The fields are what differs between the theorems."""

    k: int
    location: str           # after the proposal prefix
    statement: str
    hypotheses: tuple       # before "lambda >= lambda_c_<end>(N) (computed)"
    lowered_location: str   # ... "with the threshold lowered to lambda_c_lo(N) (the 'fails below' part ..."
    lowered_bound: str      # how the lowered statement writes its range of lambda
    repairs: str            # PROPOSALS' "what it repairs" of the first statement

    def claims(self) -> list[Claim]:
        tid, group = f"proposal_thm{self.k}_threshold", f"theorem{self.k}"
        return [Claim(tid, _PROPOSAL + self.location, self.statement,
                      self.hypotheses + ("lambda >= lambda_c_hi(N) (computed)",), group, ("campaigns",)),
                Claim(tid + "_lowered", _PROPOSAL + f"{self.lowered_location} with the threshold lowered to "
                      f"lambda_c_lo(N) (the 'fails below' part of {tid})",
                      f"as {tid} with {self.lowered_bound}, the lower end of the bracket",
                      self.hypotheses + ("lambda >= lambda_c_lo(N) (computed)",), group, ("campaigns",))]

    def proposals(self) -> dict:
        tid, theorem = f"proposal_thm{self.k}_threshold", f"theorem{self.k}"
        return {tid: (theorem, self.repairs), tid + "_lowered": (theorem, "statement: why lambda_c(N) cannot be lowered")}


_THRESHOLD_CLAIMS = (
    _ThresholdClaims(
        1, "Theorem 1 repaired with the computed threshold lambda_c(N)",
        "complete graph on N agents, ASP, quadratic potential, d(0) = d_nom: from every (sampled) initial state "
        "e_ij -> 0 for lambda_c_hi(N) <= lambda <= lambda_up, lambda_c_hi(N) the upper end of the computed bracket "
        "and lambda_up the upper end of the sampled range (N = 4, 5)",
        _T1 + ("complete graph, N = 4 or 5",), "Theorem 1", "lambda_c_lo(N) <= lambda",
        "statement: lambda >= lambda_c(N), computed"),
    _ThresholdClaims(
        2, "Theorem 2 repaired (rational barrier, finite join rule) with the computed threshold lambda_c(N)",
        "radius graph, G(t0) connected, rational barrier, joins at mu = r (1 - join_margin) with d = join_d: from "
        "every (sampled) initial state e_ij -> 0 on the final graph for lambda_c_hi(N) <= lambda <= lambda_up (the "
        "sampled range, below ln(r/d_nom)) (N = 4, 5)",
        _T2_RATIONAL, "Theorem 2 repaired", "lambda >= lambda_c_lo(N)",
        "statement (convergence): lambda >= lambda_c(N), computed"),
)
_PROPOSALS += [c for row in _THRESHOLD_CLAIMS for c in row.claims()]

#: proposal id -> (theorem, what it repairs)
PROPOSALS = {"proposal_thm1_dichotomy": ("theorem1", "statement: conclusion weakened to the LaSalle/Barbalat dichotomy"),
             "proposal_thm1_saturation_below_threshold": ("theorem1", "statement: why it fails below lambda*_N"),
             "proposal_thm2_finite_join": ("theorem2", "T2.2-T2.6 with a finite join rule"),
             "proposal_thm2_dichotomy": ("theorem2", "statement (convergence) weakened to the dichotomy"),
             "proposal_thm2_join_e0": ("theorem2", "T2.2: join with e = 0"),
             "proposal_thm2_log_barrier_region": ("theorem2", "T2.8: the log barrier's spurious critical points"),
             **{k: v for row in _THRESHOLD_CLAIMS for k, v in row.proposals().items()}}

_SEARCHES = {
    "thm1_convergence": ClaimSearch(
        "Theorem 1: static connected graph, ASP, any lambda > 0: every e_ij -> 0",
        "convergence", "convergence", "static"),
    "thm2_connectivity": ClaimSearch(
        "Theorem 2: initially connected radius graph, 0 < lambda <= ln(r/d_nom): the graph stays connected",
        "safety", "connectivity", "radius"),
    "thm2_edges_never_removed": ClaimSearch(
        "Theorem 2 (proof): an edge, once present, is never removed (r - mu_ij > 0 on every active edge)",
        "safety", "edges_kept", "radius"),
    "lemma1_collision": ClaimSearch(
        "Lemma 1: mu_ij != 0 for connected agents (collision avoidance)",
        "safety", "collision", "radius"),
    "thm2_V_nonincreasing_across": ClaimSearch(
        "Theorem 2 (proof): V does not increase across switches",
        "safety", "v_switch", "radius"),
    "thm2_convergence": ClaimSearch(
        "Theorem 2: flexible flocking cohesion, e_ij -> 0 on the final graph",
        "convergence", "convergence", "radius"),
    "sim_faster_convergence": ClaimSearch(
        "Section 5: the flexible law converges faster than the standard one (settling time of E_asp vs E_s, band SETTLING.band_dnom2 d_nom^2)",
        "comparison", "settling", "compare"),
    # repaired claims come last: the original claims' task ids, hence their seeds, do not move
    "repair_thm1_feasible": ClaimSearch(
        "Theorem 1 repaired: static complete graph, ASP, lambda > lambda*_N: every e_ij -> 0",
        "convergence", "convergence", "static_feasible", horizon="static", min_reps=10,
        extra_methods=("cma-es",)),
    "repair_thm1_dichotomy": ClaimSearch(
        "Theorem 1 repaired: every edge converges (|e| < conv_tol) or saturates (s at a bound)",
        "dichotomy", "dichotomy", "static"),
    "repair_thm2_V_join_budget": ClaimSearch(
        "Theorem 2 repaired step T2.2: V(t) <= V(t0) + n_joins(t) x (join potential)",
        "safety", "v_budget", "radius"),
    "repair_thm2_rational_convergence": ClaimSearch(
        "Theorem 2 repaired: rational barrier, 0 < lambda <= ln(r/d_nom), finite joins: e_ij -> 0 on the final graph",
        "convergence", "convergence", "radius_rational", horizon="static", min_reps=10,
        extra_methods=("cma-es",)),
    "repair_thm2_rational_connectivity": ClaimSearch(
        "Theorem 2 repaired: rational barrier, 0 < lambda <= ln(r/d_nom), finite joins: the graph stays connected",
        "safety", "connectivity", "radius_rational", horizon="radius"),
    "repair_thm2_rational_feasible": ClaimSearch(
        "Theorem 2 repaired: rational barrier, lambda*_N < lambda <= ln(r/d_nom), finite joins: e_ij -> 0",
        "convergence", "convergence", "radius_rational_feasible", horizon="static", min_reps=10,
        extra_methods=("cma-es",)),
    "repair_thm2_rational_dichotomy": ClaimSearch(
        "Theorem 2 repaired: every edge of the final graph converges (|e| < conv_tol) or saturates (s at a bound)",
        "dichotomy", "dichotomy", "radius_rational", horizon="static"),
}

CLAIMS: dict[str, Claim] = {c.id: (Claim(c.id, c.location, c.statement, c.hypotheses, c.group, c.checkers,
                                         _SEARCHES[c.id]) if c.id in _SEARCHES else c) for c in _CLAIMS + _REPAIRS + _PROPOSALS}

#: the claims a falsification campaign searches, in registry order
SEARCHABLE: tuple = tuple(_SEARCHES)  # the campaign's task order (and so its seeds) follows this order


#: repaired claim -> (theorem, step or statement it repairs)
REPAIRS_OF = {"repair_thm1_feasible": ("theorem1", "statement", "lambda > lambda*_N added"),
              "repair_thm1_dichotomy": ("theorem1", "statement", "conclusion weakened to: e -> 0 or s saturates"),
              "repair_thm2_V_join_budget": ("theorem2", "T2.2", "V bounded by V(t0) + joins x join potential"),
              "repair_thm2_barrier_critical_points": ("theorem2", "T2.8", ("potential replaced by r^2 e^2/(2 mu (r - mu)): "
                                                                  "its only critical point in mu is e = 0")),
              "repair_thm2_rational_convergence": ("theorem2", "statement (convergence)",
                                                   "rational barrier + finite join rule"),
              "repair_thm2_rational_connectivity": ("theorem2", "statement (connectivity)",
                                                    "rational barrier + finite join rule"),
              "repair_thm2_rational_feasible": ("theorem2", "statement (convergence)",
                                                "rational barrier + finite join rule + lambda > lambda*_N"),
              "repair_thm2_rational_dichotomy": ("theorem2", "statement (convergence)",
                                                 ("rational barrier + finite join rule; conclusion weakened to: "
                                                  "e -> 0 or s saturates"))}


def register_claim(claim: Claim, space_builder=None) -> None:
    """Add a claim (and its space family's builder) to the registries of this process (tests: a planted
    repair run through the campaigns, serially)."""
    if space_builder is not None:
        SPACES[claim.search.family] = space_builder
    CLAIMS[claim.id] = claim


def claim_named(cid: str) -> Claim:
    if cid not in CLAIMS:
        raise InvalidArgument(f"unknown claim {cid!r} (known: {', '.join(CLAIMS)})")
    return CLAIMS[cid]

