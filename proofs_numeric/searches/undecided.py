"""Undecided runs classified against the trapping classes (issue 22 item 3).

A start the trap rule leaves *undecided* (neither converged nor trapped by replay_factor T) is usually sitting
near a trapping state that is slow to reach or slow to leave. Its end state is compared with every known class
(:class:`KnownClass`): the class's saturated edges (its *core*: the edges with s at a bound, the agents they
join) are matched against the run under every injective relabelling of the core's agents; the run is *near*
the class when, on the core's edges, max |mu - mu*| <= ``match_tol`` x d_nom and s is within ``sat_tol`` of the
class's bound (1 - mode ln(s)/lambda <= sat_tol). Rest edges and the agents outside the core are not compared:
they carry no force at the trapping state (a class with free agents is a family, and its members differ there).

What a match decides (``kind``), from the class at the run's lambda (Newton continuation,
:meth:`~.class_seeded.ClassSeed.at`, and the linearisation of the holonomic reduction,
:func:`proofs_numeric.equilibria.flow.linearisation`):

* ``"metastable"``: the class exists at lambda and has an unstable eigenvalue (a saddle): the run leaves it.
  Decided as *not trapped in that class*; its eventual fate is not claimed, so for the failure bound it still
  counts as a failure (undecided), but it no longer makes the lambda undecided;
* ``"ghost"``: lambda is above the class's end (``lambda_vanish_hi``; the run is compared with the class at
  its end): no trapping state of that structure exists at lambda, the run is in the slow passage past it.
  Decided as for metastable;
* ``"trapped"``: the class exists at lambda with no unstable eigenvalue: the run is counted as trapped (a
  failure); it is never a witness by itself (a witness is a replayed run);
* no match: the run stays undecided.

New classes are found from the undecided runs themselves (:func:`discover`: the end state polished into a
constrained critical point, :func:`proofs_numeric.equilibria.trapping.classify`; Newton only, no simulation).
"""
from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from flexflock_base.settings import Validated, at_least, checked, greater, interval
from flexflock_ref.graph import gradient_points
from proofs_numeric.equilibria.critical import REST, gauge, positions
from proofs_numeric.equilibria.flow import linearisation
from proofs_numeric.equilibria.trapping import AsymptoticState, classify
from proofs_numeric.searches.class_seeded import ClassSeed

__all__ = ["KINDS", "KnownClass", "UndecidedRule", "classify_runs", "discover", "edge_maps", "end_state"]

#: what a match decides: True when the run no longer makes its lambda undecided
KINDS = {"metastable": True, "ghost": True, "trapped": False}


@dataclass(frozen=True)
class UndecidedRule(Validated):
    """Tolerances of the match (module docstring).

    Attributes
    ----------
    match_tol : float
        max |mu - mu*| on the core's edges, in units of d_nom.
    sat_tol : float
        1 - mode ln(s)/lambda on the core's edges at most this.
    max_polish : int
        Unmatched trapped end states polished into new classes per lambda (Newton, no simulation).
    max_polish_open : int
        ... and, at a lambda whose open undecided starts are still too many to clear it, this many of its
        trapped starts and ``max_polish`` of its unmatched undecided ones.
    escape_efolds : float
        A saddle is *metastable* only if its unstable rate sigma grows a perturbation by at least this many
        e-folds within the horizon the runs are judged on (sigma x horizon >= escape_efolds; the bisection's
        horizon is its long replay, confirm_factor T); a slower saddle holds a run longer than any replay
        checks and counts as trapped. Why 1: at N = 5, lambda = 0.3412 the collinear triple has
        sigma = 9.6e-4 (17 e-folds on 300 T = 18000) and all 14 of 14 runs on it converged by 300 T; at N = 6,
        0.3438 a run on the collinear triple (sigma = 1.1e-4: 2 e-folds) passed the 300 T rule and was leaving by
        1000 T (max|e| 0.0053 -> 0.0038); an N = 6 state at 0.3382 (3 edges up, 6 down, sigma = 3.3e-5: 0.6
        e-folds) stayed trapped to 1000 T.
    """

    match_tol: float = checked(0.05, greater(0))
    sat_tol: float = checked(0.05, interval(0, 1))
    max_polish: int = checked(2, at_least(0))
    max_polish_open: int = 8
    escape_efolds: float = checked(1.0, greater(0))


@dataclass
class KnownClass:
    """A class as the classifier uses it: the seed, where it ends, and its state per lambda (cached).

    ``members``: further critical points of the same class (a family's members differ in where their free
    agents sit, and a member followed down in lambda can lose its rest edges' range while the core lives on);
    :meth:`at` uses the first member that exists at lambda."""

    seed: ClassSeed
    vanish: dict
    states: dict = field(default_factory=dict)
    row: dict = field(default_factory=dict)     # the class's ledger row (TrapClass.to_dict) when discovered here
    sigma_min: float = 0.0                      # a saddle is metastable when its unstable rate exceeds this
    members: list = field(default_factory=list)
    evidence: dict = field(default_factory=dict)   # lambda -> certificate and linearisation (class_confirm)

    def add_member(self, seed: ClassSeed) -> None:
        self.members.append(seed)
        self.states = {k: v for k, v in self.states.items() if v is not None}   # None may now have an answer
        self.evidence = {k: v for k, v in self.evidence.items() if v["X"] is not None}

    @property
    def end(self) -> float | None:
        return self.vanish.get("lambda_vanish_hi")

    def at(self, lam: float) -> tuple[str, np.ndarray] | None:
        """(kind, X (N, 2)) of the class at ``lam``: the class's own state where it exists (kind "trapped" or
        "metastable" by the linearisation there: an unstable rate above ``sigma_min``), at its end when lam is
        above it ("ghost"); None if neither."""
        key = round(float(lam), 12)
        if key not in self.states:
            self.states[key] = self._at(float(lam))
        return self.states[key]

    def _at(self, lam: float):
        end = self.end
        if end is not None and lam >= end:
            X = self.seed.at(self.vanish["lambda_vanish_lo"])
            return None if X is None else ("ghost", X)
        for seed in (self.seed, *self.members):
            X = seed.at(lam)
            if X is not None:
                break
        else:
            return None
        lin = linearisation(seed.problem, gauge(X), lam)
        sigma = lin["max_real_nonzero"] if lin["n_positive"] else 0.0
        return ("metastable" if sigma > self.sigma_min else "trapped"), X


def end_state(Z: np.ndarray, n: int, field_name: str, lam: float, d_nom: float):
    """(X (N, 2), mu (M,), ln(s)/lambda (M,)) of one batch state Z (nz,) on the complete graph's edges in
    sorted order (the batch's layout: x, y, theta, d)."""
    X = gradient_points(field_name, Z[:n], Z[n:2 * n])    # the cached generated kernel
    I, J = np.array(list(itertools.combinations(range(n), 2))).T
    mu = np.hypot(*(X[I] - X[J]).T)
    return X, mu, np.tanh((Z[3 * n:] - d_nom) / 2)


def _near(kc: KnownClass, Xc: np.ndarray, mu_run: np.ndarray, frac: np.ndarray, n: int, d_nom: float,
          rule: UndecidedRule) -> bool:
    """Is the run (mu_run, frac on K_N's edges in sorted order) near the class's core under some placement of the
    core's agents on the run's (every relabelling, a block of them at a time: 8! at N = 8)?"""
    prob = kc.seed.problem
    sat = [k for k, m in enumerate(prob.modes) if m != REST]
    edges = tuple(tuple(prob.edges[k]) for k in sat)
    modes = np.array([prob.modes[k] for k in sat])
    mu_c = np.array([math.hypot(*(Xc[i] - Xc[j])) for i, j in edges])
    for _P, ks in edge_maps(n, edges):
        if np.any((np.max(np.abs(mu_run[ks] - mu_c), axis=1) <= rule.match_tol * d_nom)
                  & (np.max(1.0 - modes * frac[ks], axis=1) <= rule.sat_tol)):
            return True
    return False


#: placements of a class's core kept in memory when there are at most this many (8!; larger ones are generated)
_MAPS_KEPT = 40320


def edge_maps(n: int, edges: tuple):
    """Blocks (P (B, C), ks (B, len(edges))) of the placements of the core of ``edges`` (its C agents in sorted
    order) on the N agents, in ``itertools.permutations(range(n), C)`` order: row p of P is where each core agent
    goes, row p of ks the K_N edge index (sorted order) where each of ``edges`` lands. Kept in memory up to
    ``_MAPS_KEPT`` placements (the undecided runs' match and the class confirmation call it for the same classes
    at every lambda)."""
    core = len({a for e in edges for a in e})
    return _kept_edge_maps(n, edges) if math.perm(n, core) <= _MAPS_KEPT else _edge_map_blocks(n, edges)


@functools.lru_cache(maxsize=32)
def _kept_edge_maps(n: int, edges: tuple) -> tuple:
    out = tuple(_edge_map_blocks(n, edges, _MAPS_KEPT))
    for P, ks in out:
        P.flags.writeable = False
        ks.flags.writeable = False
    return out


def _edge_map_blocks(n: int, edges: tuple, size: int = 5040):
    core = sorted({a for e in edges for a in e})
    pos = {a: k for k, a in enumerate(core)}
    index = np.zeros((n, n), dtype=np.int16)
    for k, (i, j) in enumerate(itertools.combinations(range(n), 2)):
        index[i, j] = index[j, i] = k
    a = np.array([pos[i] for i, _ in edges], dtype=np.intp)
    b = np.array([pos[j] for _, j in edges], dtype=np.intp)
    it = itertools.permutations(range(n), len(core))
    while block := list(itertools.islice(it, size)):
        P = np.array(block, dtype=np.intp)
        yield P, index[P[:, a], P[:, b]]


def classify_runs(Z: np.ndarray, n: int, field_name: str, lam: float, d_nom: float, classes, rule: UndecidedRule
                  ) -> list:
    """Per column of Z (nz, K): (class id, kind) of the first known class the end state is near, or None."""
    out = []
    alive = [(kc, got) for kc in classes if kc.seed.n == n for got in [kc.at(lam)] if got is not None]
    for z in np.asarray(Z, float).T:
        if not np.all(np.isfinite(z)):
            out.append(None)
            continue
        _X, mu, frac = end_state(z, n, field_name, lam, d_nom)
        out.append(next(((kc.seed.id, kind) for kc, (kind, Xc) in alive
                         if _near(kc, Xc, mu, frac, n, d_nom, rule)), None))
    return out


def discover(Z: np.ndarray, n: int, field_name: str, lam: float, d_nom: float, known: list, *,
             sigma_min: float = 0.0) -> list:
    """New :class:`KnownClass` es from end states (nz, K) (each polished, :func:`classify`), those not
    already known by id (``sigma_min``: :attr:`KnownClass.sigma_min`)."""
    states = []
    for k, z in enumerate(np.asarray(Z, float).T):
        X, mu, frac = end_state(z, n, field_name, lam, d_nom)
        e = mu - d_nom * np.exp(lam * frac)
        edges = tuple(itertools.combinations(range(n), 2))
        modes = tuple(int(np.sign(v)) if abs(v) >= 1e-3 else REST for v in e)
        if not any(modes):
            continue
        states.append(AsymptoticState({"claim": "undecided run", "artifact": f"end state {k}"}, n, lam, d_nom, 10.0,
                                      None, field_name, "quadratic", "complete", edges, modes, X, mu, e, frac,
                                      np.zeros(len(edges)), 0.0, 0.0, float(np.max(np.abs(e)))))
    got, _notes = classify(states)
    by_id = {kc.seed.id: kc for kc in known}
    for c in got:        # another member of a known class
        if c.id in by_id:
            by_id[c.id].add_member(ClassSeed(c.id, c.problem, c.lam, tuple(map(tuple, positions(c.u, c.problem.n)))))
    ids = set(by_id)
    return [KnownClass(ClassSeed(c.id, c.problem, c.lam, tuple(map(tuple, positions(c.u, c.problem.n)))), c.vanish,
                       row=c.to_dict(), sigma_min=sigma_min) for c in got if c.id not in ids]
