"""A witness confirmed by the computed object: a long replay that stays on a certified attracting trapping state.

Near the end of a trapping class (:mod:`proofs_numeric.equilibria.trapping`) the class's own error e* is small
(at N = 5 the 3/5/2 class has max|e*| = 0.0014 at lambda = 0.31496, end 0.315472) and the runs approach it at the
rate of its slowest saturated edge, ~ |e*|/2: the trap rule's decay bound (:class:`~proofs_numeric.core.rules.
TrapRule`, margin 2 conv_tol) can never confirm such a run, although it is trapped. :func:`confirm_by_class`
confirms it by the state it is trapped on instead. A replay (tight tolerances, [0, replay_factor T] with the
bisection's ``confirm_factor``) is a **confirmed witness** when, for one known class at the run's lambda:

1. the class exists at lambda (Newton continuation, :meth:`.undecided.KnownClass.at`; not past its end) and its
   member there is **attracting** for the holonomic reduction: every eigenvalue of the linearisation but the 3 of
   the rigid motions has a negative real part (:func:`proofs_numeric.equilibria.flow.linearisation`) -- a saddle,
   however slow, is never a witness;
2. the member is **certified** in interval arithmetic at lambda (:func:`proofs_numeric.equilibria.critical.
   krawczyk` PROVED: a unique trapping state of the class in the box, every saturated e of its sign) and the
   certified lower bound of its largest saturated |e| is at least ``conv_tol``: the trapped state is not
   converged by the campaigns' own convergence rule (a class whose max|e*| is below conv_tol there counts as
   converged, as every screen counts it);
3. the run **stays on that member**: at each of ``samples`` equally spaced times of the second half of the replay's
   window, [(1 + f) T / 2, f T], under one relabelling of the agents (the one that matches the end), the run's
   graph is the class's (every class edge an edge of the run and no other: the complete graph for Theorem 1; for
   a switching run its final graph, the same at every sample), every edge's mu is within ``match_tol`` x d_nom of
   the member's and every saturated edge's ln(s)/lambda within ``sat_tol`` of its bound; the distance at each
   sample is at most ``grow_tol`` x d_nom above the smallest distance at the samples before it (approaching or
   holding at every sample, not leaving and coming back); and max|e| >= conv_tol on the whole window [T, f T].

The run's states are read by a *pair-state reader* ``pair_states(z, n, field, lam, d_nom) -> (mu (M,),
ln(s)/lambda (M,), active (M,) bool)`` over the M pairs of K_N in sorted order: :func:`complete_pair_states` for the
complete graph's batch layout (every pair an edge), :meth:`.switching_end_states.SwitchingEnds.pair_states` for a
switching run's (its 0/1 mask); :func:`pair_states_of` picks a problem's.

What this is not: a proof that the unicycle stays for ever (the holonomic linearisation's zero eigenvalues and the
unicycle's own certify no basin); it is evidence on the long replay that rests on a computed, certified, attracting
object rather than on the extrapolated decay of max|e|. The certificate and eigenvalues are recorded with the
witness (``evidence``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flexflock_base.settings import Validated, at_least, checked, greater, interval
from proofs_numeric.equilibria.critical import REST, gauge, krawczyk
from proofs_numeric.equilibria.flow import linearisation
from proofs_numeric.equilibria.trapping import closed_form_match
from proofs_numeric.searches.undecided import edge_maps, end_state

__all__ = ["ClassConfirm", "ClassConfirmed", "ClassVerdict", "attracting_alive", "class_above_row", "class_end_row",
           "complete_pair_states", "confirm_by_class", "max_e_star", "member_evidence", "moving_away", "pair_states_of"]


@dataclass(frozen=True)
class ClassConfirm(Validated):
    """Tolerances of the confirmation by a class (module docstring).

    Attributes
    ----------
    match_tol : float
        max |mu - mu*| over every edge, in units of d_nom, at every path sample (the undecided runs' match uses
        0.05 on the saturated core only; this is five times tighter and covers the rest edges too).
    sat_tol : float
        1 - mode ln(s)/lambda on the saturated edges at most this at every path sample.
    grow_tol : float
        The distance at a path sample may exceed the smallest distance at the samples before it by at most this
        (units of d_nom; 1/20 of ``match_tol``). Why not 0: the distance (max over the edges of |mu - mu*|) is no
        Lyapunov function of the unicycles, which reach the member along their headings; the class-confirmed
        witnesses of session 24's full run wobble by 2e-5 ... 2e-4 d_nom on their way in (N = 4, 0.27339:
        1.23e-4, 1.04e-4, 1.43e-4, 1.27e-4, 1.12e-4 in mu), while the one that drifts off (N = 5 quadratic,
        0.30776: 1.24e-3, 2.15e-3, 2.49e-3, 3.77e-3 after 7.5e-3) grows by 1.3e-3 d_nom and is refused.
    samples : int
        Path samples on the second half of the replay's window.
    seeded : int
        Starts near each certified attracting class alive at a lambda still without a witness (the bisection's
        class-seeded targeted search, :func:`proofs_numeric.searches.thresholds.seeded_near_classes`; 0: none).
    seeded_replays : int
        Of those, candidates replayed (the screen's trapped ones, then undecided ones near the class).
    recheck, recheck_replays : int
        Starts near each such class, and candidates replayed, when the bisection's clear end is searched again
        once it stops (:func:`proofs_numeric.searches.thresholds.recheck_clear_end`; 0 starts: ``seeded``'s).
        More than at each lambda: the one search a clear end gets for a class found after it was cleared.
    seeded_scale, seeded_jitter : tuple, float
        Scale c of the member's configuration uniform in this range, and the Gaussian jitter of the positions
        (fraction of the box's half-width) (:func:`proofs_numeric.searches.class_seeded.class_starts`).
    """

    match_tol: float = checked(0.01, greater(0))
    sat_tol: float = checked(0.05, interval(0, 1))
    grow_tol: float = checked(5e-4, at_least(0))
    samples: int = checked(5, at_least(2))
    seeded: int = checked(0, at_least(0))
    seeded_replays: int = checked(2, at_least(0))
    recheck: int = checked(0, at_least(0))
    recheck_replays: int = checked(8, at_least(0))
    seeded_scale: tuple = (0.9, 1.2)
    seeded_jitter: float = checked(0.01, at_least(0))

    @property
    def recheck_starts(self) -> int:
        """Starts per class when the clear end is searched again (``recheck``, else ``seeded``'s; 0: no recheck)."""
        return self.recheck or self.seeded

    def text(self) -> str:
        """The rule in words (part of :meth:`.thresholds.DecisionRule.text`)."""
        return ("a long replay the trap rule leaves undecided is a hit too when, under one relabelling of the agents, "
                "its graph is the graph of a trapping class (Theorem 1: the complete graph; a switching run: its final "
                "graph, the same at every path sample) and it stays within "
                f"{self.match_tol:g} d_nom on every edge of the class's certified (arb) attracting member with "
                f"max|e*| >= conv_tol at {self.samples} times of its second half, at no sample more than "
                f"{self.grow_tol:g} d_nom farther than at the nearest earlier one"
                + (f"; at a lambda still without a hit, {self.seeded} starts near each such class (inside the sampling "
                   "box, under the sampling's own conditions: a switching start whose G(t0) is not connected is "
                   f"rejected; never part of a bound) are screened and up to {self.seeded_replays} of their "
                   "candidates replayed the same way" if self.seeded else "")
                + (f"; once the bisection stops its clear end is searched so again with {self.recheck_starts} starts "
                   f"per class, up to {self.recheck_replays} of their candidates replayed (a class found after that "
                   "lambda was cleared): a hit moves the lower end there, its witness is carried like any other, and "
                   "the search climbs on from it as from lambda*, in steps from one bracket width that double while "
                   "each has a hit; if the bracket is then still wider than its target (undecided lambdas "
                   "between), the lower end that would close it, lambda_c_hi (1 - target width), is searched so with "
                   "the same starts near each class confirmable there: a hit moves the lower end there"
                   if self.recheck_starts else ""))


@dataclass(frozen=True)
class ClassVerdict:
    """The outcome of :func:`confirm_by_class`: ``confirmed`` with the class and the evidence, or why not."""

    confirmed: bool
    reason: str
    class_id: str | None = None
    evidence: dict = field(default_factory=dict)


@dataclass(frozen=True)
class ClassConfirmed:
    """A replay's assessment confirmed as trapped by a class (what the bisection records as the witness's)."""

    assessment: object
    verdict: ClassVerdict
    status: str = "trapped"

    def to_dict(self) -> dict:
        return {**self.assessment.to_dict(), "status": "trapped", "trap_rule_status": self.assessment.status,
                "confirmed_by": "class", "class_id": self.verdict.class_id, "class_evidence": self.verdict.evidence}


def member_evidence(kc, lam: float) -> dict:
    """Conditions 1 and 2 of the module docstring for the class ``kc`` (a :class:`.undecided.KnownClass`) at
    ``lam``: {"ok", "reason", "X", "certificate", "linearisation"} (cached in ``kc.evidence``)."""
    key = round(float(lam), 12)
    cache = kc.evidence
    if key in cache:
        return cache[key]
    got = kc.at(lam)
    out: dict = {"ok": False, "X": None}
    if got is None or got[0] == "ghost":
        out["reason"] = "the class does not exist at lambda" if got is None else "lambda is past the class's end"
    else:
        X = got[1]
        u = gauge(X)
        lin = linearisation(kc.seed.problem, u, lam)
        cert = krawczyk(kc.seed.problem, u, lam).to_dict()
        out.update(X=X, linearisation=lin, certificate=cert)
        if not lin["attracting_holonomic"]:
            out["reason"] = (f"the member at lambda is not attracting (holonomic linearisation: {lin['n_positive']} "
                             f"unstable, largest nonzero real part {lin['max_real_nonzero']})")
        elif cert["status"] != "PROVED":
            out["reason"] = f"the member at lambda is not certified: {cert['reason']}"
        else:
            out.update(ok=True, reason="")
    cache[key] = out
    return out


def class_above_row(kc, hi: float, *, conv_tol: float, abut: float, iters: int = 30) -> dict | None:
    """The ledger's warning that a certified attracting class outlives the bracket: ``kc`` (a
    :class:`.undecided.KnownClass`) ends more than ``abut`` above the clear end ``hi``, its member at ``hi`` is
    certified and attracting (:func:`member_evidence`) and its certified max|e*| there is at least ``conv_tol`` (the
    campaigns' rule would not call it converged); None otherwise. The bisection cleared ``hi`` from its sampled starts
    (none reached the class there), so the bracket is a statement about that sampling distribution: states near the
    member (positions and auxiliary d) are trapped for the holonomic reduction up to ``lambda_e_conv`` (the lambda
    where max|e*| falls below conv_tol, floats, bisection) or the class's end. Why a row: session 25 found such
    classes at N = 8 (quadratic) and N = 7 (Theorem 2), where the class is reached only from d(0) moved toward
    the member's s."""
    end = kc.end
    if end is None or not math.isfinite(hi) or end <= hi + abut:
        return None
    ev = member_evidence(kc, hi)
    if not ev["ok"]:
        return None
    sat = ev["certificate"]["margins"].get("sat_e_max_lower")
    if sat is None or sat < conv_tol:
        return None
    a, b = hi, kc.vanish["lambda_vanish_lo"]
    for _ in range(iters):
        mid = 0.5 * (a + b)
        e = max_e_star(kc, mid)
        a, b = (mid, b) if (e is not None and e >= conv_tol) else (a, mid)
    return {"class_id": kc.seed.id, "lambda_vanish_hi": end, "certified_at": hi,
            "certificate": ev["certificate"]["status"], "sat_e_max_lower": sat,
            "max_real_nonzero": ev["linearisation"]["max_real_nonzero"], "lambda_e_conv": a,
            "statement": (f"a certified attracting trapping class outlives the bracket: {kc.seed.id} is PROVED in arb "
                          f"and attracting (holonomic linearisation) at the clear end lambda = {hi:.6g}, with certified "
                          f"max|e*| >= conv_tol, and exists up to {end:.7g}; no sampled start reached it there, so the "
                          "bracket holds for the sampling distribution only: states near its member (auxiliary d "
                          f"included) are trapped for the holonomic reduction up to lambda = {a:.6g}")}


def complete_pair_states(z: np.ndarray, n: int, field_name: str, lam: float, d_nom: float) -> tuple:
    """(mu (M,), ln(s)/lambda (M,), active (M,) bool) of one state (3N + M,) of the complete graph's batch layout
    (x, y, theta, d on the pairs of K_N in sorted order): every pair is an edge."""
    _X, mu, frac = end_state(z, n, field_name, lam, d_nom)
    return mu, frac, np.ones(mu.size, dtype=bool)


def pair_states_of(problem):
    """The pair-state reader of a threshold problem's replay states (module docstring): its end-state
    classifier's ``pair_states`` where it has one (a switching run carries its graph), else the complete graph's."""
    return getattr(getattr(problem, "end_states", None), "pair_states", None) or complete_pair_states


def _is_class_graph(prob, act: np.ndarray) -> bool:
    """Could the run's graph (``act`` over the pairs of K_N) be the class's, up to relabelling (edge count)?"""
    return len(prob.edges) == int(np.sum(act))


def _perms_matching(kc, Xc: np.ndarray, mu: np.ndarray, frac: np.ndarray, act: np.ndarray, n: int, d_nom: float,
                    rule: ClassConfirm):
    """Relabellings under which the run's state matches the member, in ``itertools.permutations`` order: (perm,
    ks, dist) with perm[k] the run agent of the k-th of the agents the class's edges join (all of them on a connected
    class graph),
    ks where the class's edges land among the pairs of K_N; the class's edges are the run's (``act``; same count,
    so no other), within the tolerances. The placements are the undecided runs' (:func:`.undecided.edge_maps`),
    matched a block at a time."""
    prob = kc.seed.problem
    if not _is_class_graph(prob, act):
        return
    modes = np.asarray(prob.modes)
    sat = modes != REST
    mu_c = _member_mu(prob, Xc)
    for P, KS in edge_maps(n, tuple(tuple(e) for e in prob.edges)):
        dist = np.max(np.abs(mu[KS] - mu_c), axis=1)
        ok = act[KS].all(axis=1) & (dist <= rule.match_tol * d_nom)
        if sat.any():
            ok &= np.max(1.0 - modes[sat] * frac[KS][:, sat], axis=1) <= rule.sat_tol
        for p in np.flatnonzero(ok):
            yield tuple(int(x) for x in P[p]), KS[p], float(dist[p])


def _member_mu(prob, Xc: np.ndarray) -> np.ndarray:
    """The member's distance on each of the class's edges (M_c,)."""
    return np.array([math.hypot(*(Xc[i] - Xc[j])) for i, j in prob.edges])


def confirm_by_class(path, n: int, field_name: str, lam: float, d_nom: float, known, rule: ClassConfirm, *,
                     conv_tol: float, pair_states=complete_pair_states) -> ClassVerdict:
    """Is the replay whose ``path`` (:class:`.trapped_runs.ReplayPath`: states on the second half of its window,
    the last its end) a witness trapped on a certified attracting member of a class of ``known``? (module
    docstring; ``pair_states`` reads the path's states: the complete graph's batch layout by default, a switching
    run's with :meth:`.switching_end_states.SwitchingEnds.pair_states`; only classes whose graph is the run's
    final graph under some relabelling can match)."""
    if path is None:
        return ClassVerdict(False, "the replay failed")
    Z = np.asarray(path.Z, float)
    if not np.all(np.isfinite(Z)):
        return ClassVerdict(False, "the replay's states are not finite")
    if not path.m_min >= conv_tol:
        return ClassVerdict(False, f"max|e| falls below conv_tol = {conv_tol:g} on the window ({path.m_min:.3g})")
    states = [pair_states(Z[:, k], n, field_name, lam, d_nom) for k in range(Z.shape[1])]
    reasons = []
    for kc in (c for c in known if c.seed.n == n and _is_class_graph(c.seed.problem, states[-1][2])):
        got = kc.at(lam)
        if got is None or got[0] == "ghost" or next(_perms_matching(kc, got[1], *states[-1], n, d_nom, rule),
                                                    None) is None:
            continue
        ev = member_evidence(kc, lam)
        if not ev["ok"]:
            reasons.append(f"{kc.seed.id}: {ev['reason']}")
            continue
        e_max = ev["certificate"]["margins"].get("sat_e_max_lower", 0.0)
        if not e_max >= conv_tol:
            reasons.append(f"{kc.seed.id}: the certified max|e*| >= {e_max:.3g} is below conv_tol = {conv_tol:g} "
                           "(the state counts as converged by the campaigns' rule)")
            continue
        got = _stays(kc, ev["X"], states, n, d_nom, rule)
        if isinstance(got, str):
            reasons.append(f"{kc.seed.id}: {got}")
            continue
        lin, cert = ev["linearisation"], ev["certificate"]
        return ClassVerdict(True, "", kc.seed.id, {
            "lambda": float(lam), "relabelling": list(got["perm"]), "distance_on_path": got["dist"],
            "path_times": [float(t) for t in path.t], "m_min_on_window": float(path.m_min),
            "certificate": {k: cert[k] for k in ("status", "lambda", "box_radius", "margins")},
            "max_real_nonzero": lin["max_real_nonzero"], "attracting_holonomic": lin["attracting_holonomic"],
            "rule": f"on the class's graph and within {rule.match_tol:g} d_nom of the certified attracting member "
                    f"on every edge at {Z.shape[1]} times of the second half of the long replay (s within "
                    f"{rule.sat_tol:g} of its bound), at no sample farther than {rule.grow_tol:g} d_nom beyond the "
                    f"nearest earlier one; certified max|e*| >= {e_max:.4g} >= conv_tol"})
    return ClassVerdict(False, "; ".join(reasons) or "the replay's end matches no known class at lambda")


def _stays(kc, Xc: np.ndarray, states: list, n: int, d_nom: float, rule: ClassConfirm):
    """The relabelling matching the end under which every path sample matches too, with the distances; else why
    not."""
    mu_end, frac_end, act_end = states[-1]
    if any(not np.array_equal(act, act_end) for _mu, _f, act in states):
        # an edge joined on the second half: the run is not on its final graph there
        return "the run's graph changes on the path"
    why = "no relabelling matches every path sample"
    modes = np.asarray(kc.seed.problem.modes)
    sat = modes != REST
    mu_c = _member_mu(kc.seed.problem, Xc)
    for perm, ks, _d in _perms_matching(kc, Xc, mu_end, frac_end, act_end, n, d_nom, rule):
        dist = [float(np.max(np.abs(mu[ks] - mu_c))) for mu, _f, _a in states]
        short = [float(np.max(1.0 - modes[sat] * f[ks][sat])) if sat.any() else 0.0 for _mu, f, _a in states]
        if max(dist) > rule.match_tol * d_nom or max(short) > rule.sat_tol:
            continue
        away = moving_away(dist, rule.grow_tol * d_nom)
        if away is not None:
            why = (f"the run moves away from the member on the path (sample {away}: {dist[away]:.3g} after "
                   f"{min(dist[:away]):.3g} at an earlier one; distances {', '.join(f'{x:.3g}' for x in dist)})")
            continue
        return {"perm": perm, "dist": dist}
    return why


def moving_away(dist, tol: float) -> int | None:
    """The first sample whose distance exceeds the smallest distance at the samples before it by more than ``tol``
    (a run that leaves the member between the first sample and the last, or drifts off at the end), else None."""
    low = math.inf
    for k, x in enumerate(dist):
        if x > low + tol:
            return k
        low = min(low, x)
    return None


def attracting_alive(known, n: int, lam: float, conv_tol: float) -> list:
    """The classes of ``known`` on n agents whose member at ``lam`` passes conditions 1 and 2 (module docstring),
    on any graph (a static run's classes are the complete graph's; a switching run's are of its final graph)."""
    return [kc for kc in known if kc.seed.n == n
            for ev in [member_evidence(kc, lam)]
            if ev["ok"] and ev["certificate"]["margins"].get("sat_e_max_lower", 0.0) >= conv_tol]


def max_e_star(kc, lam: float) -> float | None:
    """max |e*| over the saturated edges of the class's member at ``lam`` (floats; None where it does not exist)."""
    got = kc.at(lam)
    if got is None or got[0] == "ghost":
        return None
    X, prob = got[1], kc.seed.problem
    return max(abs(math.hypot(*(X[i] - X[j])) - prob.d_nom * math.exp(m * lam))
               for (i, j), m in zip(prob.edges, prob.modes) if m != REST)


def class_end_row(kc, lo: float, hi: float, *, conv_tol: float, abut: float, iters: int = 30) -> dict | None:
    """The ledger's statement that lambda_c rests on the end of ``kc`` (a :class:`.undecided.KnownClass`): its end
    (``lambda_vanish_hi``) lies in the bracket [lo, hi] ("inside") or within ``abut`` of it ("abuts"), and its
    member just below the end is certified and attracting (:func:`member_evidence`, at lo when the class exists
    there, else ``near_vanish`` below its end); None otherwise. ``lambda_e_conv``: the lambda above which the
    member's max|e*| is below conv_tol (floats, bisection), where the campaigns' own rule counts the state as
    converged."""
    end = kc.end
    if end is None or not (lo - abut <= end <= hi + abut):
        return None
    v_lo = kc.vanish["lambda_vanish_lo"]
    lam = lo if lo < v_lo else v_lo - 1e-3
    ev = member_evidence(kc, lam)
    if not ev["ok"]:
        return None
    a, b = lam, v_lo
    e_a = max_e_star(kc, a)
    if e_a is not None and e_a >= conv_tol:
        for _ in range(iters):
            mid = 0.5 * (a + b)
            e = max_e_star(kc, mid)
            a, b = (mid, b) if (e is not None and e >= conv_tol) else (a, mid)
    return {"class_id": kc.seed.id, "relation": "inside" if lo <= end <= hi else "abuts",
            "lambda_vanish_lo": v_lo, "lambda_vanish_hi": end, "closed_form_match": closed_form_match(v_lo, end),
            "certified_at": lam, "certificate": ev["certificate"]["status"],
            "sat_e_max_lower": ev["certificate"]["margins"].get("sat_e_max_lower"),
            "max_real_nonzero": ev["linearisation"]["max_real_nonzero"],
            "lambda_e_conv": a if e_a is not None and e_a >= conv_tol else None,
            "statement": (f"lambda_c rests on the end of a certified attracting trapping class: {kc.seed.id} exists, "
                          f"PROVED in arb and attracting at lambda = {lam:.6g}, and ends at {end:.7g} "
                          + ("inside the bracket" if lo <= end <= hi else "next to the bracket")
                          + (f"; its max|e*| falls below conv_tol at {a:.6g} (above that the campaigns' rule counts "
                             "its state as converged)" if e_a is not None and e_a >= conv_tol else ""))}
