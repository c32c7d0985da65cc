"""A search that uses what it found: cross-entropy on the unit cube, seeded near earlier failures.

Near lambda_c the failure fraction of uniform starts falls below a few per cent, and the campaigns'
optimisers see a flat robustness (converged runs all look alike at T). Two things change here:

* the score is log10 max|e|(T) (:mod:`.problems`), which is not flat where the runs converge: a start near a
  trapping basin converges slowly, so its error at T is orders of magnitude above a typical one;
* the search starts where failures were: the witnesses found at lower lambda (the trapping basins shrink as
  lambda grows, so a basin at lambda_lo has its remnant nearby at lambda > lambda_lo).

:class:`CrossEntropy`: a population of ``population`` points per generation, drawn from Gaussians (clipped to
the cube) around the current centres -- at first the seeds (or uniform points when there are none), then the
``elite`` best-scoring points of everything seen so far -- with a spread that shrinks by ``shrink`` per
generation down to ``sigma_min``; a share ``explore`` of each generation is uniform. Every trapped candidate
is replayed (the decider, :meth:`problem.replay`); the first replayed witness ends the search.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexflock_base.settings import Validated, at_least, checked, greater, interval

__all__ = ["CrossEntropy", "FirstHit", "SearchResult", "targeted_search", "uniform_search"]


@dataclass(frozen=True)
class CrossEntropy(Validated):
    """Settings of the cross-entropy search (module docstring)."""

    budget: int = 48
    population: int = 16
    elite: int = checked(4, at_least(1))
    sigma0: float = 0.03
    shrink: float = checked(0.7, interval(0, 1, closed="hi"))
    sigma_min: float = checked(0.005, greater(0))
    explore: float = checked(0.125, interval(0, 1, closed="lo"))
    max_replays: int = 6

    def relations(self) -> tuple:
        return (("budget >= population >= elite", self.budget >= self.population >= self.elite,
                 ("budget", "population", "elite")),
                ("sigma_min <= sigma0", self.sigma_min <= self.sigma0, ("sigma_min", "sigma0")))


@dataclass(frozen=True)
class SearchResult:
    """First replayed witness of a search (or none), what it cost."""

    n_sims: int
    n_replays: int
    sims_to_hit: int | None
    witness_u: list | None = None
    witness: dict | None = None


class FirstHit:
    """Evaluate batches, replay trapped candidates, stop at the first witness."""

    def __init__(self, problem, lam, replay, max_replays, evaluate=None):
        self.problem, self.lam, self.replay, self.max_replays = problem, lam, replay, max_replays
        self.evaluate = evaluate or (lambda X: problem.evaluate(lam, X))   # X -> (scores, statuses)
        self.n_sims = self.n_replays = 0
        self.found = None

    def __call__(self, X) -> np.ndarray:
        scores, status = self.evaluate(X)
        for k in np.argsort(-np.nan_to_num(scores, nan=-np.inf)):
            if status[k] == "trapped" and self.n_replays < self.max_replays:
                self.n_replays += 1
                a = self.replay(X[k])
                if a.status == "trapped":
                    self.found = (self.n_sims + int(k) + 1, X[k].tolist(), a.to_dict())
                    break
        self.n_sims += len(X)
        return scores

    def result(self) -> SearchResult:
        if self.found is None:
            return SearchResult(self.n_sims, self.n_replays, None)
        return SearchResult(self.n_sims, self.n_replays, *self.found)


def targeted_search(problem, lam: float, seeds, rng: np.random.Generator, ce: CrossEntropy = CrossEntropy(), *,
                    replay=None) -> SearchResult:
    """Cross-entropy search at ``lam`` from ``seeds`` (list of points (dim,); empty: uniform start)."""
    replay = replay or (lambda u: problem.replay(lam, u))
    hits = FirstHit(problem, lam, replay, ce.max_replays)
    centres = [np.asarray(s, float) for s in seeds]
    seen_u: list = []
    seen_s: list = []
    sigma = ce.sigma0
    while hits.n_sims < ce.budget and hits.found is None:
        k = min(ce.population, ce.budget - hits.n_sims)
        n_uni = max(round(ce.explore * k), 0 if centres else k)
        X = rng.uniform(size=(k, problem.dim))
        if centres:
            picks = rng.integers(len(centres), size=k - n_uni)
            X[n_uni:] = np.clip(np.asarray(centres)[picks] + sigma * rng.standard_normal((k - n_uni, problem.dim)), 0, 1)
        scores = hits(X)
        seen_u.extend(X)
        seen_s.extend(np.nan_to_num(scores, nan=-np.inf))
        best = np.argsort(-np.asarray(seen_s))[:ce.elite]
        centres = [seen_u[i] for i in best]
        sigma = max(ce.sigma_min, sigma * ce.shrink)
    return hits.result()


def uniform_search(problem, lam: float, rng: np.random.Generator, budget: int, *, batch: int = 16,
                   max_replays: int = 6) -> SearchResult:
    """The baseline: uniform starts in batches of ``batch`` until a replayed witness or the budget."""
    hits = FirstHit(problem, lam, lambda u: problem.replay(lam, u), max_replays)
    while hits.n_sims < budget and hits.found is None:
        hits(rng.uniform(size=(min(batch, budget - hits.n_sims), problem.dim)))
    return hits.result()
