"""Multilevel splitting in the space of initial states: clone the starts that came closest to failing.

Near lambda_c a failing start is rare, but the failing starts are not isolated: around a start that is
trapped (or that is still far from converged at T) a small ball of the unit cube holds many more failing starts
than the box on average (measured at N = 5, lambda = 0.344 under the long trap rule: Gaussian perturbations
of sigma = 0.01 around a trapped start are trapped at the screen 26 % of the time, uniform starts 3.2 %).
:func:`splitting_search` exploits that the way importance splitting does, with *levels* of a score that is
not flat where the runs converge:

    level 3  the screen calls the run trapped,
    level 2  undecided (neither trapped nor converged on the screen's long window),
    level 1  not converged at T (max|e|(T) >= conv_tol),
    level 0  converged at T,

ties broken by the problem's score log10 max|e|(T) (higher: closer to failing). Each generation draws
``population`` starts: a share ``explore`` fresh (from ``fresh``: uniform, or class-shaped starts of
:func:`proofs_numeric.searches.class_seeded.class_sampler`), the rest Gaussian clones (``sigma`` in the unit
cube, clipped; each clone's sigma log-uniform in [sigma, sigma_max]) of the ``keep`` best starts seen so far -- parents are only taken from level >= 1 (a converged
run's neighbourhood is no better than the box). ``seeds`` (unit-cube starts, e.g. the witnesses found at a
lower lambda by the threshold search) are simulated first at the target lambda, then cloned like any start.

Every simulation counts (the seeds' runs, every clone, every replay); the first start whose screen says
trapped *and* whose replay (the problem's decider, the same as for uniform search) confirms it ends the
search. Without seeds, with uniform fresh starts and before the first level >= 1 start, the search draws
exactly what :func:`~.targeted.uniform_search` draws (batch = population), number for number.

Why no profile uses it (``docs/results/class_search_bench.md``): where the rare failures are real (N = 7 quadratic,
lambda 0.468-0.473) level 1 is no level at all -- 128 of 128 uniform starts at 0.471 have max|e|(T) >= conv_tol
(log10 max|e|(T) from -2.5 to -0.69), while levels 2-3 are as rare as the hits (2 of 128) -- so the clones
are drawn around starts that are merely slow; measured with the class given (session 24, 5 rows of K = 10),
class-shaped splitting gained 1.9-10.6x median, 2.8-5.7x mean, against the class search's 3.7-14.3x median,
6.1-11.1x mean on the same seeds, and from uniform starts (N = 4, 5) 0.9-2.5x.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexflock_base.settings import Validated, at_least, checked, greater, interval
from proofs_numeric.searches.targeted import FirstHit, SearchResult

__all__ = ["LEVELS", "Splitting", "splitting_search"]

LEVELS = {"trapped": 3, "undecided": 2, "failed": 0}    # status -> level; "converged": 1 or 0 by max|e|(T)


@dataclass(frozen=True)
class Splitting(Validated):
    """Settings of :func:`splitting_search` (module docstring).

    Attributes
    ----------
    budget, population, keep : int
        Simulations in all, per generation, and parents cloned from.
    sigma, sigma_max : float
        Each clone's perturbation (unit-cube coordinates) is drawn log-uniformly in [sigma, sigma_max]: small
        steps keep a clone in a trapped start's ball (0.01 measured best of 0.003, 0.01, 0.03 at N = 5), large ones
        climb a score that rises over the whole box (the planted problem of the tests).
    explore : float
        Share of a generation drawn fresh once the pool has parents.
    max_replays : int
        Candidates replayed by the decider before the search stops replaying (give uniform search the same).
    """

    budget: int = 300
    population: int = checked(8, at_least(1))
    keep: int = checked(4, at_least(1))
    sigma: float = checked(0.01, greater(0))
    sigma_max: float = 0.05
    explore: float = checked(0.25, interval(0, 1, closed="lohi"))
    max_replays: int = checked(32, at_least(0))

    def relations(self) -> tuple:
        return (("budget >= population", self.budget >= self.population, ("budget", "population")),
                ("sigma <= sigma_max", self.sigma <= self.sigma_max, ("sigma", "sigma_max")))


def _levels(scores: np.ndarray, status, conv_tol: float) -> np.ndarray:
    lv = np.array([LEVELS.get(s, 0) for s in status], dtype=float)
    conv = np.array([s == "converged" for s in status])
    lv[conv & (np.nan_to_num(scores, nan=-np.inf) >= np.log10(conv_tol))] = 1.0
    return lv


def splitting_search(problem, lam: float, rng: np.random.Generator, opts: Splitting = Splitting(), *,
                     seeds=(), fresh=None, replay=None) -> SearchResult:
    """Splitting at ``lam`` until a replayed witness or the budget (module docstring).

    ``problem``: a threshold problem (:mod:`.problems`: ``evaluate``, ``replay``, ``dim``, ``rule``);
    ``seeds``: unit-cube starts (K, dim) simulated first; ``fresh(rng, k) -> (k, dim)``: fresh starts (None:
    uniform)."""
    replay = replay or (lambda u: problem.replay(lam, u))
    hits = FirstHit(problem, lam, replay, opts.max_replays)
    seen: list[np.ndarray] = []
    rank: list[tuple] = []            # (level, score) of each start seen
    last: dict = {}

    def record(X):
        scores, status = problem.evaluate(lam, X)
        last["lv"] = _levels(np.asarray(scores, float), status, problem.rule.conv_tol)
        return scores, status

    hits.evaluate = record
    draw = fresh or (lambda g, k: g.uniform(size=(k, problem.dim)))
    queue = np.asarray(seeds, float).reshape(-1, problem.dim)
    while hits.n_sims < opts.budget and hits.found is None:
        k = min(opts.population, opts.budget - hits.n_sims)
        parents = [i for i in sorted(range(len(rank)), key=lambda i: rank[i], reverse=True)[:opts.keep]
                   if rank[i][0] >= 1]
        if len(queue):
            X, queue = queue[:k], queue[k:]
        elif not parents:
            X = draw(rng, k)
        else:
            n_new = round(opts.explore * k)
            picks = np.asarray(parents)[rng.integers(len(parents), size=k - n_new)]
            step = np.exp(rng.uniform(np.log(opts.sigma), np.log(opts.sigma_max), size=(k - n_new, 1)))
            clones = np.clip(np.asarray(seen)[picks] + step * rng.standard_normal((k - n_new, problem.dim)), 0, 1)
            X = np.vstack([draw(rng, n_new), clones]) if n_new else clones
        scores = hits(X)
        seen.extend(X)
        rank.extend(zip(last["lv"].tolist(), np.nan_to_num(scores, nan=-np.inf).tolist()))
    return hits.result()
