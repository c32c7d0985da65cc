"""End states of switching runs classified against the trapping classes of their final graph (Theorem 2).

A switching run (radius graph, barrier potential: no edge leaves, ``proposal_thm2_finite_join``) switches
finitely often, so its end state lies on a fixed *final graph*: the pairs active at the end. It is classified
as a static run is (:mod:`.undecided`: metastable / ghost / trapped / no match, the same honesty rules), against
the classes **of that graph**: constrained critical points of the saturated edges' potential (the problem's own,
e.g. the rational barrier) on the final edges, the pairs that are not edges kept beyond the join distance
r (1 - join_margin) (:class:`proofs_numeric.equilibria.critical.TrapProblem` with ``join_mu``), found by Newton
from the run's end, certified in arb and continued in lambda (:func:`proofs_numeric.equilibria.trapping.classify`;
no simulation). Where the final graph is complete this is the complete graph's class of that potential.

:class:`SwitchingEnds` is the switching problem's end-state API (``problem.end_states``), with the signatures
of :func:`.undecided.classify_runs` and :func:`.undecided.discover`, on the switching batch's state layout: a
column ``[x, y, theta (3N); d (M); active (M)]`` over the M pairs of K_N in sorted order
(:class:`~.switching_batch.SwitchingBatch`). A run is *near* a class when some relabelling of **all** agents
maps the class's final graph onto the run's (same edges, so the same degrees N_i and the same rest edges, which
enter the class's linearisation) and, on the class's saturated edges, max |mu - mu*| <= ``match_tol`` d_nom and
s within ``sat_tol`` of the class's bound (:class:`.undecided.UndecidedRule`); compared with a class at its end
(a ghost), where e* = 0 and s has no drive to its bound, |e| <= ``match_tol`` d_nom and s on its bound's side
instead (:meth:`SwitchingEnds.near`). The kind (metastable, ghost, trapped) is the class's at the run's lambda
(:class:`.undecided.KnownClass`).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from proofs_numeric.equilibria.critical import REST, conditions, gauge, positions, solve
from proofs_numeric.equilibria.trapping import AsymptoticState, classify
from proofs_numeric.searches.class_seeded import ClassSeed
from proofs_numeric.searches.undecided import KnownClass, UndecidedRule, end_state

__all__ = ["SwitchingEnds", "switching_ends"]


@dataclass(frozen=True)
class SwitchingEnds:
    """The end-state classifier of one switching setting (module docstring).

    Attributes
    ----------
    n : int
    potential : str
        The run's potential (the classes' W).
    r : float
        Sensing range.
    join_mu : float
        A pair that is not an edge joins at mu <= join_mu (r (1 - join_margin)).
    rest_tol : float
        |e| below this on an edge of an end state counts as at rest when the state is polished into a class
        (the convergence rule's conv_tol, as :func:`.undecided.discover`).
    max_member_tries : int
        Placements of a class's core on a run tried by :meth:`member_near` (Newton solves, no simulation).
    """

    n: int
    potential: str
    r: float
    join_mu: float
    rest_tol: float = 1e-3
    max_member_tries: int = 6

    @cached_property
    def pairs(self) -> tuple:
        """The M pairs of K_N in the batch's (sorted) order."""
        return tuple(itertools.combinations(range(self.n), 2))

    @cached_property
    def _perms(self) -> np.ndarray:
        """(N!, N) every relabelling of the agents."""
        return np.array(list(itertools.permutations(range(self.n))), dtype=np.int64)

    @cached_property
    def _pair_index(self) -> np.ndarray:
        """(N, N) the batch index of pair (i, j), either order."""
        out = np.zeros((self.n, self.n), dtype=np.int64)
        for k, (i, j) in enumerate(self.pairs):
            out[i, j] = out[j, i] = k
        return out

    # ---- layout ------------------------------------------------------------------------------------
    def split(self, z: np.ndarray, d_nom: float) -> tuple[np.ndarray, np.ndarray]:
        """(static layout (3N + M,), active (M,) bool) of one batch column ``z`` (3N + 2M,): an inactive pair's
        d is set to d_nom (s = 1: never at a bound), so no class edge can match a pair that is not an edge."""
        m = len(self.pairs)
        z = np.asarray(z, float)
        if z.shape != (3 * self.n + 2 * m,):
            raise ValueError(f"switching end state of shape {z.shape}, expected ({3 * self.n + 2 * m},)")
        act = z[3 * self.n + m:] > 0.5
        zs = z[:3 * self.n + m].copy()
        zs[3 * self.n:][~act] = d_nom
        return zs, act

    def pair_states(self, z: np.ndarray, n: int, field_name: str, lam: float, d_nom: float) -> tuple:
        """(mu (M,), ln(s)/lambda (M,), active (M,) bool) of one batch column ``z`` (3N + 2M,) over the pairs of
        K_N: what the class confirmation of a switching replay reads (:mod:`.class_confirm`; an inactive pair's
        s is 1, never at a bound)."""
        if n != self.n:
            raise ValueError(f"switching states of {self.n} agents read as {n}")
        zs, act = self.split(z, d_nom)
        _X, mu, frac = end_state(zs, n, field_name, lam, d_nom)
        return mu, frac, act

    def batch_state(self, tr, d_nom: float, at: int = -1) -> np.ndarray:
        """The batch column (3N + 2M,) of a reference trajectory's sample ``at`` (its ``edges`` are the pairs that
        were ever edges; d is NaN where a pair is not active): what :func:`.trapped_runs.confirm_trapped_end`
        returns for a switching replay."""
        index = {p: k for k, p in enumerate(self.pairs)}
        m = len(self.pairs)
        d, act = np.full(m, float(d_nom)), np.zeros(m)
        for (i, j), a, v in zip(np.asarray(tr.edges), np.asarray(tr.active)[at], np.asarray(tr.d)[at]):
            if a:
                q = index[(int(i), int(j))]
                d[q], act[q] = v, 1.0
        return np.r_[tr.x[at], tr.y[at], tr.theta[at], d, act]

    # ---- undecided.py's API ------------------------------------------------------------------------
    def classify_runs(self, Z: np.ndarray, n: int, field_name: str, lam: float, d_nom: float, classes,
                      rule: UndecidedRule) -> list:
        """Per column of Z (3N + 2M, K): (class id, kind) of the first known class of the run's final graph
        that its end state is near, or None (:func:`.undecided.classify_runs`)."""
        mine = [kc for kc in classes if kc.seed.n == n]
        out = []
        for z in np.asarray(Z, float).T:
            if not np.all(np.isfinite(z)):
                out.append(None)
                continue
            zs, act = self.split(z, d_nom)
            X, mu, frac = end_state(zs, n, field_name, lam, d_nom)
            e = mu - d_nom * np.exp(lam * frac)
            for kc in mine:
                if kc.at(lam) is None and (kc.end is None or lam < kc.end):
                    self.member_near(kc, X, frac, act, lam, rule)
            out.append(next(((kc.seed.id, got[0]) for kc in mine for got in [kc.at(lam)]
                             if got is not None and self.near(kc.seed.problem, got[1], mu, frac, act, d_nom, rule,
                                                              e=e if got[0] == "ghost" else None)), None))
        return out

    def discover(self, Z: np.ndarray, n: int, field_name: str, lam: float, d_nom: float, known: list, *,
                 sigma_min: float = 0.0) -> list:
        """New :class:`.undecided.KnownClass` es from end states (3N + 2M, K), each polished on its final graph
        (:func:`proofs_numeric.equilibria.trapping.classify`), those not already known by id; a class already
        known gets the new critical point as a further member (:func:`.undecided.discover`)."""
        states = [st for k, z in enumerate(np.asarray(Z, float).T) if np.all(np.isfinite(z))
                  for st in [self.asymptotic_state(z, field_name, lam, d_nom, f"end state {k}")] if st is not None]
        got, _notes = classify(states)
        by_id = {kc.seed.id: kc for kc in known}
        out = []
        for c in got:
            seed = ClassSeed(c.id, c.problem, c.lam, tuple(map(tuple, positions(c.u, c.problem.n))))
            if c.id in by_id:
                by_id[c.id].add_member(seed)
            else:
                out.append(KnownClass(seed, c.vanish, row=c.to_dict(), sigma_min=sigma_min))
        return out

    # ---- the pieces --------------------------------------------------------------------------------
    def member_near(self, kc: KnownClass, X: np.ndarray, frac: np.ndarray, act: np.ndarray, lam: float,
                    rule: UndecidedRule) -> bool:
        """Add to ``kc`` a member that exists at ``lam``, solved (Newton at lam, the class's conditions checked)
        from the run's own gradient points X (N, 2) under a relabelling that maps the class's graph onto the
        run's (``act``) with its saturated edges at their bounds in the run (``frac``); up to
        ``max_member_tries`` relabellings. Why: a class with free agents is a family, and the member followed
        in lambda from where it was found can leave the class's conditions (a rest edge's range) where another
        member, the run's, is still a critical point (N = 5, rational barrier: a collinear triple found at 0.3366
        did not exist at 0.3174 while 29 runs sat on its core there). Returns whether a member was added."""
        prob = kc.seed.problem
        if len(prob.edges) != int(act.sum()):
            return False
        E = np.asarray(prob.edges, dtype=np.int64)
        sat = np.array([m != REST for m in prob.modes])
        modes = np.asarray(prob.modes, float)[sat]
        P = self._perms
        K = self._pair_index[P[:, E[:, 0]], P[:, E[:, 1]]]
        ok = act[K].all(axis=1) & (np.max(1.0 - modes * frac[K[:, sat]], axis=1) <= rule.sat_tol)
        tried = set()
        for perm in P[ok]:
            core = tuple(perm[a] for a in sorted({a for e in E[sat] for a in e}))
            if core in tried:          # the same core placement: Newton lands on the same member
                continue
            tried.add(core)
            if len(tried) > self.max_member_tries:
                break
            u = solve(prob, gauge(X[perm]), lam)
            if u is not None and conditions(prob, u, lam)[0]:
                kc.add_member(ClassSeed(kc.seed.id, prob, lam, tuple(map(tuple, positions(u, prob.n)))))
                return True
        return False

    def asymptotic_state(self, z: np.ndarray, field_name: str, lam: float, d_nom: float,
                         artifact: str) -> AsymptoticState | None:
        """The end state of one batch column on its final graph (None: every edge at rest, or no edge)."""
        zs, act = self.split(z, d_nom)
        X, mu, frac = end_state(zs, self.n, field_name, lam, d_nom)
        idx = np.flatnonzero(act)
        if not idx.size:
            return None
        e = mu[idx] - d_nom * np.exp(lam * frac[idx])
        modes = tuple(int(np.sign(v)) if abs(v) >= self.rest_tol else REST for v in e)
        if not any(modes):
            return None
        edges = tuple(self.pairs[k] for k in idx)
        graph = "complete" if idx.size == len(self.pairs) else "radius"
        return AsymptoticState({"claim": "undecided switching run", "artifact": artifact}, self.n, lam, d_nom,
                               self.r, None if graph == "complete" else self.join_mu, field_name, self.potential,
                               graph, edges, modes, X, mu[idx], e, frac[idx], np.zeros(idx.size), 0.0, 0.0,
                               float(np.max(np.abs(e))))

    def near(self, prob, Xc: np.ndarray, mu_run: np.ndarray, frac: np.ndarray, act: np.ndarray, d_nom: float,
             rule: UndecidedRule, *, e: np.ndarray | None = None) -> bool:
        """Does some relabelling of the agents map the class's final graph onto the run's (``act`` (M,)) and its
        saturated edges onto edges of the run within the rule's tolerances? (``mu_run``, ``frac`` (M,) over the
        pairs of K_N; ``Xc`` (N, 2) the class's state at the run's lambda.)

        ``e`` (M,), the run's e, for a class compared at its end (a ghost): there e* = 0 on the saturated edges,
        so d' = tanh(e/2) -> 0 and s stops short of its bound wherever e reached 0 (N = 5, rational barrier,
        lambda = 0.3174: 29 runs within 0.06 d_nom of the 3/5/2 class's end configuration, max|e| <= 0.0024, with
        two lower edges at ln(s)/lambda = -0.87 ... -0.89). The s test is then replaced by what the end state
        itself has: |e| <= ``match_tol`` d_nom on the saturated edges (with mu matched, this ties d_nom s to the
        class's bound) and s on its mode's side of 1 (mode ln s > 0); no new tolerance."""
        if len(prob.edges) != int(act.sum()):
            return False
        E = np.asarray(prob.edges, dtype=np.int64)
        sat = np.array([m != REST for m in prob.modes])
        modes = np.asarray(prob.modes, float)[sat]
        mu_c = np.hypot(*(Xc[E[sat, 0]] - Xc[E[sat, 1]]).T)
        P = self._perms
        K = self._pair_index[P[:, E[:, 0]], P[:, E[:, 1]]]                 # (perms, edges): run pair of each edge
        ok = act[K].all(axis=1)                                              # the class's edges are the run's
        Ks = K[ok][:, sat]
        if not Ks.size:
            return False
        close = np.max(np.abs(mu_run[Ks] - mu_c), axis=1) <= rule.match_tol * d_nom
        if e is None:
            bound = np.max(1.0 - modes * frac[Ks], axis=1) <= rule.sat_tol
        else:
            bound = (np.min(modes * frac[Ks], axis=1) > 0) & (np.max(np.abs(e[Ks]), axis=1) <= rule.match_tol * d_nom)
        return bool(np.any(close & bound))


def switching_ends(batch) -> SwitchingEnds:
    """The classifier of a :class:`~.switching_batch.SwitchingBatch`'s setting (its base scenario)."""
    sc = batch.base
    return SwitchingEnds(batch.n, str(sc.potential), float(sc.r), float(sc.r_join))
